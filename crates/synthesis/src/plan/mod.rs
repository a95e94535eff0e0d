//! Plans computed from the model: the robot's delivery walk after the task is
//! accepted, and the NextMove advice, a policy of concrete human moves over
//! the joint state of robot, task automaton and human (the human treated as
//! fully controllable, the robot's outcomes as chance), so that the advice
//! re-plans from wherever a robot outcome leaves both.

mod base;
mod rounds;

use layout::{Exchange, HumanMove, Inventories, Inventory, Pose};

use crate::assume::expected_steps;
use crate::mdp::{Mdp, RobotStateId};
use crate::solve::{Graph, Kind, Mode, almost_sure};
use tables::MovePolicy;

pub use self::base::PlanInput;
use self::base::{Base, Joint, JointIndex, Planner};
use self::rounds::{CoreEdges, Edge, JointGraph, Out, round_values_deterministic, round_values_stochastic};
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
    Ok(NextMovePlan { prefix, cycle, nominal: g.stochastic, policy: Some(policy), bounded: None })
}

/// The bounded NextMove plan, for kitchens past the exact planner's budget
/// (`exact_error` says why the exact one gave no policy): no table (the
/// kitchen decides each move as it steps, by the rule [`tables::BOUNDED_RULE`])
/// and no nominal run.
pub fn bounded(inp: &PlanInput<'_>, exact_error: String) -> NextMovePlan {
    bounded_plan(inp.mdp, tables::BOUNDED_RULE, inp.max_states, exact_error)
}

/// The bounded NextMove plan of a kitchen with `humans` humans (2 or more),
/// by the rule [`tables::BOUNDED_CROWD_RULE`]: the exact planner is for one
/// human and is not tried.
pub fn bounded_for_humans(mdp: &Mdp, humans: usize) -> NextMovePlan {
    let why = format!("not tried (the exact planner is for one human, not {humans})");
    bounded_plan(mdp, tables::BOUNDED_CROWD_RULE, 0, why)
}

fn bounded_plan(mdp: &Mdp, rule: &str, exact_budget: usize, exact_error: String) -> NextMovePlan {
    let stochastic = mdp.states.iter().any(|s| s.actions.iter().any(|a| a.outcomes.len() > 1));
    NextMovePlan {
        prefix: Vec::new(),
        cycle: Vec::new(),
        nominal: stochastic,
        policy: None,
        bounded: Some(tables::BoundedPlanner { rule: rule.to_string(), exact_budget, exact_error }),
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
