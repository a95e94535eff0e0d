//! Minimal covers of sets of human valuations by prime implicants, so that
//! advice reads `tomato_h` rather than sixteen valuations: the primes, then
//! the essential ones, then an exact or greedy cover of the rest.
//!
//! [`minimal_cover_of_cubes`] works on the set as cubes (the game's diagram
//! paths) and never lists its valuations: primes by iterated consensus,
//! essentiality and coverage by cube differences, counts by cube sizes. Its
//! oracle is [`minimal_cover`], Quine-McCluskey over the listed valuations;
//! both choose the same cover, since every step asks the same question of
//! the same set.

use serde::{Deserialize, Serialize};

/// A cube over `n` variables: the variables in `care` must equal the bits of `value`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct BitCube {
    /// Variables the cube constrains.
    pub care: u32,
    /// Their required values (zero outside `care`).
    pub value: u32,
}

impl BitCube {
    /// Whether valuation `v` is in the cube.
    pub fn contains(self, v: u32) -> bool {
        v & self.care == self.value
    }

    /// Number of literals.
    pub fn literals(self) -> u32 {
        self.care.count_ones()
    }

    /// The cube with `value` cleared outside `care`.
    pub fn normalized(self) -> BitCube {
        BitCube { care: self.care, value: self.value & self.care }
    }

    /// Number of valuations over `n` variables in the cube.
    pub fn size(self, n: u32) -> u64 {
        1u64 << (n - self.literals())
    }

    /// The common valuations of two cubes, if any.
    pub fn intersect(self, o: BitCube) -> Option<BitCube> {
        ((self.value ^ o.value) & self.care & o.care == 0)
            .then_some(BitCube { care: self.care | o.care, value: self.value | o.value })
    }

    /// Whether every valuation of `o` is in `self`.
    pub fn covers(self, o: BitCube) -> bool {
        self.care & !o.care == 0 && (self.value ^ o.value) & self.care == 0
    }

    /// `self` without the valuations of `o`, as disjoint cubes pushed to `out`.
    pub fn minus_into(self, o: BitCube, out: &mut Vec<BitCube>) {
        if self.intersect(o).is_none() {
            out.push(self);
            return;
        }
        let mut cur = self;
        let mut bits = o.care & !self.care;
        while bits != 0 {
            let b = bits & bits.wrapping_neg();
            bits &= bits - 1;
            out.push(BitCube { care: cur.care | b, value: cur.value | (!o.value & b) });
            cur = BitCube { care: cur.care | b, value: cur.value | (o.value & b) };
        }
    }

    /// The consensus of two cubes that clash in exactly one variable.
    fn consensus(self, o: BitCube) -> Option<BitCube> {
        let clash = (self.value ^ o.value) & self.care & o.care;
        (clash.count_ones() == 1).then(|| {
            let care = (self.care | o.care) & !clash;
            BitCube { care, value: (self.value | o.value) & care }
        })
    }

    /// The cube as `(positive names, negative names)` over `names`.
    pub fn split_names(self, names: &[String]) -> (Vec<String>, Vec<String>) {
        let mut pos = Vec::new();
        let mut neg = Vec::new();
        for (i, n) in names.iter().enumerate() {
            if self.care >> i & 1 == 1 {
                if self.value >> i & 1 == 1 { pos.push(n.clone()) } else { neg.push(n.clone()) }
            }
        }
        (pos, neg)
    }

    /// The cube with its literals by name, as the tables write it.
    pub fn named(self, names: &[String]) -> tables::NamedCube {
        let (pos, neg) = self.split_names(names);
        tables::NamedCube { pos, neg }
    }

    /// The cube as a formula (`a && !b`, or `true`).
    pub fn display(self, names: &[String]) -> String {
        let mut lits = Vec::new();
        for (i, n) in names.iter().enumerate() {
            if self.care >> i & 1 == 1 {
                lits.push(if self.value >> i & 1 == 1 { n.clone() } else { format!("!{n}") });
            }
        }
        if lits.is_empty() { "true".to_string() } else { lits.join(" && ") }
    }
}

/// Largest number of non-essential primes for which the cover is searched exhaustively.
const EXACT_LIMIT: usize = 12;

/// All prime implicants of the set `on` (valuations over `n` variables).
pub fn primes(on: &[u32], n: u32) -> Vec<BitCube> {
    let full = if n >= 32 { u32::MAX } else { (1u32 << n) - 1 };
    let mut level: Vec<BitCube> = on.iter().map(|&v| BitCube { care: full, value: v & full }).collect();
    level.sort_unstable();
    level.dedup();
    let mut out = Vec::new();
    while !level.is_empty() {
        let mut merged = vec![false; level.len()];
        let mut next = Vec::new();
        for (i, &c) in level.iter().enumerate() {
            let mut bits = c.care & !c.value;
            while bits != 0 {
                let b = bits & bits.wrapping_neg();
                bits &= bits - 1;
                let partner = BitCube { care: c.care, value: c.value | b };
                if let Ok(j) = level.binary_search(&partner) {
                    merged[i] = true;
                    merged[j] = true;
                    next.push(BitCube { care: c.care & !b, value: c.value });
                }
            }
        }
        for (i, &c) in level.iter().enumerate() {
            if !merged[i] {
                out.push(c);
            }
        }
        next.sort_unstable();
        next.dedup();
        level = next;
    }
    out.sort_by_key(|c| (c.literals(), *c));
    out
}

/// A minimum-size cover of `on` by prime implicants (exact when few
/// non-essential primes remain, greedy otherwise), in a deterministic order:
/// fewer literals first.
pub fn minimal_cover(on: &[u32], n: u32) -> Vec<BitCube> {
    if on.is_empty() {
        return Vec::new();
    }
    let mut minterms = on.to_vec();
    minterms.sort_unstable();
    minterms.dedup();
    let ps = primes(&minterms, n);
    let covers = |p: &BitCube, m: u32| p.contains(m);
    let mut chosen: Vec<BitCube> = Vec::new();
    let mut covered = vec![false; minterms.len()];
    // Essential primes.
    for (mi, &m) in minterms.iter().enumerate() {
        let mut it = ps.iter().filter(|p| covers(p, m));
        if let (Some(&p), None) = (it.next(), it.next())
            && !chosen.contains(&p)
        {
            chosen.push(p);
            let _ = mi;
        }
    }
    for (mi, &m) in minterms.iter().enumerate() {
        covered[mi] = chosen.iter().any(|p| covers(p, m));
    }
    let rest: Vec<u32> = minterms.iter().zip(&covered).filter(|(_, c)| !**c).map(|(&m, _)| m).collect();
    if !rest.is_empty() {
        let cand: Vec<BitCube> =
            ps.iter().copied().filter(|p| !chosen.contains(p) && rest.iter().any(|&m| p.contains(m))).collect();
        let picked = if cand.len() <= EXACT_LIMIT { exact(&cand, &rest) } else { greedy(&cand, &rest) };
        chosen.extend(picked);
    }
    chosen.sort_by_key(|c| (c.literals(), *c));
    chosen
}

/// A set of valuations as disjoint cubes.
#[derive(Clone, Debug, Default)]
pub(crate) struct CubeSet(pub(crate) Vec<BitCube>);

impl CubeSet {
    /// The union of `cubes`, made disjoint.
    pub(crate) fn of(cubes: &[BitCube]) -> CubeSet {
        let mut out = CubeSet::default();
        for &c in cubes {
            let mut pieces = vec![c.normalized()];
            for &d in &out.0 {
                pieces = pieces.into_iter().fold(Vec::new(), |mut acc, p| {
                    p.minus_into(d, &mut acc);
                    acc
                });
            }
            out.0.extend(pieces);
        }
        out
    }

    pub(crate) fn minus(&self, c: BitCube) -> CubeSet {
        let mut out = Vec::with_capacity(self.0.len());
        for &d in &self.0 {
            d.minus_into(c, &mut out);
        }
        CubeSet(out)
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Number of valuations over `n` variables.
    pub(crate) fn size(&self, n: u32) -> u64 {
        self.0.iter().map(|c| c.size(n)).sum()
    }

    pub(crate) fn meets(&self, c: BitCube) -> bool {
        self.0.iter().any(|d| d.intersect(c).is_some())
    }

    /// Number of valuations in common with `c`.
    fn count_in(&self, c: BitCube, n: u32) -> u64 {
        self.0.iter().filter_map(|d| d.intersect(c)).map(|x| x.size(n)).sum()
    }
}

/// All prime implicants of the union of `cubes` (over `n` variables), in
/// [`primes`]'s order: iterated consensus with absorption, which ends with
/// exactly the primes of the function (Quine), whatever cubes it starts from.
pub fn primes_of_cubes(cubes: &[BitCube], n: u32) -> Vec<BitCube> {
    let full = if n >= 32 { u32::MAX } else { (1u32 << n) - 1 };
    let mut set: Vec<BitCube> = Vec::new();
    let add = |set: &mut Vec<BitCube>, c: BitCube| -> bool {
        if set.iter().any(|d| d.covers(c)) {
            return false;
        }
        set.retain(|d| !c.covers(*d));
        set.push(c);
        true
    };
    for &c in cubes {
        add(&mut set, BitCube { care: c.care & full, value: c.value & c.care & full });
    }
    loop {
        let mut grew = false;
        let mut i = 0;
        while i < set.len() {
            let mut j = i + 1;
            while j < set.len() {
                if let Some(c) = set[i].consensus(set[j])
                    && add(&mut set, c)
                {
                    grew = true;
                    // `add` may have dropped cubes before `j`: start this row again.
                    j = i + 1;
                    if i >= set.len() {
                        break;
                    }
                    continue;
                }
                j += 1;
            }
            i += 1;
        }
        if !grew {
            break;
        }
    }
    set.sort_by_key(|c| (c.literals(), *c));
    set
}

/// [`minimal_cover`] of the union of `cubes`, without listing its
/// valuations: the same primes, the same essential ones, and the same
/// exact or greedy choice among the rest (coverage by cube differences,
/// counts by cube sizes), so the same cover.
pub fn minimal_cover_of_cubes(cubes: &[BitCube], n: u32) -> Vec<BitCube> {
    let on = CubeSet::of(cubes);
    if on.is_empty() {
        return Vec::new();
    }
    let ps = primes_of_cubes(&on.0, n);
    // Essential primes: those with a valuation no other prime has.
    let mut chosen: Vec<BitCube> = Vec::new();
    for (i, &p) in ps.iter().enumerate() {
        let mut own = CubeSet(vec![p]);
        for (j, &q) in ps.iter().enumerate() {
            if i != j && !own.is_empty() {
                own = own.minus(q);
            }
        }
        if !own.is_empty() {
            chosen.push(p);
        }
    }
    let rest = chosen.iter().fold(on, |acc, &p| acc.minus(p));
    if !rest.is_empty() {
        let cand: Vec<BitCube> = ps.iter().copied().filter(|p| !chosen.contains(p) && rest.meets(*p)).collect();
        let picked = if cand.len() <= EXACT_LIMIT { exact_cubes(&cand, &rest) } else { greedy_cubes(&cand, &rest, n) };
        chosen.extend(picked);
    }
    chosen.sort_by_key(|c| (c.literals(), *c));
    chosen
}

fn exact_cubes(cand: &[BitCube], rest: &CubeSet) -> Vec<BitCube> {
    exact_by(cand, |mask| {
        (0..cand.len()).filter(|&i| mask >> i & 1 == 1).fold(rest.clone(), |acc, i| acc.minus(cand[i])).is_empty()
    })
}

/// The smallest set of candidates (then fewest literals, then smallest
/// mask) that `covers` the rest, by trying every subset.
fn exact_by(cand: &[BitCube], covers: impl Fn(u32) -> bool) -> Vec<BitCube> {
    let k = cand.len();
    let mut best: Option<(u32, u32, u32)> = None; // (size, literals, mask)
    for mask in 1u32..(1u32 << k) {
        let size = mask.count_ones();
        if best.is_some_and(|(s, _, _)| size > s) {
            continue;
        }
        if covers(mask) {
            let lits: u32 = (0..k).filter(|&i| mask >> i & 1 == 1).map(|i| cand[i].literals()).sum();
            if best.is_none_or(|(s, l, bm)| (size, lits, mask) < (s, l, bm)) {
                best = Some((size, lits, mask));
            }
        }
    }
    let mask = best.map_or(0, |b| b.2);
    (0..k).filter(|&i| mask >> i & 1 == 1).map(|i| cand[i]).collect()
}

fn greedy_cubes(cand: &[BitCube], rest: &CubeSet, n: u32) -> Vec<BitCube> {
    let mut left = rest.clone();
    let mut out = Vec::new();
    while !left.is_empty() {
        let best = cand
            .iter()
            .max_by_key(|p| (left.count_in(**p, n), std::cmp::Reverse(p.literals()), std::cmp::Reverse(**p)))
            .copied()
            .expect("every valuation has a prime");
        left = left.minus(best);
        out.push(best);
    }
    out
}

fn exact(cand: &[BitCube], rest: &[u32]) -> Vec<BitCube> {
    exact_by(cand, |mask| rest.iter().all(|&m| (0..cand.len()).any(|i| mask >> i & 1 == 1 && cand[i].contains(m))))
}

fn greedy(cand: &[BitCube], rest: &[u32]) -> Vec<BitCube> {
    let mut left: Vec<u32> = rest.to_vec();
    let mut out = Vec::new();
    while !left.is_empty() {
        let best = cand
            .iter()
            .max_by_key(|p| {
                let n = left.iter().filter(|&&m| p.contains(m)).count();
                (n, std::cmp::Reverse(p.literals()), std::cmp::Reverse(**p))
            })
            .copied()
            .expect("every minterm has a prime");
        left.retain(|&m| !best.contains(m));
        out.push(best);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_valuations_with_one_bit_set_are_one_literal() {
        let on: Vec<u32> = (0..32).filter(|v| v & 0b100 != 0).collect();
        assert_eq!(minimal_cover(&on, 5), [BitCube { care: 0b100, value: 0b100 }]);
    }

    #[test]
    fn xor_needs_two_full_cubes() {
        let c = minimal_cover(&[0b01, 0b10], 2);
        assert_eq!(c.len(), 2);
        assert!(c.iter().all(|c| c.literals() == 2));
    }

    #[test]
    fn everything_is_the_empty_cube() {
        assert_eq!(minimal_cover(&(0..8).collect::<Vec<_>>(), 3), [BitCube { care: 0, value: 0 }]);
        assert_eq!(minimal_cover_of_cubes(&[BitCube { care: 0, value: 0 }], 3), [BitCube { care: 0, value: 0 }]);
    }

    /// The valuations of a set of cubes, listed (the oracle's input).
    fn members(cubes: &[BitCube], n: u32) -> Vec<u32> {
        (0..1u32 << n).filter(|&v| cubes.iter().any(|c| c.contains(v))).collect()
    }

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    #[test]
    fn covers_from_cubes_equal_covers_from_listed_valuations() {
        let mut rng = Rng(0x5eed_c0de);
        let mut greedy_cases = 0;
        for case in 0..3000 {
            let n = 1 + (rng.next() % 8) as u32;
            let full = (1u32 << n) - 1;
            let k = 1 + rng.next() % 7;
            let cubes: Vec<BitCube> = (0..k)
                .map(|_| {
                    let care = rng.next() as u32 & full;
                    BitCube { care, value: rng.next() as u32 & care }
                })
                .collect();
            let on = members(&cubes, n);
            assert_eq!(primes_of_cubes(&cubes, n), primes(&on, n), "case {case}: primes of {cubes:?}");
            let c = minimal_cover_of_cubes(&cubes, n);
            assert_eq!(c, minimal_cover(&on, n), "case {case}: cover of {cubes:?} over {n}");
            assert_eq!(members(&c, n), on, "case {case}: the cover is the set");
            greedy_cases += usize::from(primes(&on, n).len() > EXACT_LIMIT);
        }
        assert!(greedy_cases > 0, "the greedy branch is exercised");
    }

    #[test]
    fn covers_from_cubes_need_no_listing_at_thirty_two_variables() {
        // Everything but `x0 && x31`: two primes, `!x0` and `!x31`.
        let cubes = [BitCube { care: 1, value: 0 }, BitCube { care: 1 | 1 << 31, value: 1 }];
        assert_eq!(
            minimal_cover_of_cubes(&cubes, 32),
            [BitCube { care: 1, value: 0 }, BitCube { care: 1 << 31, value: 0 }]
        );
    }

    #[test]
    fn cube_difference_is_disjoint_and_exact() {
        let mut rng = Rng(42);
        for _ in 0..2000 {
            let n = 6;
            let full = (1u32 << n) - 1;
            let mk = |rng: &mut Rng| {
                let care = rng.next() as u32 & full;
                BitCube { care, value: rng.next() as u32 & care }
            };
            let (a, b) = (mk(&mut rng), mk(&mut rng));
            let mut out = Vec::new();
            a.minus_into(b, &mut out);
            let want: Vec<u32> = (0..1u32 << n).filter(|&v| a.contains(v) && !b.contains(v)).collect();
            assert_eq!(members(&out, n), want, "{a:?} - {b:?}");
            assert_eq!(out.iter().map(|c| c.size(n)).sum::<u64>(), want.len() as u64, "disjoint");
        }
    }
}
