//! Minimal covers of sets of human valuations by prime implicants
//! (Quine-McCluskey, then essential primes and an exact or greedy cover), so
//! that advice reads `tomato_h` rather than sixteen valuations.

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

fn exact(cand: &[BitCube], rest: &[u32]) -> Vec<BitCube> {
    let k = cand.len();
    let mut best: Option<(u32, u32, u32)> = None; // (size, literals, mask)
    for mask in 1u32..(1u32 << k) {
        let size = mask.count_ones();
        if best.is_some_and(|(s, _, _)| size > s) {
            continue;
        }
        if rest.iter().all(|&m| (0..k).any(|i| mask >> i & 1 == 1 && cand[i].contains(m))) {
            let lits: u32 = (0..k).filter(|&i| mask >> i & 1 == 1).map(|i| cand[i].literals()).sum();
            if best.is_none_or(|(s, l, bm)| (size, lits, mask) < (s, l, bm)) {
                best = Some((size, lits, mask));
            }
        }
    }
    let mask = best.map_or(0, |b| b.2);
    (0..k).filter(|&i| mask >> i & 1 == 1).map(|i| cand[i]).collect()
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
    }
}
