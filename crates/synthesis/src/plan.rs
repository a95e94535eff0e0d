//! Plans computed from the model: the robot's delivery walk after the task is
//! accepted, and the NextMove advice, a policy of concrete human moves over
//! the joint state of robot, task automaton and human (the human treated as
//! fully controllable, the robot's outcomes as chance), so that the advice
//! re-plans from wherever a robot outcome leaves both.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use layout::{HumanMove, Inventories, Inventory, Layout, Pose, Target};
use ltlf::{Dfa, StateId};

use crate::assume::{Strategy, expected_steps};
use crate::game::Game;
use crate::mdp::{Mdp, RobotStateId};
use crate::solve::{Graph, Kind, Mode, Solution, almost_sure};
use crate::tables::MovePolicy;
pub use crate::tables::{Delivery, NextMovePlan, PlanStep};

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

impl Joint {
    fn key(self) -> u64 {
        (self.p1 as u64) << 40
            | u64::from(self.delivering) << 39
            | (self.pose as u64) << 26
            | (self.progress as u64) << 24
            | self.inv.0 as u64
    }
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
        Planner { inp, poses, moves, steps, sigmas }
    }

    /// The robot's state and action in a joint state (as the kitchen plays it).
    fn robot(&self, j: Joint) -> (RobotStateId, u32) {
        let v = self.inp.game.p1[j.p1 as usize];
        let action = if j.delivering {
            self.inp.delivery.action[v.robot.0 as usize].unwrap_or(0)
        } else {
            self.inp.strategy.action[j.p1 as usize]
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

    /// The joint state after human move `mi` and robot outcome `s2`, or
    /// `None` if that step collides or leaves the cooperative region.
    fn next(&self, j: Joint, mi: usize, s2: RobotStateId) -> Option<(Joint, Out)> {
        let inp = self.inp;
        let (np, _, sigma) = self.moves[j.pose as usize][mi];
        let robot_reach = inp.mdp.states[s2.0 as usize].pose.and_then(|p| p.reach);
        let inv = Inventories { human: j.inv, robot: Inventory::default() };
        let ex = inp.layout.exchange(self.poses[np as usize].reach, robot_reach, inv);
        if ex.collision.is_some() {
            return None;
        }
        let inv2 = inp.layout.apply(&ex, inv).human;
        let v = inp.game.p1[j.p1 as usize];
        let q2 = self.dfa_step(v.q, s2, sigma);
        let (w, delivering, delivered) = if j.delivering && inp.delivery.delivery_states.contains(&s2) {
            (inp.game.p1_of(s2, inp.dfa.initial())?, false, true)
        } else {
            let w = inp.game.p1_of(s2, q2)?;
            if !inp.coop.win[w.0 as usize] {
                return None;
            }
            (w, j.delivering || inp.game.accepting[w.0 as usize], false)
        };
        let progress = j.progress | u8::from(delivered) | u8::from(ex.human_burger) << 1;
        let completes = progress == 3;
        let next = Joint { p1: w.0, delivering, pose: np, inv: inv2, progress: if completes { 0 } else { progress } };
        Some((next, Out { to: 0, p: 0.0, completes, human_burger: ex.human_burger, robot_delivers: delivered }))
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
    let pl = Planner::new(inp);
    let start_pose = pl.poses.iter().position(|&p| p == Pose::at(inp.layout.human.start)).expect("start pose") as u32;
    let root =
        Joint { p1: inp.game.roots[0].0, delivering: false, pose: start_pose, inv: Inventory::default(), progress: 0 };
    let mut id_of: HashMap<u64, u32, BuildHasherDefault<Fx>> = HashMap::default();
    let mut joints = vec![root];
    id_of.insert(root.key(), 0);
    // Per joint state, its safe moves (consecutive in `edges`), each with its outcomes in `outs`.
    let mut first_edge: Vec<u32> = Vec::new();
    let mut edges: Vec<Edge> = Vec::new();
    let mut outs: Vec<Out> = Vec::new();
    let mut stochastic = false;
    let mut head = 0;
    let mut scratch: Vec<Option<(Joint, Out)>> = Vec::new();
    while head < joints.len() {
        let j = joints[head];
        head += 1;
        first_edge.push(edges.len() as u32);
        let (robot, action) = pl.robot(j);
        let outcomes = &inp.mdp.states[robot.0 as usize].actions[action as usize].outcomes;
        stochastic |= outcomes.len() > 1;
        for mi in 0..pl.moves[j.pose as usize].len() {
            scratch.clear();
            scratch.extend(outcomes.iter().map(|&(s2, p)| pl.next(j, mi, s2).map(|(n, o)| (n, Out { p, ..o }))));
            let safe = scratch.iter().all(Option::is_some);
            let first = outs.len() as u32;
            for (n, o) in scratch.iter().flatten() {
                let fresh = joints.len() as u32;
                let id = *id_of.entry(n.key()).or_insert(fresh);
                if id == fresh {
                    joints.push(*n);
                    if joints.len() > inp.max_states {
                        return Err(PlanError::TooLarge(inp.max_states));
                    }
                }
                if safe {
                    outs.push(Out { to: id, ..*o });
                }
            }
            if safe {
                edges.push(Edge { mv: mi as u8, first, len: outs.len() as u32 - first });
            }
        }
    }
    let n = joints.len();
    first_edge.push(edges.len() as u32);
    let edges_of = |x: usize| &edges[first_edge[x] as usize..first_edge[x + 1] as usize];
    let outs_of = |e: &Edge| &outs[e.first as usize..(e.first + e.len) as usize];
    // The safe core: joint states from which safe moves can go on forever.
    let mut core = vec![true; n];
    loop {
        let mut changed = false;
        for x in (0..n).rev() {
            if core[x] && !edges_of(x).iter().any(|e| outs_of(e).iter().all(|o| core[o.to as usize])) {
                core[x] = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    // Almost-sure completion of a round inside the core: joint states are
    // the human's (player-1) nodes, each core move a random node, and one
    // target node stands for "the round is complete".
    let core_edges: Vec<Vec<u32>> = (0..n)
        .map(|x| {
            (first_edge[x]..first_edge[x + 1])
                .filter(|&e| core[x] && outs_of(&edges[e as usize]).iter().all(|o| o.completes || core[o.to as usize]))
                .collect()
        })
        .collect();
    let (win, val) = if stochastic {
        round_values_stochastic(n, &edges, &outs, &core_edges)
    } else {
        round_values_deterministic(n, &edges, &outs, &core_edges)
    };
    let value = |val: &[f64], e: u32| -> f64 {
        1.0 + outs_of(&edges[e as usize])
            .iter()
            .map(|o| if o.completes { 0.0 } else { o.p * val[o.to as usize] })
            .sum::<f64>()
    };
    let choice: Vec<Option<u32>> = (0..n)
        .map(|x| {
            if win[x] {
                let best = val[x];
                core_edges[x]
                    .iter()
                    .copied()
                    .find(|&e| win[n + e as usize] && value(&val, e) <= best + 1e-9 * (1.0 + best))
            } else if core[x] {
                core_edges[x].first().copied()
            } else {
                edges_of(x).first().map(|_| first_edge[x])
            }
        })
        .collect();
    if !win[0] {
        return Err(PlanError::NoCycle);
    }
    // The nominal run.
    let mut seen = vec![u32::MAX; n];
    let mut run: Vec<(u32, u32, usize)> = Vec::new(); // (joint, edge, outcome)
    let mut x = 0u32;
    while seen[x as usize] == u32::MAX {
        seen[x as usize] = run.len() as u32;
        let Some(e) = choice[x as usize] else { return Err(PlanError::NoCycle) };
        let os = outs_of(&edges[e as usize]);
        let oi = (0..os.len()).reduce(|a, b| if os[b].p > os[a].p { b } else { a }).expect("an outcome");
        run.push((x, e, oi));
        x = os[oi].to;
    }
    let entry = seen[x as usize] as usize;
    let record = |&(x, e, oi): &(u32, u32, usize)| -> PlanStep {
        let j = joints[x as usize];
        let edge = edges[e as usize];
        let o = outs_of(&edge)[oi];
        let next = joints[o.to as usize];
        let (robot, action) = pl.robot(j);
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
    let prefix: Vec<PlanStep> = run[..entry].iter().map(record).collect();
    let cycle: Vec<PlanStep> = run[entry..].iter().map(record).collect();
    let mut policy = MovePolicy {
        dfa_states: inp.dfa.num_states() as u32,
        trays: inp.layout.trays.len() as u32,
        poses: pl.poses.clone(),
        keys: String::new(),
        moves: String::new(),
    };
    let mut entries: Vec<(u64, HumanMove)> = (0..n)
        .filter_map(|x| {
            let j = joints[x];
            let e = choice[x]?;
            let v = inp.game.p1[j.p1 as usize];
            let k = policy.key(v.robot.0, v.q.0, j.delivering, j.pose, j.inv.0, j.progress);
            Some((k, pl.moves[j.pose as usize][edges[e as usize].mv as usize].1))
        })
        .collect();
    entries.sort_unstable_by_key(|e| e.0);
    let (dfa_states, trays) = (policy.dfa_states, policy.trays);
    policy = MovePolicy::encode(dfa_states, trays, std::mem::take(&mut policy.poses), &entries);
    Ok(NextMovePlan { prefix, cycle, nominal: stochastic, policy })
}

/// Which joint states (then which moves: indices `n + e`) complete a round
/// almost surely, and the fewest expected steps to the end of the round, for
/// a robot with random outcomes: almost-sure reachability (the human as
/// player 1, outcomes as chance), then value iteration from the rank
/// strategy's values (an upper bound of a proper policy, so every iterate
/// stays proper).
fn round_values_stochastic(n: usize, edges: &[Edge], outs: &[Out], core_edges: &[Vec<u32>]) -> (Vec<bool>, Vec<f64>) {
    let outs_of = |e: &Edge| &outs[e.first as usize..(e.first + e.len) as usize];
    let t = (n + edges.len()) as u32;
    let mut g = Graph::with_capacity(n + edges.len() + 1, outs.len() + edges.len() + 1);
    for ce in core_edges {
        g.push(Kind::P1, ce.iter().map(|&e| n as u32 + e));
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
            let best = core_edges[x as usize]
                .iter()
                .filter(|&&e| sol.win[n + e as usize])
                .map(|&e| value(&val, e))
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
fn round_values_deterministic(
    n: usize,
    edges: &[Edge],
    outs: &[Out],
    core_edges: &[Vec<u32>],
) -> (Vec<bool>, Vec<f64>) {
    let mut dist = vec![u32::MAX; n];
    let mut rev_start = vec![0u32; n + 1];
    let mut queue: Vec<u32> = Vec::new();
    for (x, ce) in core_edges.iter().enumerate() {
        for &e in ce {
            let o = outs[edges[e as usize].first as usize];
            if o.completes {
                if dist[x] == u32::MAX {
                    dist[x] = 1;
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
    for (x, ce) in core_edges.iter().enumerate() {
        for &e in ce {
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
