//! The NextMove planner's joint graph (each joint state's safe moves and
//! their outcomes) and the round values over its core: which joint states
//! complete a round almost surely, and in how many expected steps.

use super::base::Joint;
use crate::assume::expected_steps;
use crate::solve::{Graph, Kind, Mode, almost_sure};

/// One robot outcome of a human move.
#[derive(Clone, Copy, Debug)]
pub(super) struct Out {
    pub(super) to: u32,
    pub(super) p: f64,
    /// The round ends in this step.
    pub(super) completes: bool,
    pub(super) human_burger: bool,
    pub(super) robot_delivers: bool,
}

/// A human move that is safe whatever the robot's outcome.
#[derive(Clone, Copy, Debug)]
pub(super) struct Edge {
    pub(super) mv: u8,
    pub(super) first: u32,
    pub(super) len: u32,
}

/// The joint states reachable from the start, and their safe moves.
pub(super) struct JointGraph {
    pub(super) joints: Vec<Joint>,
    /// Per joint state, its base state.
    pub(super) joint_base: Vec<u32>,
    /// Per joint state, its first safe move in `edges` (and one past the last).
    pub(super) first_edge: Vec<u32>,
    pub(super) edges: Vec<Edge>,
    /// Each edge's outcomes, consecutive.
    pub(super) outs: Vec<Out>,
    /// Some robot action has several outcomes.
    pub(super) stochastic: bool,
}

impl JointGraph {
    pub(super) fn edges_of(&self, x: usize) -> &[Edge] {
        &self.edges[self.first_edge[x] as usize..self.first_edge[x + 1] as usize]
    }

    pub(super) fn outs_of(&self, e: &Edge) -> &[Out] {
        &self.outs[e.first as usize..(e.first + e.len) as usize]
    }
}

/// The core moves of each joint state: safe moves from a core state all of
/// whose outcomes stay in the core or end the round, in move order.
pub(super) struct CoreEdges<'a> {
    pub(super) first_edge: &'a [u32],
    /// Per edge, whether it is a core move.
    pub(super) in_core: Vec<bool>,
}

impl CoreEdges<'_> {
    /// The core moves of joint state `x`, as edge numbers.
    pub(super) fn of(&self, x: usize) -> impl Iterator<Item = u32> + '_ {
        (self.first_edge[x]..self.first_edge[x + 1]).filter(|&e| self.in_core[e as usize])
    }
}

/// Which joint states (then which moves: indices `n + e`) complete a round
/// almost surely, and the fewest expected steps to the end of the round, for
/// a robot with random outcomes: almost-sure reachability (the human as
/// player 1, outcomes as chance), then value iteration from the rank
/// strategy's values (an upper bound of a proper policy, so every iterate
/// stays proper).
pub(super) fn round_values_stochastic(
    n: usize,
    edges: &[Edge],
    outs: &[Out],
    core_edges: &CoreEdges,
) -> (Vec<bool>, Vec<f64>) {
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
pub(super) fn round_values_deterministic(
    n: usize,
    edges: &[Edge],
    outs: &[Out],
    core_edges: &CoreEdges,
) -> (Vec<bool>, Vec<f64>) {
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
