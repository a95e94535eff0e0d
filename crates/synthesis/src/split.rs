//! Per-human advice: the joint assumption split into one assumption per
//! human, and re-solved.
//!
//! The humans move at the same time without talking, so advice that each can
//! follow on their own is a *product*: at a player-2 node whose allowed joint
//! set is `A`, human `i` is told a set `A_i` of its own valuations, and
//! `A_1 x ... x A_k` must lie inside `A`. A forbidden cube is a conjunction
//! of literals, so it factors into one sub-cube per human, and a product
//! misses a cube exactly when some human's factor misses that human's part.
//!
//! **The rule.** Start from a seed, an allowed joint valuation: at a node
//! with a fairness duty the smallest allowed valuation that meets the first
//! duty (so whoever is asked to help may), elsewhere the smallest allowed
//! one (bit `j` is the game's `j`-th human proposition, so "everyone waits"
//! is the seed whenever it is allowed); [`Seed::Smallest`] always takes the
//! latter. Then, in the order given, each human gets
//! every valuation that is safe whatever the humans before it do within
//! their sets and the humans after it do at the seed:
//! `A_i = { v : A_1 x .. x A_{i-1} x {v} x {a_{i+1}} x .. ⊆ A }`. The product
//! contains the seed, so nobody is left without a move, and it is maximal:
//! no valuation can be added to any factor (a later factor only grows from
//! the seed, which can only shrink what an earlier one may take, and that
//! one already took all it could). Where `A` is itself a product, every
//! factor is its projection and nothing is lost (`exact`); elsewhere the
//! humans first in the order get more.
//!
//! **Orders.** The `k` rotations of `h1, h2, .., hk` are computed: human 1
//! first (a fixed priority), human 2 first, and so on. A runtime that rotates
//! the priority by round, or gives it to whoever is closer, picks one of
//! them per step; [`SplitCheck::mixed`] checks that any such choice is sound.
//!
//! **Fairness duties.** A fairness edge's cover cubes, widened over what the
//! assumption forbids anyway ([`widen`]), each concern the humans whose
//! propositions they mention: a cube of one human's literals is
//! a duty that human can meet alone ("one of you, please ..." lists every
//! such human; a runtime may instead ask only the nearest), a cube over
//! several humans is a duty they meet together.
//!
//! **Soundness.** A product is stronger than the joint set, so under it the
//! human can take fewer edges; the only way that can hurt the robot is when
//! a fairness edge loses every valuation. Each order's split is therefore
//! re-solved ([`crate::assume::sufficient`] with the edges that miss the
//! product removed), and an order whose split breaks almost-sure winning is
//! refused with the fairness edges it blocked.

use std::collections::HashMap;

use ltlf::Dfa;

use crate::assume::sufficient;
use crate::cover::{BitCube, CubeSet, minimal_cover_of_cubes};
use crate::game::{Game, GroupId, P2Id};
use crate::humans::{HumanId, Humans};
use crate::mdp::Mdp;
use crate::solve::Solution;

/// Whether every valuation of `c` lies in the union of `by`.
pub fn covered(c: BitCube, by: &[BitCube]) -> bool {
    let mut rest = CubeSet(vec![c.normalized()]);
    for &u in by {
        if rest.is_empty() {
            break;
        }
        rest = rest.minus(u);
    }
    rest.is_empty()
}

/// The smallest valuation outside the union of `forbidden` (over any number of variables).
pub fn smallest_allowed(forbidden: &[BitCube]) -> Option<u32> {
    smallest_allowed_in(forbidden, BitCube { care: 0, value: 0 })
}

/// The smallest valuation of cube `within` outside the union of `forbidden`.
pub fn smallest_allowed_in(forbidden: &[BitCube], within: BitCube) -> Option<u32> {
    let mut rest = CubeSet(vec![within.normalized()]);
    for &f in forbidden {
        rest = rest.minus(f);
    }
    rest.0.iter().map(|c| c.value & c.care).min()
}

/// Where the split starts (see the module text).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Seed {
    /// In the first duty cube of the node that has an allowed valuation, so
    /// the human asked to help is allowed to; elsewhere the smallest allowed.
    #[default]
    Duty,
    /// Always the smallest allowed valuation.
    Smallest,
}

/// The seed of a node: by `rule`, from its forbidden cover and its duty cubes.
pub fn seed(forbidden: &[BitCube], duties: &[BitCube], rule: Seed) -> Option<u32> {
    let first_duty = match rule {
        Seed::Duty => duties.iter().find_map(|&d| smallest_allowed_in(forbidden, d)),
        Seed::Smallest => None,
    };
    first_duty.or_else(|| smallest_allowed(forbidden))
}

/// `c` with every literal dropped (lowest bit first) whose dropping keeps it
/// inside the union of `within`: a duty reads `s_h2`, not `s_h2 && !s_h1`,
/// when the assumption already forbids `s_h1 && s_h2`.
pub fn widen(c: BitCube, within: &[BitCube]) -> BitCube {
    let mut c = c.normalized();
    let mut bits = c.care;
    while bits != 0 {
        let b = bits & bits.wrapping_neg();
        bits &= bits - 1;
        let wider = BitCube { care: c.care & !b, value: c.value & !b };
        if covered(wider, within) {
            c = wider;
        }
    }
    c
}

/// `c` restricted to the bits in `mask`.
fn part(c: BitCube, mask: u32) -> BitCube {
    BitCube { care: c.care & mask, value: c.value & c.care & mask }
}

/// A product of per-human sets inside an allowed joint set.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Product {
    /// Per human (in human order), cubes over its own bits whose union it
    /// must avoid: its factor is the rest of its valuations.
    pub avoid: Vec<Vec<BitCube>>,
    /// The seed, a joint valuation in the product.
    pub seed: u32,
    /// Allowed joint valuations outside the product (0: exact).
    pub lost: u64,
}

impl Product {
    /// Whether the product meets cube `c` (some valuation of `c` is in it).
    pub fn meets(&self, humans: &Humans, c: BitCube) -> bool {
        humans.ids().all(|i| !covered(part(c, humans.mask(i)), &self.avoid[i.0 as usize]))
    }

    /// Whether joint valuation `v` is in the product.
    pub fn contains(&self, humans: &Humans, v: u32) -> bool {
        humans.ids().all(|i| !self.avoid[i.0 as usize].iter().any(|c| c.contains(v & humans.mask(i))))
    }

    /// Number of joint valuations over `n` variables in the product.
    pub fn size(&self, humans: &Humans, n: u32) -> u64 {
        let owned: u32 = humans.masks.iter().fold(0, |a, m| a | m);
        let free = n - owned.count_ones();
        humans.ids().fold(1u64 << free, |acc, i| {
            let bits = humans.mask(i).count_ones();
            // The cubes care only for the human's own bits: count them there.
            let gone = CubeSet::of(&self.avoid[i.0 as usize]).size(bits);
            acc * ((1u64 << bits) - gone)
        })
    }
}

/// The product of the module's rule for the allowed set "not in any cube of
/// `forbidden`" over `n` variables, humans choosing in `order`; `None` when
/// nothing is allowed.
pub fn split(forbidden: &[BitCube], n: u32, humans: &Humans, order: &[HumanId]) -> Option<Product> {
    split_from(forbidden, n, humans, order, smallest_allowed(forbidden)?)
}

/// [`split`] from a given seed, an allowed joint valuation.
pub fn split_from(forbidden: &[BitCube], n: u32, humans: &Humans, order: &[HumanId], seed: u32) -> Option<Product> {
    if forbidden.iter().any(|c| c.contains(seed)) {
        return None;
    }
    let k = humans.len();
    let mut avoid: Vec<Vec<BitCube>> = vec![Vec::new(); k];
    let mut done = vec![false; k];
    for &i in order {
        let mut mine = Vec::new();
        for &c in forbidden {
            let hits = humans.ids().filter(|&j| j != i).all(|j| {
                let cj = part(c, humans.mask(j));
                if done[j.0 as usize] { !covered(cj, &avoid[j.0 as usize]) } else { cj.contains(seed & humans.mask(j)) }
            });
            if hits {
                let ci = part(c, humans.mask(i));
                if !mine.contains(&ci) {
                    mine.push(ci);
                }
            }
        }
        // Keep the cubes minimal: absorbed ones go.
        mine.sort_by_key(|c| (c.literals(), *c));
        let mut kept: Vec<BitCube> = Vec::new();
        for c in mine {
            if !kept.iter().any(|d| d.covers(c)) {
                kept.push(c);
            }
        }
        avoid[i.0 as usize] = kept;
        done[i.0 as usize] = true;
    }
    let allowed = (1u64 << n) - CubeSet::of(forbidden).size(n);
    let mut p = Product { avoid, seed, lost: 0 };
    let inside = p.size(humans, n);
    debug_assert!(inside <= allowed);
    p.lost = allowed - inside;
    Some(p)
}

/// The `k` rotations of the humans: `h1, h2, .., hk`, then `h2, .., hk, h1`, ...
pub fn rotations(k: usize) -> Vec<Vec<HumanId>> {
    (0..k).map(|r| (0..k).map(|j| HumanId(((r + j) % k) as u32)).collect()).collect()
}

/// One way of meeting a fairness edge's duty: the humans who take part and
/// the cube (of the edge's cover) they make true.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DutyOption {
    /// The humans the cube mentions (several: they meet it together).
    pub humans: Vec<HumanId>,
    /// The cube over the joint human bits.
    pub cube: BitCube,
}

/// The split at one player-2 node with advice.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeSplit {
    /// The node.
    pub p2: P2Id,
    /// The joint forbidden cover.
    pub forbidden: Vec<BitCube>,
    /// One product per order of [`Split::orders`] (all equal when exact).
    pub products: Vec<Product>,
    /// Per fairness edge at the node, the ways of meeting it.
    pub duties: Vec<Vec<DutyOption>>,
}

impl NodeSplit {
    /// Whether the joint set is itself a product (nothing lost in any order).
    pub fn exact(&self) -> bool {
        self.products.iter().all(|p| p.lost == 0)
    }
}

/// The re-solve of one order (or of their mixture).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitCheck {
    /// The robot still wins almost surely from every cooperatively winnable root.
    pub sound: bool,
    /// Fairness edges that lost every valuation, with the node's position
    /// (robot state, action, DFA state).
    pub blocked: Vec<(GroupId, u32, u32, u32)>,
    /// Player-2 edges the split removes beyond the joint assumption.
    pub removed_edges: usize,
}

/// The split of a whole game.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The orders (rotations), index 0 first.
    pub orders: Vec<Vec<HumanId>>,
    /// Nodes with advice, in player-2 order.
    pub nodes: Vec<NodeSplit>,
    /// Per order, its re-solve.
    pub checks: Vec<SplitCheck>,
    /// The re-solve when any sound order may be used at any step (a
    /// valuation counts when some sound order's product has it).
    pub mixed: SplitCheck,
}

/// The inputs of [`split_game`].
pub struct SplitInput<'a> {
    /// The game.
    pub game: &'a Game,
    /// Its robot MDP.
    pub mdp: &'a Mdp,
    /// Its DFA.
    pub dfa: &'a Dfa,
    /// The humans.
    pub humans: &'a Humans,
    /// The cooperative region.
    pub coop: &'a Solution,
    /// The joint safety assumption (removed groups).
    pub removed: &'a [bool],
    /// The fairness assumption.
    pub fairness: &'a [GroupId],
    /// Where each node's split starts.
    pub seed: Seed,
}

/// Split every advised node in every rotation, find the duties, re-solve.
pub fn split_game(inp: &SplitInput) -> Split {
    let SplitInput { game, mdp, dfa, humans, coop, removed, fairness, seed: rule } = *inp;
    let n = game.human.len() as u32;
    let orders = rotations(humans.len());
    let mut fair = vec![false; game.groups.len()];
    for e in fairness {
        fair[e.0 as usize] = true;
    }
    let cubes_of = |e: u32| -> Vec<BitCube> {
        game.cubes_of(GroupId(e), mdp, dfa).into_iter().map(|(care, value)| BitCube { care, value }).collect()
    };
    let mut covers: HashMap<Vec<BitCube>, Vec<BitCube>> = HashMap::new();
    let mut cover = |mut cubes: Vec<BitCube>| -> Vec<BitCube> {
        cubes.sort_unstable();
        covers.entry(cubes).or_insert_with_key(|c| minimal_cover_of_cubes(c, n)).clone()
    };
    let mut products: HashMap<(Vec<BitCube>, u32), Vec<Product>> = HashMap::new();
    let mut nodes = Vec::new();
    // Per order, the groups the split removes beyond the joint assumption.
    let mut extra: Vec<Vec<bool>> = vec![vec![false; game.groups.len()]; orders.len()];
    for ui in 0..game.p2.len() {
        let u = P2Id(ui as u32);
        let groups = game.groups_of(u);
        let forb: Vec<u32> = groups.clone().filter(|&e| removed[e as usize]).collect();
        let enc: Vec<u32> = groups.clone().filter(|&e| fair[e as usize]).collect();
        if forb.is_empty() && enc.is_empty() {
            continue;
        }
        let forbidden = cover(forb.iter().flat_map(|&e| cubes_of(e)).collect());
        let duties: Vec<Vec<DutyOption>> = enc
            .iter()
            .map(|&e| {
                let cubes = cubes_of(e);
                let mut within = cubes.clone();
                within.extend(forbidden.iter().copied());
                let mut opts: Vec<DutyOption> = Vec::new();
                for c in cover(cubes).into_iter().map(|c| widen(c, &within)).filter(|c| c.care != 0) {
                    if !opts.iter().any(|o| o.cube == c) {
                        opts.push(DutyOption { humans: humans.involved(c.care), cube: c });
                    }
                }
                opts
            })
            .collect();
        let duty_cubes: Vec<BitCube> = duties.iter().flatten().map(|d| d.cube).collect();
        let start = seed(&forbidden, &duty_cubes, rule).expect("an advised node allows some valuation");
        let prods = products
            .entry((forbidden.clone(), start))
            .or_insert_with(|| {
                orders
                    .iter()
                    .map(|o| split_from(&forbidden, n, humans, o, start).expect("the seed is allowed"))
                    .collect()
            })
            .clone();
        if prods.iter().any(|p| p.lost > 0) {
            for e in groups.filter(|&e| !removed[e as usize]) {
                let cubes = cubes_of(e);
                for (o, p) in prods.iter().enumerate() {
                    if !cubes.iter().any(|&c| p.meets(humans, c)) {
                        extra[o][e as usize] = true;
                    }
                }
            }
        }
        nodes.push(NodeSplit { p2: u, forbidden, products: prods, duties });
    }
    let check = |extra: &[bool]| -> SplitCheck {
        let all: Vec<bool> = removed.iter().zip(extra).map(|(a, b)| *a || *b).collect();
        let mut live = vec![false; game.groups.len()];
        let mut blocked = Vec::new();
        for &e in fairness {
            if all[e.0 as usize] {
                let u = game.groups[e.0 as usize].p2;
                let p2 = game.p2[u.0 as usize];
                let p1 = game.p1[p2.p1.0 as usize];
                blocked.push((e, p1.robot.0, p2.action, p1.q.0));
            } else {
                live[e.0 as usize] = true;
            }
        }
        let removed_edges = extra.iter().filter(|&&x| x).count();
        let sound = removed_edges == 0 || sufficient(game, coop, &all, &live);
        SplitCheck { sound, blocked, removed_edges }
    };
    let checks: Vec<SplitCheck> = extra.iter().map(|x| check(x)).collect();
    // Mixing the sound orders: an edge is gone only when every one of them removes it.
    let sound: Vec<&Vec<bool>> = extra.iter().zip(&checks).filter(|(_, c)| c.sound).map(|(x, _)| x).collect();
    let mixed_extra: Vec<bool> =
        (0..game.groups.len()).map(|e| !sound.is_empty() && sound.iter().all(|x| x[e])).collect();
    let mixed = check(&mixed_extra);
    Split { orders, nodes, checks, mixed }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn humans2() -> Humans {
        // Bits 0, 1: human 1; bits 2, 3: human 2.
        Humans { masks: vec![0b0011, 0b1100] }
    }

    fn cube(care: u32, value: u32) -> BitCube {
        BitCube { care, value }
    }

    #[test]
    fn a_product_is_split_exactly() {
        // Forbidden: human 1's bit 0, human 2's bit 3.
        let f = [cube(0b0001, 0b0001), cube(0b1000, 0b1000)];
        for o in rotations(2) {
            let p = split(&f, 4, &humans2(), &o).unwrap();
            assert_eq!(p.lost, 0);
            assert_eq!(p.avoid, vec![vec![cube(0b0001, 0b0001)], vec![cube(0b1000, 0b1000)]]);
        }
    }

    #[test]
    fn not_both_at_once_goes_to_the_first_in_the_order() {
        // G !(x_h1 && x_h2): bit 0 of human 1 and bit 2 of human 2 not both.
        let f = [cube(0b0101, 0b0101)];
        let h = humans2();
        let p = split(&f, 4, &h, &[HumanId(0), HumanId(1)]).unwrap();
        assert_eq!(p.avoid, vec![vec![], vec![cube(0b0100, 0b0100)]]);
        // Allowed 12 of 16; the product has 4 * 2 = 8.
        assert_eq!(p.lost, 4);
        let q = split(&f, 4, &h, &[HumanId(1), HumanId(0)]).unwrap();
        assert_eq!(q.avoid, vec![vec![cube(0b0001, 0b0001)], vec![]]);
    }

    #[test]
    fn the_seed_is_the_smallest_allowed_valuation() {
        assert_eq!(smallest_allowed(&[]), Some(0));
        assert_eq!(smallest_allowed(&[cube(0b001, 0)]), Some(1));
        assert_eq!(smallest_allowed(&[cube(0b001, 0), cube(0b001, 1)]), None);
        assert_eq!(smallest_allowed_in(&[cube(0b011, 0b011)], cube(0b010, 0b010)), Some(0b010));
        let f = [cube(0b0101, 0b0101)];
        assert_eq!(seed(&f, &[cube(0b0100, 0b0100)], Seed::Duty), Some(0b0100));
        assert_eq!(seed(&f, &[cube(0b0100, 0b0100)], Seed::Smallest), Some(0));
        assert_eq!(seed(&f, &[cube(0b0101, 0b0101)], Seed::Duty), Some(0), "a duty the assumption forbids is skipped");
        assert!(covered(cube(0b10, 0b10), &[cube(0b11, 0b10), cube(0b11, 0b11)]));
        assert!(!covered(cube(0b10, 0b10), &[cube(0b11, 0b10)]));
    }
}
