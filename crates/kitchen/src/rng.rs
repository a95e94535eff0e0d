//! The kitchen's random generator.

/// The kitchen's random generator (splitmix64): advances `state` and returns
/// 64 fresh bits. Every seeded choice in sessions, bots and tools uses it.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn mix(x: u64) -> u64 {
    let mut state = x;
    splitmix64(&mut state)
}

/// The session seed of participant `i` in a simulated run seeded `seed`
/// (`adviser simulate --seed`, and the Python package's `simulate`).
pub fn participant_seed(seed: u64, i: u64) -> u64 {
    mix(seed ^ mix(i))
}

/// A 6-digit participant id per session seed, unique within the list (as
/// `adviser simulate` makes them).
pub fn participant_ids(seeds: &[u64]) -> Vec<String> {
    let mut used = std::collections::BTreeSet::new();
    seeds
        .iter()
        .map(|&seed| {
            let mut id = 100_000 + mix(seed) % 900_000;
            while !used.insert(id) {
                id = 100_000 + (id - 100_000 + 1) % 900_000;
            }
            id.to_string()
        })
        .collect()
}
