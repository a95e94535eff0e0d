//! Sufficiency checks of fairness assumptions without building a fair game:
//! one graph of the undetermined nodes, made once with its predecessors,
//! solved for each live set with the fair nodes handled in place.
//!
//! Every fair game of a live set lies between two games whose regions are
//! already known: a node the robot wins alone (against any player 2) wins in
//! every fair game, and a node even cooperation cannot win is lost in every
//! one. Only the nodes in between (about half of a kitchen's game) can
//! change with the live set, so the checker keeps those, the group nodes of
//! their player-2 nodes, and two sinks (won, lost) that the rest collapses
//! to.
//!
//! [`crate::solve::fair_graph`] makes a live player-2 node `u` a random node
//! whose successors are a copy of `u` (an adversarial player-2 node with all
//! of `u`'s edges) and the targets of its live edges. Here the copy is two
//! flags and a counter beside `u`, and the live edges are flags on their
//! group nodes (each group node has one predecessor, its player-2 node), so
//! a check writes a few flags instead of a graph. The region it finds is the
//! fair game's ([`crate::assume::sufficient`], which builds the fair game, is
//! its oracle in the tests).

use crate::game::{BaseGraph, Game, GroupId};
use crate::solve::{Graph, Kind, LOSING, Solution};

/// Not a local node.
const NONE: u32 = u32::MAX;

/// The undetermined part of a game under one removed set, ready for checks.
#[derive(Debug)]
pub(crate) struct FairChecker {
    graph: Graph,
    pstart: Vec<u32>,
    pred: Vec<u32>,
    target: Vec<bool>,
    /// Game node -> local node ([`NONE`] for the collapsed ones).
    local: Vec<u32>,
    /// Local node -> game node (the two sinks last, as [`NONE`]).
    global: Vec<u32>,
    /// Roots that are cooperatively winning but not won alone, as local nodes.
    roots: Vec<u32>,
    /// Offset of the group nodes among the game's nodes.
    groups_at: u32,
}

impl FairChecker {
    /// The checker for the game without the groups in `removed`; `coop` is
    /// the cooperative region and `alone` the robot's own region (on the
    /// same removed set).
    pub(crate) fn new(game: &Game, removed: &[bool], coop: &Solution, alone: &Solution) -> FairChecker {
        let base = game.base_graph(Some(removed));
        let g = &base.graph;
        let n1 = game.p1.len() as u32;
        let n2 = game.p2.len() as u32;
        let open = |v: usize| coop.win[v] && !alone.win[v];
        let mut local = vec![NONE; g.len()];
        let mut global = Vec::new();
        for (v, l) in local.iter_mut().enumerate() {
            // A group node of an undetermined player-2 node stays even when
            // its own region is known: a live edge is a flag on it.
            let of_open_p2 =
                v >= (n1 + n2) as usize && open(game.node_of_p2(game.groups[v - (n1 + n2) as usize].p2) as usize);
            if open(v) || of_open_p2 {
                *l = global.len() as u32;
                global.push(v as u32);
            }
        }
        let won = global.len() as u32;
        let lost = won + 1;
        let mut graph = Graph::with_capacity(global.len() + 2, 0);
        let mut target = Vec::with_capacity(global.len() + 2);
        for &v in &global {
            let vi = v as usize;
            if open(vi) {
                let succ = g.successors(v).iter().map(|&w| match local[w as usize] {
                    NONE if alone.win[w as usize] => won,
                    NONE => lost,
                    l => l,
                });
                graph.push(g.kind[vi], succ);
                target.push(false); // accepting nodes are won alone
            } else {
                // A known group node: won (a target) or lost (a dead end).
                graph.push(g.kind[vi], std::iter::empty());
                target.push(alone.win[vi]);
            }
        }
        graph.push(Kind::P1, std::iter::empty());
        target.push(true);
        graph.push(Kind::P1, std::iter::empty());
        target.push(false);
        global.extend([NONE, NONE]);
        let (pstart, pred) = graph.predecessors();
        let roots = game
            .roots
            .iter()
            .map(|r| r.0 as usize)
            .filter(|&r| coop.win[r] && !alone.win[r])
            .map(|r| local[r])
            .collect();
        FairChecker { graph, pstart, pred, target, local, global, roots, groups_at: n1 + n2 }
    }

    /// The checker over the whole graph `base` (nothing collapsed, local
    /// nodes are the game's), for a solve whose ranks are wanted.
    pub(crate) fn whole(base: BaseGraph, groups_at: u32) -> FairChecker {
        let BaseGraph { mut graph, mut target, .. } = base;
        let n = graph.len();
        graph.push(Kind::P1, std::iter::empty());
        target.push(true);
        graph.push(Kind::P1, std::iter::empty());
        target.push(false);
        let (pstart, pred) = graph.predecessors();
        let local = (0..n as u32).collect();
        let global = (0..n as u32).chain([NONE, NONE]).collect();
        FairChecker { graph, pstart, pred, target, local, global, roots: Vec::new(), groups_at }
    }

    /// The checker's graph (on the whole graph, the game's base graph).
    pub(crate) fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Whether a local node is a target.
    pub(crate) fn is_target(&self, v: u32) -> bool {
        self.target[v as usize]
    }

    /// The local start flags of game-node flags `win` (a region of a game in
    /// which player 1 is at least as strong).
    pub(crate) fn localize(&self, win: &[bool]) -> Vec<bool> {
        let mut start: Vec<bool> = self.global.iter().map(|&v| v == NONE || win[v as usize]).collect();
        let lost = start.len() - 1;
        start[lost] = false;
        start
    }

    /// Whether the live groups suffice (every cooperatively winning root is
    /// won), and the local region; the solve starts below `start` (local
    /// flags that contain the region, from [`FairChecker::localize`]).
    pub(crate) fn check(&self, live: &[GroupId], start: &[bool]) -> (bool, Vec<bool>) {
        let (win, _) = self.region(live, start.to_vec());
        (self.roots.iter().all(|&r| win[r as usize]), win)
    }

    /// The almost-sure region of the fair game of `live` and its attractor
    /// ranks, as local flags: `nu Y. mu X. target | Pre(X, Y)`, with each
    /// live player-2 node `u` a random node over its copy and its live
    /// targets, the copy an adversarial player-2 node over all of `u`'s
    /// successors. On the whole graph ([`FairChecker::whole`]) the ranks are
    /// the fair game's (a fair node's is one more than its lowest live
    /// successor's: its copy ranks above all of them).
    pub(crate) fn region(&self, live: &[GroupId], mut in_y: Vec<bool>) -> (Vec<bool>, Vec<u32>) {
        let g = &self.graph;
        let n = g.len();
        // Per live player-2 node: its index among the fair nodes.
        let mut fair = vec![NONE; n];
        let mut live_node = vec![false; n];
        let mut fair_nodes: Vec<u32> = Vec::new();
        for e in live {
            let w = self.local[(self.groups_at + e.0) as usize];
            assert_ne!(w, NONE, "a live group of an undetermined player-2 node");
            let u = self.pred[self.pstart[w as usize] as usize];
            live_node[w as usize] = true;
            if fair[u as usize] == NONE {
                fair[u as usize] = fair_nodes.len() as u32;
                fair_nodes.push(u);
            }
        }
        let k = fair_nodes.len();
        let mut copy_y = vec![true; k];
        let mut copy_x = vec![false; k];
        let mut copy_need = vec![0u32; k];
        let mut rank = vec![LOSING; n];
        let mut need = vec![0u32; n];
        let mut queue: Vec<u32> = Vec::with_capacity(n);
        loop {
            rank.fill(LOSING);
            copy_x.fill(false);
            queue.clear();
            for v in 0..n {
                if !in_y[v] {
                    continue;
                }
                if self.target[v] {
                    rank[v] = 0;
                    queue.push(v as u32);
                    continue;
                }
                let succ = g.successors(v as u32);
                need[v] = match g.kind[v] {
                    _ if succ.is_empty() => u32::MAX, // a dead end never reaches the target
                    Kind::P1 => 1,
                    Kind::P2 if fair[v] != NONE => {
                        // The copy needs every successor; the fair node one
                        // of its successors in X, all of them in Y.
                        let f = fair[v] as usize;
                        copy_need[f] = succ.len() as u32;
                        let live_in_y = succ.iter().all(|&w| !live_node[w as usize] || in_y[w as usize]);
                        if copy_y[f] && live_in_y { 1 } else { u32::MAX }
                    }
                    Kind::P2 => succ.len() as u32,
                    Kind::Random => {
                        if succ.iter().all(|&w| in_y[w as usize]) {
                            1
                        } else {
                            u32::MAX
                        }
                    }
                };
            }
            let mut head = 0;
            while head < queue.len() {
                let w = queue[head] as usize;
                head += 1;
                let r = rank[w] + 1;
                let from_group = g.kind[w] == Kind::Random;
                for &v in &self.pred[self.pstart[w] as usize..self.pstart[w + 1] as usize] {
                    let vi = v as usize;
                    if !in_y[vi] {
                        continue;
                    }
                    if from_group && fair[vi] != NONE {
                        // The copy counts its successors down; the fair
                        // node is reached through a live one (when the copy
                        // is, every successor is, the live ones too).
                        let f = fair[vi] as usize;
                        if copy_y[f] && !copy_x[f] {
                            copy_need[f] -= 1;
                            copy_x[f] = copy_need[f] == 0;
                        }
                        if live_node[w] && rank[vi] == LOSING && need[vi] != u32::MAX {
                            rank[vi] = r;
                            queue.push(v);
                        }
                        continue;
                    }
                    if rank[vi] != LOSING || need[vi] == u32::MAX {
                        continue;
                    }
                    need[vi] -= 1;
                    if need[vi] == 0 {
                        rank[vi] = r;
                        queue.push(v);
                    }
                }
            }
            // Y := X, for the nodes and the copies.
            let mut changed = false;
            for v in 0..n {
                if in_y[v] && rank[v] == LOSING {
                    in_y[v] = false;
                    changed = true;
                }
            }
            for f in 0..k {
                if copy_y[f] && !copy_x[f] {
                    copy_y[f] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        (in_y, rank)
    }

    /// The region as game-node flags: the local region, and the collapsed
    /// nodes' known one (won alone, or lost even with cooperation).
    pub(crate) fn globalize(&self, local: &[bool], alone: &Solution) -> Vec<bool> {
        let mut win = alone.win.clone();
        for (l, &v) in self.global.iter().enumerate() {
            if v != NONE {
                win[v as usize] = local[l];
            }
        }
        win
    }
}
