//! Plans computed from the model: the robot's delivery walk after the task is
//! accepted, and the NextMove advice, a shortest cyclic plan of concrete human
//! moves (the human treated as fully controllable).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use layout::{HumanMove, Inventories, Inventory, Layout, Pose, Target};
use ltlf::Dfa;
use serde::{Deserialize, Serialize};

use crate::assume::{Strategy, expected_steps};
use crate::game::{Game, P1Id};
use crate::mdp::{Mdp, RobotStateId};
use crate::solve::{Graph, Kind, Mode, Solution, almost_sure};

/// The robot's delivery plan: per robot state, the action to take, or `None`
/// when the plate cannot be reached almost surely from there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Delivery {
    /// Action index per robot state.
    pub action: Vec<Option<u32>>,
    /// Robot states that deliver (labelled `delivery_r`).
    pub delivery_states: Vec<RobotStateId>,
}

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

/// One step of the NextMove plan and the state it leads to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanStep {
    /// The advised human move (`up`, `reach-down`, `wait`, `withdraw`, ...).
    pub human_move: HumanMove,
    /// The robot's action in this step (its name).
    pub robot_action: String,
    /// The human's pose after the step.
    pub human: Pose,
    /// The robot's state after the step.
    pub robot: RobotStateId,
    /// The DFA state after the step (of the restarted task after a delivery;
    /// `None` while the robot walks to deliver).
    pub dfa: Option<u32>,
    /// The human delivers a burger in this step.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub human_burger: bool,
    /// The robot delivers in this step (the task restarts).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub robot_delivers: bool,
}

/// The NextMove advice: a prefix from the initial state, then a cycle repeated forever.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NextMovePlan {
    /// Steps from the initial state to the start of the cycle.
    pub prefix: Vec<PlanStep>,
    /// The cycle; each pass completes the robot's task and delivery and one human burger.
    pub cycle: Vec<PlanStep>,
    /// Robot outcomes were resolved to their most likely outcome (stochastic robots).
    pub nominal: bool,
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
        self.0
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

const FLAG_ROBOT: u64 = 1 << 62;
const FLAG_HUMAN: u64 = 1 << 63;
const KEY_MASK: u64 = !(FLAG_ROBOT | FLAG_HUMAN);

#[derive(Clone, Copy)]
struct Succ {
    key: u64,
    human_burger: bool,
    robot_delivers: bool,
    mv: u8,
}

struct Planner<'a> {
    inp: &'a PlanInput<'a>,
    poses: Vec<Pose>,
    /// Per pose: (next pose index, move, human valuation bits).
    moves: Vec<Vec<(u32, HumanMove, u32)>>,
    n1: u32,
    nominal: bool,
}

fn key(phase: u32, pose: u32, inv: Inventory) -> u64 {
    (phase as u64) << 40 | (pose as u64) << 24 | inv.0 as u64
}

fn unkey(k: u64) -> (u32, u32, Inventory) {
    let k = k & KEY_MASK;
    ((k >> 40) as u32, (k >> 24 & 0xffff) as u32, Inventory((k & 0xff_ffff) as u32))
}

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
        Planner { inp, poses, moves, n1: inp.game.p1.len() as u32, nominal: false }
    }

    fn nominal_outcome(&mut self, s: RobotStateId, a: u32) -> RobotStateId {
        let out = &self.inp.mdp.states[s.0 as usize].actions[a as usize].outcomes;
        if out.len() > 1 {
            self.nominal = true;
        }
        out.iter().copied().reduce(|x, y| if y.1 > x.1 { y } else { x }).expect("an outcome").0
    }

    fn successors(&mut self, k: u64) -> Vec<Succ> {
        let k = k & KEY_MASK;
        let inp = self.inp;
        let (phase, pose, inv) = unkey(k);
        let (robot, action) = if phase < self.n1 {
            let v = inp.game.p1[phase as usize];
            (v.robot, inp.strategy.action[phase as usize])
        } else {
            let s = RobotStateId(phase - self.n1);
            (s, inp.delivery.action[s.0 as usize].unwrap_or(0))
        };
        let s2 = self.nominal_outcome(robot, action);
        let robot_reach = inp.mdp.states[s2.0 as usize].pose.and_then(|p| p.reach);
        let mut out = Vec::new();
        for (mi, &(np, _, sigma)) in self.moves[pose as usize].iter().enumerate() {
            let human_reach = self.poses[np as usize].reach;
            let inv2 = Inventories { human: inv, robot: Inventory::default() };
            let ex = inp.layout.exchange(human_reach, robot_reach, inv2);
            if ex.collision.is_some() {
                continue;
            }
            let inv_next = inp.layout.apply(&ex, inv2).human;
            let (phase2, delivered) = if phase < self.n1 {
                let v = inp.game.p1[phase as usize];
                let q2 = inp.dfa.step(v.q, inp.game.letter(sigma, s2));
                let Some(w) = inp.game.p1_of(s2, q2) else { continue };
                if !inp.coop.win[w.0 as usize] {
                    continue;
                }
                if inp.game.accepting[w.0 as usize] { (self.n1 + s2.0, false) } else { (w.0, false) }
            } else if inp.delivery.delivery_states.contains(&s2) {
                match inp.game.p1_of(s2, inp.dfa.initial()) {
                    Some(w) => (w.0, true),
                    None => continue,
                }
            } else {
                (self.n1 + s2.0, false)
            };
            out.push(Succ {
                key: key(phase2, np, inv_next),
                human_burger: ex.human_burger,
                robot_delivers: delivered,
                mv: mi as u8,
            });
        }
        out
    }

    fn step_record(&mut self, from: u64, s: Succ) -> PlanStep {
        let inp = self.inp;
        let (phase, pose, _) = unkey(from);
        let (robot, action) = if phase < self.n1 {
            (inp.game.p1[phase as usize].robot, inp.strategy.action[phase as usize])
        } else {
            let r = RobotStateId(phase - self.n1);
            (r, inp.delivery.action[r.0 as usize].unwrap_or(0))
        };
        let (phase2, pose2, _) = unkey(s.key);
        let robot2 = if phase2 < self.n1 { inp.game.p1[phase2 as usize].robot } else { RobotStateId(phase2 - self.n1) };
        let sigma = self.moves[pose as usize][s.mv as usize].2;
        let dfa = if phase < self.n1 {
            Some(inp.dfa.step(inp.game.p1[phase as usize].q, inp.game.letter(sigma, robot2)).0)
        } else if s.robot_delivers {
            Some(inp.dfa.initial().0)
        } else {
            None
        };
        PlanStep {
            human_move: self.moves[pose as usize][s.mv as usize].1,
            robot_action: inp.mdp.states[robot.0 as usize].actions[action as usize].name.clone(),
            human: self.poses[pose2 as usize],
            robot: robot2,
            dfa,
            human_burger: s.human_burger,
            robot_delivers: s.robot_delivers,
        }
    }
}

/// The shortest cyclic NextMove plan: a cycle, as short as possible, entered
/// by the shortest prefix from the initial state, in which the robot (following its strategy and
/// delivery plan) completes its task and delivers, and the human completes
/// and delivers a burger, with no collision and no step out of the
/// cooperative region. Ties go to the earliest-found cycle (moves in the fixed
/// order up, down, left, right, wait).
pub fn next_move(inp: &PlanInput<'_>) -> Result<NextMovePlan, PlanError> {
    let mut pl = Planner::new(inp);
    let start_pose = pl.poses.iter().position(|&p| p == Pose::at(inp.layout.human.start)).expect("start pose") as u32;
    let root: P1Id = inp.game.roots[0];
    let k0 = key(root.0, start_pose, Inventory::default());
    // Forward search from the initial state; joint states get dense ids in
    // discovery order, and their successors a compressed adjacency.
    let mut id_of: HashMap<u64, u32, BuildHasherDefault<Fx>> = HashMap::default();
    let mut keys = vec![k0];
    id_of.insert(k0, 0);
    let mut parent: Vec<(u32, Succ)> =
        vec![(u32::MAX, Succ { key: k0, human_burger: false, robot_delivers: false, mv: 0 })];
    let mut start: Vec<u32> = vec![0];
    let mut adj: Vec<(u32, Succ)> = Vec::new();
    let mut anchors: Vec<u32> = Vec::new();
    let mut head = 0;
    while head < keys.len() {
        let k = keys[head];
        for s in pl.successors(k) {
            let next_id = keys.len() as u32;
            let id = *id_of.entry(s.key).or_insert(next_id);
            if id == next_id {
                keys.push(s.key);
                parent.push((head as u32, s));
                if keys.len() > inp.max_states {
                    return Err(PlanError::TooLarge(inp.max_states));
                }
            }
            if s.human_burger && !anchors.contains(&id) {
                anchors.push(id);
            }
            adj.push((id, s));
        }
        start.push(adj.len() as u32);
        head += 1;
    }
    let n = keys.len();
    // Shortest cycle through each anchor (a state right after a human burger)
    // that contains a robot delivery and a human burger: breadth-first over
    // (state, flags), flags = 1 robot delivered, 2 human burger.
    let mut stamp = vec![u32::MAX; 4 * n];
    let mut back = vec![(0u32, 0u32); 4 * n]; // (previous node*4+flags, edge index)
    let mut best: Option<(usize, u32, Vec<u32>)> = None; // (length, anchor, edge indices)
    for (ai, &a) in anchors.iter().enumerate() {
        let bound = best.as_ref().map_or(usize::MAX, |b| b.0);
        let goal = a as usize * 4 + 3;
        let mut frontier = vec![a * 4];
        stamp[a as usize * 4] = ai as u32;
        let mut depth = 0;
        let mut found = false;
        while !frontier.is_empty() && depth + 1 < bound && !found {
            depth += 1;
            let mut next = Vec::new();
            'level: for &x in &frontier {
                let (v, flags) = ((x / 4) as usize, x % 4);
                for ei in start[v]..start[v + 1] {
                    let (w, s) = adj[ei as usize];
                    let f = flags | u32::from(s.robot_delivers) | u32::from(s.human_burger) << 1;
                    let y = w as usize * 4 + f as usize;
                    if stamp[y] != ai as u32 {
                        stamp[y] = ai as u32;
                        back[y] = (x, ei);
                        if y == goal {
                            found = true;
                            break 'level;
                        }
                        next.push(y as u32);
                    }
                }
            }
            frontier = next;
        }
        if found {
            let mut edges = Vec::new();
            let mut y = goal as u32;
            loop {
                let (x, ei) = back[y as usize];
                edges.push(ei);
                if x == a * 4 {
                    break;
                }
                y = x;
            }
            edges.reverse();
            best = Some((depth, a, edges));
        }
    }
    let Some((_, _, mut cycle_edges)) = best else { return Err(PlanError::NoCycle) };
    // Enter the cycle where it is closest to the initial state: rotate it to
    // start at that state (ids are in breadth-first order, so parents come first).
    let src_of = |ei: u32| start.partition_point(|&st| st <= ei) as u32 - 1;
    let mut dist = vec![0u32; n];
    for v in 1..n {
        dist[v] = dist[parent[v].0 as usize] + 1;
    }
    let entry = (0..cycle_edges.len()).min_by_key(|&i| (dist[src_of(cycle_edges[i]) as usize], i)).expect("a cycle");
    cycle_edges.rotate_left(entry);
    let anchor = src_of(cycle_edges[0]);
    let mut prefix_path = Vec::new();
    let mut v = anchor;
    while v != 0 {
        let (p, s) = parent[v as usize];
        prefix_path.push((keys[p as usize], s));
        v = p;
    }
    prefix_path.reverse();
    let cycle: Vec<(u64, Succ)> =
        cycle_edges.iter().map(|&ei| (keys[src_of(ei) as usize], adj[ei as usize].1)).collect();
    let prefix = prefix_path.into_iter().map(|(p, s)| pl.step_record(p, s)).collect();
    let cycle = cycle.into_iter().map(|(p, s)| pl.step_record(p, s)).collect();
    Ok(NextMovePlan { prefix, cycle, nominal: pl.nominal })
}
