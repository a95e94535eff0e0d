//! The NextMove planner's base graph: states without the human's
//! inventory and the round's progress (what decides which steps are safe and
//! where they lead), expanded as met, the DFA steps they need, and the
//! numbering of joint states (a dense table while it fits, a hash map past it).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use layout::{HumanMove, Inventories, Inventory, Pose, Target};
use ltlf::StateId;

use crate::assume::Strategy;
use crate::game::Game;
use crate::mdp::Mdp;
use crate::mdp::RobotStateId;
use crate::solve::Solution;
use layout::Layout;
use ltlf::Dfa;
use tables::Delivery;

/// Inputs of the NextMove planner.
pub struct PlanInput<'a> {
    /// The kitchen.
    pub layout: &'a Layout,
    /// The robot MDP (grid).
    pub mdp: &'a Mdp,
    /// The task automaton.
    pub dfa: &'a Dfa,
    /// The synthesis game.
    pub game: &'a Game,
    /// Cooperative winning region (a step leaving it is a violation).
    pub coop: &'a Solution,
    /// The robot's strategy.
    pub strategy: &'a Strategy,
    /// The robot's delivery plan.
    pub delivery: &'a Delivery,
    /// Budget on distinct joint states.
    pub max_states: usize,
}

/// A multiplicative hasher for the planner's 64-bit joint-state keys.
#[derive(Default)]
pub(super) struct Fx(u64);

impl Hasher for Fx {
    fn finish(&self) -> u64 {
        // The keys differ mostly in their high bits: mix them down into the
        // low bits the table indexes by.
        let x = (self.0 ^ self.0 >> 31).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x ^ x >> 29
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

/// A joint state: the player-1 node (robot state and DFA state), whether the
/// robot is on its way to deliver, the human's pose and inventory, and the
/// progress of the current round (1: the robot delivered, 2: the human made
/// a burger; a round ends when both happened).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(super) struct Joint {
    pub(super) p1: u32,
    pub(super) delivering: bool,
    pub(super) pose: u32,
    pub(super) inv: Inventory,
    pub(super) progress: u8,
}

pub(super) struct Planner<'a> {
    pub(super) inp: &'a PlanInput<'a>,
    pub(super) poses: Vec<Pose>,
    /// Per pose: (next pose index, move, human valuation bits).
    pub(super) moves: Vec<Vec<(u32, HumanMove, u32)>>,
    /// DFA successors by (DFA state, robot state, the move's valuation),
    /// filled as they are needed (`u32::MAX`: not yet); a human move sets
    /// at most one proposition, so the valuation is 0 or one bit.
    pub(super) steps: std::cell::RefCell<Vec<u32>>,
    /// Valuations a move can set: 0 and one per human proposition.
    pub(super) sigmas: u32,
    /// Base states (see [`Base`]) as met, with their index.
    pub(super) bases: Vec<Base>,
    pub(super) base_index: HashMap<u64, u32, BuildHasherDefault<Fx>>,
    /// Per base state, its moves in `base_move_list` (`u32::MAX`: not yet expanded).
    pub(super) base_moves: Vec<u32>,
    pub(super) base_moves_end: Vec<u32>,
    /// Per move of a base state, its outcomes in `base_outs`.
    pub(super) base_move_list: Vec<(u32, u32)>,
    /// Outcomes with their probabilities.
    pub(super) base_outs: Vec<(Option<BaseOut>, f64)>,
}

/// The most entries of the DFA-step table the planner keeps (64 MiB).
pub(super) const MAX_STEP_TABLE: usize = 16 << 20;

impl<'a> Planner<'a> {
    pub(super) fn new(inp: &'a PlanInput<'a>) -> Planner<'a> {
        let layout = inp.layout;
        let poses = layout.human_poses();
        let index = |p: Pose| poses.iter().position(|&q| q == p).expect("human pose") as u32;
        let hv = |reach: Option<Target>| -> u32 {
            reach.map_or(0, |t| {
                let name = layout.human_proposition(t);
                inp.game.human.iter().position(|h| *h == name).map_or(0, |i| 1 << i)
            })
        };
        let moves = poses
            .iter()
            .map(|&p| layout.human_moves(p).into_iter().map(|(q, m)| (index(q), m, hv(q.reach))).collect())
            .collect();
        let sigmas = inp.game.human.len() as u32 + 1;
        let entries = inp.dfa.num_states() * inp.mdp.num_states() * sigmas as usize;
        let steps =
            std::cell::RefCell::new(if entries <= MAX_STEP_TABLE { vec![u32::MAX; entries] } else { Vec::new() });
        Planner {
            inp,
            poses,
            moves,
            steps,
            sigmas,
            bases: Vec::new(),
            base_index: HashMap::default(),
            base_moves: Vec::new(),
            base_moves_end: Vec::new(),
            base_move_list: Vec::new(),
            base_outs: Vec::new(),
        }
    }

    /// The robot's state and action in a joint state (as the kitchen plays it).
    pub(super) fn robot(&self, p1: u32, delivering: bool) -> (RobotStateId, u32) {
        let v = self.inp.game.p1[p1 as usize];
        let action = if delivering {
            self.inp.delivery.action[v.robot.0 as usize].unwrap_or(0)
        } else {
            self.inp.strategy.action[p1 as usize]
        };
        (v.robot, action)
    }

    /// The DFA state after `q` on the human valuation `sigma` (0 or one bit)
    /// with the robot in `s2`, from the table where it fits.
    pub(super) fn dfa_step(&self, q: StateId, s2: RobotStateId, sigma: u32) -> StateId {
        let mut steps = self.steps.borrow_mut();
        if steps.is_empty() {
            return self.inp.dfa.step(q, self.inp.game.letter(sigma, s2));
        }
        let si = if sigma == 0 { 0 } else { sigma.trailing_zeros() + 1 };
        debug_assert!(sigma.count_ones() <= 1 && si < self.sigmas);
        let k = (q.0 as usize * self.inp.mdp.num_states() + s2.0 as usize) * self.sigmas as usize + si as usize;
        if steps[k] == u32::MAX {
            steps[k] = self.inp.dfa.step(q, self.inp.game.letter(sigma, s2)).0;
        }
        StateId(steps[k])
    }

    /// The base state after human move `mi` and robot outcome `s2` from
    /// base state `b` (player-1 node, delivering, pose), or `None` if that
    /// step collides or leaves the cooperative region: everything of a step
    /// that does not depend on the human's inventory or the round's progress.
    pub(super) fn base_step(&mut self, b: Base, mi: usize, s2: RobotStateId) -> Option<BaseOut> {
        let inp = self.inp;
        let (np, _, sigma) = self.moves[b.pose as usize][mi];
        let robot_reach = inp.mdp.states[s2.0 as usize].pose.and_then(|p| p.reach);
        let reach = self.poses[np as usize].reach;
        // The exchange depends on the inventory only through the burger
        // (the human reaches the plate holding every ingredient): ask the
        // rules with an empty and with a full inventory.
        let none = Inventories { human: Inventory::default(), robot: Inventory::default() };
        let ex = inp.layout.exchange(reach, robot_reach, none);
        if ex.collision.is_some() {
            return None;
        }
        let full = Inventories { human: inp.layout.full_inventory(), robot: Inventory::default() };
        let burger_if_full = inp.layout.exchange(reach, robot_reach, full).human_burger;
        let v = inp.game.p1[b.p1 as usize];
        let q2 = self.dfa_step(v.q, s2, sigma);
        let (w, delivering, delivered) = if b.delivering && inp.delivery.delivery_states.contains(&s2) {
            (inp.game.p1_of(s2, inp.dfa.initial())?, false, true)
        } else {
            let w = inp.game.p1_of(s2, q2)?;
            if !inp.coop.win[w.0 as usize] {
                return None;
            }
            (w, b.delivering || inp.game.accepting[w.0 as usize], false)
        };
        let to = self.intern_base(Base { p1: w.0, delivering, pose: np });
        Some(BaseOut { to, takes: ex.human_takes, burger_if_full, delivered })
    }

    /// The number of a base state, a fresh one when it is new.
    pub(super) fn intern_base(&mut self, b: Base) -> u32 {
        let key = (b.p1 as u64) << 33 | u64::from(b.delivering) << 32 | b.pose as u64;
        let fresh = self.bases.len() as u32;
        let id = *self.base_index.entry(key).or_insert(fresh);
        if id == fresh {
            self.bases.push(b);
            self.base_moves.push(u32::MAX);
            self.base_moves_end.push(u32::MAX);
        }
        id
    }

    /// The moves of base state `b`, computed once: per move, its outcomes
    /// (`None`: collides or leaves the cooperative region), in `self.outs`.
    pub(super) fn expand_base(&mut self, b: u32) -> std::ops::Range<usize> {
        if self.base_moves[b as usize] == u32::MAX {
            let base = self.bases[b as usize];
            let first = self.base_move_list.len() as u32;
            let (robot, action) = self.robot(base.p1, base.delivering);
            let outcomes = &self.inp.mdp.states[robot.0 as usize].actions[action as usize].outcomes;
            for mi in 0..self.moves[base.pose as usize].len() {
                let from = self.base_outs.len() as u32;
                for &(s2, p) in outcomes {
                    let o = self.base_step(base, mi, s2);
                    self.base_outs.push((o, p));
                }
                self.base_move_list.push((from, self.base_outs.len() as u32));
            }
            self.base_moves[b as usize] = first;
            self.base_moves_end[b as usize] = self.base_move_list.len() as u32;
        }
        self.base_moves[b as usize] as usize..self.base_moves_end[b as usize] as usize
    }
}

/// A joint state without the human's inventory and the round's progress:
/// what decides which steps are safe and where they lead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Base {
    pub(super) p1: u32,
    pub(super) delivering: bool,
    pub(super) pose: u32,
}

/// One robot outcome of a human move from a base state.
#[derive(Clone, Copy, Debug)]
pub(super) struct BaseOut {
    /// The next base state.
    pub(super) to: u32,
    /// The ingredient the human takes.
    pub(super) takes: Option<layout::TrayId>,
    /// The human makes a burger if holding every ingredient.
    pub(super) burger_if_full: bool,
    /// The robot delivers.
    pub(super) delivered: bool,
}

/// Joint state numbers: per (base state, progress) a dense row over the
/// human's inventories while rows are small (up to 2^12 inventories) and
/// their total stays under [`DENSE_MAX`] entries, a hash map otherwise
/// (the rows move into it when they would outgrow that).
pub(super) enum JointIndex {
    Dense { rows: Vec<u32>, ids: Vec<u32>, width: usize },
    Sparse(HashMap<u64, u32, BuildHasherDefault<Fx>>),
}

/// Most entries of the dense joint index (256 MiB).
pub(super) const DENSE_MAX: usize = 64 << 20;

/// The hash-map key of `(base, progress, inventory)` (inventories have at
/// most 24 bits: [`layout::family::MAX_INGREDIENTS`] trays).
pub(super) fn joint_key(base: u32, progress: u8, inv: u32) -> u64 {
    (base as u64) << 32 | (progress as u64) << 30 | inv as u64
}

impl JointIndex {
    pub(super) fn new(trays: usize) -> JointIndex {
        if trays <= 12 {
            JointIndex::Dense { rows: Vec::new(), ids: Vec::new(), width: 1 << trays }
        } else {
            JointIndex::Sparse(HashMap::default())
        }
    }

    /// The number of `(base, inv, progress)`, or `fresh` (then recorded).
    pub(super) fn get_or_insert(&mut self, base: u32, j: &Joint, fresh: u32) -> u32 {
        if let JointIndex::Dense { rows, ids, width } = self {
            let r = base as usize * 3 + j.progress as usize;
            let allocated = rows.get(r).is_some_and(|&x| x != u32::MAX);
            if !allocated && ids.len() + *width > DENSE_MAX {
                // Too many sparse rows: move every number into a hash map.
                let mut m: HashMap<u64, u32, BuildHasherDefault<Fx>> = HashMap::default();
                for (r, &row) in rows.iter().enumerate() {
                    if row == u32::MAX {
                        continue;
                    }
                    let at = row as usize * *width;
                    for (inv, &id) in ids[at..at + *width].iter().enumerate() {
                        if id != u32::MAX {
                            m.insert(joint_key((r / 3) as u32, (r % 3) as u8, inv as u32), id);
                        }
                    }
                }
                *self = JointIndex::Sparse(m);
                return self.get_or_insert(base, j, fresh);
            }
            if r >= rows.len() {
                rows.resize(r + 1, u32::MAX);
            }
            if rows[r] == u32::MAX {
                rows[r] = (ids.len() / *width) as u32;
                ids.resize(ids.len() + *width, u32::MAX);
            }
            let slot = &mut ids[rows[r] as usize * *width + j.inv.0 as usize];
            if *slot == u32::MAX {
                *slot = fresh;
            }
            return *slot;
        }
        match self {
            JointIndex::Sparse(m) => *m.entry(joint_key(base, j.progress, j.inv.0)).or_insert(fresh),
            JointIndex::Dense { .. } => unreachable!("handled above"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use layout::Inventory;

    /// Guards memory: a dense index that would outgrow its cap moves its
    /// numbers into the hash map and keeps answering the same.
    #[test]
    fn the_dense_joint_index_moves_into_a_map_past_its_cap() {
        let mut idx = JointIndex::new(12);
        let width = 1usize << 12;
        let rows_to_cap = DENSE_MAX / width;
        let mut seen = Vec::new();
        // One inventory per row, so rows fill the cap and then some.
        for (fresh, base) in (0..(rows_to_cap + 10) as u32).enumerate() {
            let fresh = fresh as u32;
            let j =
                Joint { p1: 0, delivering: false, pose: 0, inv: Inventory(base % 4096), progress: (base % 3) as u8 };
            let id = idx.get_or_insert(base, &j, fresh);
            assert_eq!(id, fresh);
            seen.push((base, j));
        }
        assert!(matches!(idx, JointIndex::Sparse(_)), "past the cap");
        for (k, (base, j)) in seen.iter().enumerate() {
            assert_eq!(idx.get_or_insert(*base, j, u32::MAX), k as u32, "number {k} kept");
        }
    }
}
