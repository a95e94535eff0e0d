//! Plans computed from the model: the robot's delivery walk after the task is
//! accepted, and the NextMove advice, a policy of concrete human moves over
//! the joint state of robot, task automaton and human (the human treated as
//! fully controllable, the robot's outcomes as chance), so that the advice
//! re-plans from wherever a robot outcome leaves both.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use layout::{Exchange, HumanMove, Inventories, Inventory, Layout, Pose, Target};
use ltlf::{Dfa, StateId};

use crate::assume::{Strategy, expected_steps};
use crate::game::Game;
use crate::mdp::{Mdp, RobotStateId};
use crate::solve::{Graph, Kind, Mode, Solution, almost_sure};
use tables::MovePolicy;
pub use tables::{Delivery, NextMovePlan, PlanStep};

/// The delivery plan: almost-sure reachability of a `delivery_r` state in the
/// robot MDP, fewest expected steps first. `None` if the robot owns no `delivery_r`.
pub fn delivery(mdp: &Mdp) -> Option<Delivery> {
    let bit = mdp.propositions.iter().position(|p| p == "delivery_r")?;
    let n = mdp.num_states() as u32;
    let targets: Vec<RobotStateId> =
        (0..n).filter(|&s| mdp.states[s as usize].label >> bit & 1 == 1).map(RobotStateId).collect();
    if targets.is_empty() {
        return None;
    }
    let mut g = Graph::with_capacity(n as usize + mdp.num_actions(), 0);
    let mut next = n;
    for st in &mdp.states {
        let k = st.actions.len() as u32;
        g.push(Kind::P1, next..next + k);
        next += k;
    }
    for st in &mdp.states {
        for a in &st.actions {
            g.push_random(a.outcomes.iter().map(|&(t, p)| (t.0, p)));
        }
    }
    let mut target = vec![false; g.len()];
    for t in &targets {
        target[t.0 as usize] = true;
    }
    let sol = almost_sure(&g, &target, Mode::Adversarial);
    let val = expected_steps(&g, &target, &sol);
    let action = (0..n)
        .map(|s| {
            if target[s as usize] {
                return Some(0); // keep reaching in (idle)
            }
            let succ = g.successors(s);
            let r = sol.rank[s as usize];
            (0..succ.len() as u32).filter(|&i| sol.rank[succ[i as usize] as usize] < r).min_by(|&a, &b| {
                let (wa, wb) = (succ[a as usize] as usize, succ[b as usize] as usize);
                val[wa].total_cmp(&val[wb]).then(a.cmp(&b))
            })
        })
        .collect();
    Some(Delivery { action, delivery_states: targets })
}

/// Why no NextMove plan was produced.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PlanError {
    /// The search space exceeded the budget.
    #[error("the NextMove search exceeded {0} joint states")]
    TooLarge(usize),
    /// No cycle completes both burgers without a violation.
    #[error("no cyclic plan completes both burgers without a violation")]
    NoCycle,
}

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
struct Fx(u64);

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
pub(crate) struct Joint {
    pub p1: u32,
    pub delivering: bool,
    pub pose: u32,
    pub inv: Inventory,
    pub progress: u8,
}

/// One robot outcome of a human move.
#[derive(Clone, Copy, Debug)]
struct Out {
    to: u32,
    p: f64,
    /// The round ends in this step.
    completes: bool,
    human_burger: bool,
    robot_delivers: bool,
}

/// A human move that is safe whatever the robot's outcome.
#[derive(Clone, Copy, Debug)]
struct Edge {
    mv: u8,
    first: u32,
    len: u32,
}

struct Planner<'a> {
    inp: &'a PlanInput<'a>,
    poses: Vec<Pose>,
    /// Per pose: (next pose index, move, human valuation bits).
    moves: Vec<Vec<(u32, HumanMove, u32)>>,
    /// DFA successors by (DFA state, robot state, the move's valuation),
    /// filled as they are needed (`u32::MAX`: not yet); a human move sets
    /// at most one proposition, so the valuation is 0 or one bit.
    steps: std::cell::RefCell<Vec<u32>>,
    /// Valuations a move can set: 0 and one per human proposition.
    sigmas: u32,
    /// Base states (see [`Base`]) as met, with their index.
    bases: Vec<Base>,
    base_index: HashMap<u64, u32, BuildHasherDefault<Fx>>,
    /// Per base state, its moves in `base_move_list` (`u32::MAX`: not yet expanded).
    base_moves: Vec<u32>,
    base_moves_end: Vec<u32>,
    /// Per move of a base state, its outcomes in `base_outs`.
    base_move_list: Vec<(u32, u32)>,
    /// Outcomes with their probabilities.
    base_outs: Vec<(Option<BaseOut>, f64)>,
}

/// The most entries of the DFA-step table the planner keeps (64 MiB).
const MAX_STEP_TABLE: usize = 16 << 20;

impl<'a> Planner<'a> {
    fn new(inp: &'a PlanInput<'a>) -> Planner<'a> {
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
    fn robot(&self, p1: u32, delivering: bool) -> (RobotStateId, u32) {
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
    fn dfa_step(&self, q: StateId, s2: RobotStateId, sigma: u32) -> StateId {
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
    fn base_step(&mut self, b: Base, mi: usize, s2: RobotStateId) -> Option<BaseOut> {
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
    fn intern_base(&mut self, b: Base) -> u32 {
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
    fn expand_base(&mut self, b: u32) -> std::ops::Range<usize> {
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
struct Base {
    p1: u32,
    delivering: bool,
    pose: u32,
}

/// One robot outcome of a human move from a base state.
#[derive(Clone, Copy, Debug)]
struct BaseOut {
    /// The next base state.
    to: u32,
    /// The ingredient the human takes.
    takes: Option<layout::TrayId>,
    /// The human makes a burger if holding every ingredient.
    burger_if_full: bool,
    /// The robot delivers.
    delivered: bool,
}

/// Joint state numbers: per (base state, progress) a dense row over the
/// human's inventories while rows are small (up to 2^12 inventories) and
/// their total stays under [`DENSE_MAX`] entries, a hash map otherwise
/// (the rows move into it when they would outgrow that).
enum JointIndex {
    Dense { rows: Vec<u32>, ids: Vec<u32>, width: usize },
    Sparse(HashMap<u64, u32, BuildHasherDefault<Fx>>),
}

/// Most entries of the dense joint index (256 MiB).
const DENSE_MAX: usize = 64 << 20;

/// The hash-map key of `(base, progress, inventory)` (inventories have at
/// most 24 bits: [`layout::family::MAX_INGREDIENTS`] trays).
fn joint_key(base: u32, progress: u8, inv: u32) -> u64 {
    (base as u64) << 32 | (progress as u64) << 30 | inv as u64
}

impl JointIndex {
    fn new(trays: usize) -> JointIndex {
        if trays <= 12 {
            JointIndex::Dense { rows: Vec::new(), ids: Vec::new(), width: 1 << trays }
        } else {
            JointIndex::Sparse(HashMap::default())
        }
    }

    /// The number of `(base, inv, progress)`, or `fresh` (then recorded).
    fn get_or_insert(&mut self, base: u32, j: &Joint, fresh: u32) -> u32 {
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

/// The NextMove policy and its nominal run.
///
/// The joint states are those the game reaches from its initial state
/// without a collision or a step out of the cooperative region, under every
/// robot outcome and every human move. A move is *safe* in a joint state
/// when no robot outcome makes it collide or leave the cooperative region.
/// In each joint state the policy advises, in this order of preference:
/// 1. if a round (a robot delivery and a human burger) can be completed
///    almost surely by safe moves, the safe move of fewest expected steps to
///    the end of the round (ties to the first move in the order up, down,
///    left, right, wait);
/// 2. else a safe move after which safe moves can go on forever;
/// 3. else any safe move; else nothing.
///
/// The nominal run follows the policy from the initial state with each
/// robot action resolved to its most likely outcome, until a joint state
/// repeats.
pub fn next_move(inp: &PlanInput<'_>) -> Result<NextMovePlan, PlanError> {
    let mut pl = Planner::new(inp);
    let g = explore(&mut pl, inp)?;
    let n = g.joints.len();
    // The safe core: joint states from which safe moves can go on forever.
    // Which moves are safe and where they lead does not depend on the
    // inventory or the progress, so the joint graph is a copy of the base
    // graph's unfolding and the core is the base graph's core, lifted.
    let base_core = base_core(&pl);
    let core: Vec<bool> = g.joint_base.iter().map(|&b| base_core[b as usize]).collect();
    debug_assert!(
        (0..n).all(|x| core[x] == g.edges_of(x).iter().any(|e| g.outs_of(e).iter().all(|o| core[o.to as usize])))
    );
    // Almost-sure completion of a round inside the core: joint states are
    // the human's (player-1) nodes, each core move a random node, and one
    // target node stands for "the round is complete".
    let in_core: Vec<bool> = (0..n)
        .flat_map(|x| {
            let (g, core) = (&g, &core);
            g.edges_of(x)
                .iter()
                .map(move |e| core[x] && g.outs_of(e).iter().all(|o| o.completes || core[o.to as usize]))
        })
        .collect();
    let core_edges = CoreEdges { first_edge: &g.first_edge, in_core };
    let (win, val) = if g.stochastic {
        round_values_stochastic(n, &g.edges, &g.outs, &core_edges)
    } else {
        round_values_deterministic(n, &g.edges, &g.outs, &core_edges)
    };
    let value = |e: u32| -> f64 {
        1.0 + g
            .outs_of(&g.edges[e as usize])
            .iter()
            .map(|o| if o.completes { 0.0 } else { o.p * val[o.to as usize] })
            .sum::<f64>()
    };
    let choice: Vec<Option<u32>> = (0..n)
        .map(|x| {
            if win[x] {
                let best = val[x];
                core_edges.of(x).find(|&e| win[n + e as usize] && value(e) <= best + 1e-9 * (1.0 + best))
            } else if core[x] {
                core_edges.of(x).next()
            } else {
                g.edges_of(x).first().map(|_| g.first_edge[x])
            }
        })
        .collect();
    if !win[0] {
        return Err(PlanError::NoCycle);
    }
    let (prefix, cycle) = nominal_run(&pl, inp, &g, &choice)?;
    let policy = encode_policy(&pl, inp, &g, &choice);
    Ok(NextMovePlan { prefix, cycle, nominal: g.stochastic, policy })
}

/// The joint states reachable from the start, and their safe moves.
struct JointGraph {
    joints: Vec<Joint>,
    /// Per joint state, its base state.
    joint_base: Vec<u32>,
    /// Per joint state, its first safe move in `edges` (and one past the last).
    first_edge: Vec<u32>,
    edges: Vec<Edge>,
    /// Each edge's outcomes, consecutive.
    outs: Vec<Out>,
    /// Some robot action has several outcomes.
    stochastic: bool,
}

impl JointGraph {
    fn edges_of(&self, x: usize) -> &[Edge] {
        &self.edges[self.first_edge[x] as usize..self.first_edge[x + 1] as usize]
    }

    fn outs_of(&self, e: &Edge) -> &[Out] {
        &self.outs[e.first as usize..(e.first + e.len) as usize]
    }
}

/// Every joint state reachable from the start by any move, breadth first
/// (the start is state 0), with its safe moves; too many states is an error.
fn explore(pl: &mut Planner<'_>, inp: &PlanInput<'_>) -> Result<JointGraph, PlanError> {
    let start_pose = pl.poses.iter().position(|&p| p == Pose::at(inp.layout.human.start)).expect("start pose") as u32;
    let root =
        Joint { p1: inp.game.roots[0].0, delivering: false, pose: start_pose, inv: Inventory::default(), progress: 0 };
    let root_base = pl.intern_base(Base { p1: root.p1, delivering: false, pose: start_pose });
    let mut index = JointIndex::new(inp.layout.trays.len());
    index.get_or_insert(root_base, &root, 0);
    let mut g = JointGraph {
        joints: vec![root],
        joint_base: vec![root_base],
        first_edge: Vec::new(),
        edges: Vec::new(),
        outs: Vec::new(),
        stochastic: false,
    };
    let mut head = 0;
    let full = inp.layout.full_inventory();
    while head < g.joints.len() {
        let j = g.joints[head];
        let b = g.joint_base[head];
        head += 1;
        g.first_edge.push(g.edges.len() as u32);
        let moves = pl.expand_base(b);
        for (mi, m) in moves.enumerate() {
            let (from, to) = pl.base_move_list[m];
            let bouts = &pl.base_outs[from as usize..to as usize];
            g.stochastic |= bouts.len() > 1;
            let safe = bouts.iter().all(|o| o.0.is_some());
            let first = g.outs.len() as u32;
            for &(o, p) in bouts {
                let Some(o) = o else { continue };
                let burger = o.burger_if_full && j.inv == full;
                let ex = Exchange { human_takes: o.takes, human_burger: burger, ..Exchange::default() };
                let inv2 = inp.layout.apply(&ex, Inventories { human: j.inv, robot: Inventory::default() }).human;
                let progress = j.progress | u8::from(o.delivered) | u8::from(burger) << 1;
                let completes = progress == 3;
                let nb = pl.bases[o.to as usize];
                let n = Joint {
                    p1: nb.p1,
                    delivering: nb.delivering,
                    pose: nb.pose,
                    inv: inv2,
                    progress: if completes { 0 } else { progress },
                };
                let fresh = g.joints.len() as u32;
                let id = index.get_or_insert(o.to, &n, fresh);
                if id == fresh {
                    g.joints.push(n);
                    g.joint_base.push(o.to);
                    if g.joints.len() > inp.max_states {
                        return Err(PlanError::TooLarge(inp.max_states));
                    }
                }
                if safe {
                    g.outs.push(Out { to: id, p, completes, human_burger: burger, robot_delivers: o.delivered });
                }
            }
            if safe {
                g.edges.push(Edge { mv: mi as u8, first, len: g.outs.len() as u32 - first });
            }
        }
    }
    g.first_edge.push(g.edges.len() as u32);
    Ok(g)
}

/// Per base state: whether safe moves can go on forever from it (the
/// greatest fixed point: a state stays while one of its moves is safe and
/// keeps every outcome in the set).
fn base_core(pl: &Planner<'_>) -> Vec<bool> {
    let nb = pl.bases.len();
    let mut base_core = vec![true; nb];
    loop {
        let mut changed = false;
        for bi in (0..nb).rev() {
            if !base_core[bi] {
                continue;
            }
            let r = pl.base_moves[bi] as usize..pl.base_moves_end[bi] as usize;
            let alive = pl.base_move_list[r].iter().any(|&(from, to)| {
                let bouts = &pl.base_outs[from as usize..to as usize];
                bouts.iter().all(|o| o.0.is_some_and(|o| base_core[o.to as usize]))
            });
            if !alive {
                base_core[bi] = false;
                changed = true;
            }
        }
        if !changed {
            return base_core;
        }
    }
}

/// The nominal run: the policy `choice` followed from the start with each
/// robot action resolved to its most likely outcome, until a joint state
/// repeats; its prefix and its cycle.
fn nominal_run(
    pl: &Planner<'_>,
    inp: &PlanInput<'_>,
    g: &JointGraph,
    choice: &[Option<u32>],
) -> Result<(Vec<PlanStep>, Vec<PlanStep>), PlanError> {
    let mut seen = vec![u32::MAX; g.joints.len()];
    let mut run: Vec<(u32, u32, usize)> = Vec::new(); // (joint, edge, outcome)
    let mut x = 0u32;
    while seen[x as usize] == u32::MAX {
        seen[x as usize] = run.len() as u32;
        let Some(e) = choice[x as usize] else { return Err(PlanError::NoCycle) };
        let os = g.outs_of(&g.edges[e as usize]);
        let oi = (0..os.len()).reduce(|a, b| if os[b].p > os[a].p { b } else { a }).expect("an outcome");
        run.push((x, e, oi));
        x = os[oi].to;
    }
    let entry = seen[x as usize] as usize;
    let record = |&(x, e, oi): &(u32, u32, usize)| -> PlanStep {
        let j = g.joints[x as usize];
        let edge = g.edges[e as usize];
        let o = g.outs_of(&edge)[oi];
        let next = g.joints[o.to as usize];
        let (robot, action) = pl.robot(j.p1, j.delivering);
        let v2 = inp.game.p1[next.p1 as usize];
        PlanStep {
            human_move: pl.moves[j.pose as usize][edge.mv as usize].1,
            robot_action: inp.mdp.states[robot.0 as usize].actions[action as usize].name.clone(),
            human: pl.poses[next.pose as usize],
            robot: v2.robot,
            dfa: Some(v2.q.0),
            human_burger: o.human_burger,
            robot_delivers: o.robot_delivers,
        }
    };
    Ok((run[..entry].iter().map(record).collect(), run[entry..].iter().map(record).collect()))
}

/// The policy `choice` as the tables' sorted key-move lists.
fn encode_policy(pl: &Planner<'_>, inp: &PlanInput<'_>, g: &JointGraph, choice: &[Option<u32>]) -> MovePolicy {
    let dfa_states = inp.dfa.num_states() as u32;
    let trays = inp.layout.trays.len() as u32;
    let keys = MovePolicy { dfa_states, trays, poses: pl.poses.clone(), keys: String::new(), moves: String::new() };
    let mut entries: Vec<(u64, HumanMove)> = (0..g.joints.len())
        .filter_map(|x| {
            let j = g.joints[x];
            let e = choice[x]?;
            let v = inp.game.p1[j.p1 as usize];
            let k = keys.key(v.robot.0, v.q.0, j.delivering, j.pose, j.inv.0, j.progress);
            Some((k, pl.moves[j.pose as usize][g.edges[e as usize].mv as usize].1))
        })
        .collect();
    entries.sort_unstable_by_key(|e| e.0);
    MovePolicy::encode(dfa_states, trays, keys.poses, &entries)
}

/// The core moves of each joint state: safe moves from a core state all of
/// whose outcomes stay in the core or end the round, in move order.
struct CoreEdges<'a> {
    first_edge: &'a [u32],
    /// Per edge, whether it is a core move.
    in_core: Vec<bool>,
}

impl CoreEdges<'_> {
    /// The core moves of joint state `x`, as edge numbers.
    fn of(&self, x: usize) -> impl Iterator<Item = u32> + '_ {
        (self.first_edge[x]..self.first_edge[x + 1]).filter(|&e| self.in_core[e as usize])
    }
}

/// Which joint states (then which moves: indices `n + e`) complete a round
/// almost surely, and the fewest expected steps to the end of the round, for
/// a robot with random outcomes: almost-sure reachability (the human as
/// player 1, outcomes as chance), then value iteration from the rank
/// strategy's values (an upper bound of a proper policy, so every iterate
/// stays proper).
fn round_values_stochastic(n: usize, edges: &[Edge], outs: &[Out], core_edges: &CoreEdges) -> (Vec<bool>, Vec<f64>) {
    let outs_of = |e: &Edge| &outs[e.first as usize..(e.first + e.len) as usize];
    let t = (n + edges.len()) as u32;
    let mut g = Graph::with_capacity(n + edges.len() + 1, outs.len() + edges.len() + 1);
    for x in 0..n {
        g.push(Kind::P1, core_edges.of(x).map(|e| n as u32 + e));
    }
    for e in edges {
        g.push_random(outs_of(e).iter().map(|o| (if o.completes { t } else { o.to }, o.p)));
    }
    g.push(Kind::P1, [t]);
    let mut target = vec![false; g.len()];
    target[t as usize] = true;
    let sol = almost_sure(&g, &target, Mode::Adversarial);
    let mut val = expected_steps(&g, &target, &sol);
    let mut order: Vec<u32> = (0..n as u32).filter(|&x| sol.win[x as usize]).collect();
    order.sort_by_key(|&x| (sol.rank[x as usize], x));
    let value = |val: &[f64], e: u32| -> f64 {
        1.0 + outs_of(&edges[e as usize])
            .iter()
            .map(|o| if o.completes { 0.0 } else { o.p * val[o.to as usize] })
            .sum::<f64>()
    };
    for _sweep in 0..10_000 {
        let mut delta: f64 = 0.0;
        for &x in &order {
            let best = core_edges
                .of(x as usize)
                .filter(|&e| sol.win[n + e as usize])
                .map(|e| value(&val, e))
                .fold(f64::INFINITY, f64::min);
            delta = delta.max((val[x as usize] - best).abs() / (1.0 + best));
            val[x as usize] = best;
        }
        if delta < 1e-12 {
            break;
        }
    }
    let mut win = sol.win;
    win.truncate(n + edges.len());
    val.truncate(n);
    (win, val)
}

/// [`round_values_stochastic`] for a robot whose actions have one outcome:
/// a breadth-first search back from the moves that end a round gives the
/// same regions and the exact step counts.
fn round_values_deterministic(n: usize, edges: &[Edge], outs: &[Out], core_edges: &CoreEdges) -> (Vec<bool>, Vec<f64>) {
    let mut dist = vec![u32::MAX; n];
    let mut rev_start = vec![0u32; n + 1];
    let mut queue: Vec<u32> = Vec::new();
    for (x, d) in dist.iter_mut().enumerate() {
        for e in core_edges.of(x) {
            let o = outs[edges[e as usize].first as usize];
            if o.completes {
                if *d == u32::MAX {
                    *d = 1;
                    queue.push(x as u32);
                }
            } else {
                rev_start[o.to as usize + 1] += 1;
            }
        }
    }
    for i in 0..n {
        rev_start[i + 1] += rev_start[i];
    }
    let mut fill = rev_start.clone();
    let mut rev = vec![0u32; rev_start[n] as usize];
    for x in 0..n {
        for e in core_edges.of(x) {
            let o = outs[edges[e as usize].first as usize];
            if !o.completes {
                rev[fill[o.to as usize] as usize] = x as u32;
                fill[o.to as usize] += 1;
            }
        }
    }
    let mut head = 0;
    while head < queue.len() {
        let y = queue[head] as usize;
        head += 1;
        for &x in &rev[rev_start[y] as usize..rev_start[y + 1] as usize] {
            if dist[x as usize] == u32::MAX {
                dist[x as usize] = dist[y] + 1;
                queue.push(x);
            }
        }
    }
    let mut win: Vec<bool> = dist.iter().map(|&d| d != u32::MAX).collect();
    win.extend(edges.iter().map(|e| {
        let o = outs[e.first as usize];
        o.completes || dist[o.to as usize] != u32::MAX
    }));
    let val = dist.iter().map(|&d| if d == u32::MAX { f64::INFINITY } else { d as f64 }).collect();
    (win, val)
}

#[cfg(test)]
mod tests {
    use super::*;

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
