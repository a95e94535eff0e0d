//! The synthesis game (paper Defs. 8-9): robot MDP x human valuations x DFA,
//! built from the initial state (and restart states), with player-2
//! valuations grouped by the successor distribution they cause.

mod classes;

use std::collections::HashMap;

use ltlf::{Dfa, StateId};
use serde::Serialize;

use crate::mdp::{Mdp, RobotStateId};
use crate::solve::{Graph, Kind};

use self::classes::{Class, ClassCache, Scratch, StepCache, human_paths, partition_explicit};

/// A player-1 node: robot decision state and DFA state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct P1Id(pub u32);

/// A player-2 node: robot state, chosen action, DFA state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct P2Id(pub u32);

/// A grouped player-2 edge (and the random node it leads to): all
/// valuations that cause the same successor distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct GroupId(pub u32);

/// A player-1 node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct P1Node {
    /// Robot decision state.
    pub robot: RobotStateId,
    /// DFA state.
    pub q: StateId,
    /// First player-2 child (one per robot action, consecutive).
    pub first_p2: u32,
}

/// A player-2 node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct P2Node {
    /// The player-1 node it comes from.
    pub p1: P1Id,
    /// Index of the robot action in its state's action list.
    pub action: u32,
    /// First group (consecutive).
    pub first_group: u32,
    /// Number of groups.
    pub groups: u32,
}

/// A grouped player-2 edge with its random successor distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Group {
    /// The player-2 node it leaves.
    pub p2: P2Id,
    /// Number of human valuations in the group (up to `2^32`).
    pub size: u64,
    /// The smallest valuation in the group.
    pub witness: u32,
    /// First successor in [`Game::succ`].
    pub first_succ: u32,
    /// Number of successors.
    pub succs: u32,
}

/// Limit on the number of human propositions: valuations are 32-bit words
/// (two humans in a 16-ingredient kitchen). Nothing enumerates them on the
/// symbolic route; the explicit oracle takes at most
/// [`MAX_EXPLICIT_HUMAN_PROPOSITIONS`].
pub const MAX_HUMAN_PROPOSITIONS: usize = 32;

/// Limit of [`Game::build_explicit`], which steps every valuation.
pub const MAX_EXPLICIT_HUMAN_PROPOSITIONS: usize = 20;

/// The synthesis game.
#[derive(Clone, Debug)]
pub struct Game {
    /// Human propositions; bit `i` of a valuation is proposition `i`.
    pub human: Vec<String>,
    /// Player-1 nodes in construction (breadth-first) order; `p1[0]` is the initial node.
    pub p1: Vec<P1Node>,
    /// Player-2 nodes.
    pub p2: Vec<P2Node>,
    /// Grouped player-2 edges.
    pub groups: Vec<Group>,
    /// Random successors of groups: player-1 node and probability.
    pub succ: Vec<(P1Id, f64)>,
    /// DFA state of each player-1 node is accepting.
    pub accepting: Vec<bool>,
    /// The roots the game was built from (the initial node first).
    pub roots: Vec<P1Id>,
    /// Per robot state, the DFA letter bits of its label.
    robot_letter: Vec<u64>,
    /// Per human proposition, its DFA letter bit.
    human_bit: Vec<u64>,
    /// `p1_index[robot * nq + q]`, or `u32::MAX`.
    p1_index: Vec<u32>,
    /// Per DFA proposition, the human proposition it is (its valuation bit).
    human_of_prop: Vec<Option<u32>>,
    nq: usize,
    /// Cubes the symbolic route intersected into valuation classes (its
    /// work, where the explicit route steps `2^|human|` valuations per
    /// player-2 node); 0 on the explicit route.
    pub class_cubes: u64,
    /// The symbolic route's diagram paths per (DFA state, robot label),
    /// kept for [`Game::cubes_of`] (empty on the explicit route).
    class_rows: Vec<Option<Box<[Class]>>>,
    /// Per robot state, its label's number in `class_rows`.
    label_of: Vec<u32>,
    nlabels: usize,
}

/// A game's solver graph without removed edges and without fair nodes
/// ([`Game::base_graph`]).
#[derive(Clone, Debug)]
pub struct BaseGraph {
    /// The graph: player-1 nodes, player-2 nodes, groups.
    pub graph: Graph,
    /// Accepting flags per node.
    pub target: Vec<bool>,
    /// Per group, the index of its edge in `graph.succ` (`u32::MAX` if removed).
    slot: Vec<u32>,
}

impl BaseGraph {
    /// The fair game of the groups in `live` (see [`Game::graph`]); the
    /// base graph itself when none is live.
    pub fn with_live(self, live: Option<&[bool]>) -> (Graph, Vec<bool>) {
        match self.fair(live) {
            Some(x) => x,
            None => (self.graph, self.target),
        }
    }

    /// The fair game of the groups in `live`, or `None` when none is live.
    pub fn fair(&self, live: Option<&[bool]>) -> Option<(Graph, Vec<bool>)> {
        let live = live.filter(|l| l.iter().any(|&x| x))?;
        let mut live_edge = vec![false; self.graph.succ.len()];
        for (e, &l) in live.iter().enumerate() {
            if l && self.slot[e] != u32::MAX {
                live_edge[self.slot[e] as usize] = true;
            }
        }
        let (fg, copies) = crate::solve::fair_graph(&self.graph, &live_edge);
        let mut target = self.target.clone();
        target.extend(copies.iter().map(|&v| self.target[v as usize]));
        Some((fg, target))
    }
}

/// The game grew past its limit of nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the game reached {reached} nodes ({player1} player-1 nodes so far), over the limit of {limit}; \
     raise it with --max-states if the machine has the memory"
)]
pub struct TooLarge {
    /// Nodes when it stopped.
    pub reached: usize,
    /// The limit.
    pub limit: usize,
    /// Player-1 nodes when it stopped.
    pub player1: usize,
}

/// How the game is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Route {
    /// Valuation classes from the DFA's diagram paths.
    Symbolic,
    /// Every valuation stepped (the oracle).
    Explicit,
}

impl Game {
    /// Build the reachable synthesis game from `(mdp.initial, dfa.initial)` and
    /// the extra `restarts` (robot states from which the task restarts at the
    /// DFA's initial state). At each player-2 node the human valuations are
    /// partitioned by the tuple of DFA successors over the action's outcomes
    /// by walking the DFA's transition diagram with the robot's propositions
    /// fixed: the classes come as disjoint cubes, never as a list of the
    /// `2^|human|` valuations. Every human proposition must be one of the
    /// DFA's. The result equals [`Game::build_explicit`]'s.
    pub fn build(mdp: &Mdp, dfa: &Dfa, human: &[String], restarts: &[RobotStateId]) -> Game {
        Game::construct(mdp, dfa, human, restarts, Route::Symbolic, usize::MAX).expect("no limit")
    }

    /// [`Game::build`], stopping with [`TooLarge`] as soon as the game has
    /// more than `max_states` nodes (player-1, player-2 and valuation
    /// classes), before it can exhaust memory.
    pub fn build_bounded(
        mdp: &Mdp,
        dfa: &Dfa,
        human: &[String],
        restarts: &[RobotStateId],
        max_states: usize,
    ) -> Result<Game, TooLarge> {
        Game::construct(mdp, dfa, human, restarts, Route::Symbolic, max_states)
    }

    /// [`Game::build`] by enumerating every human valuation at every
    /// (DFA state, robot label): the reference route, kept as the oracle of
    /// the symbolic one.
    #[doc(hidden)]
    pub fn build_explicit(mdp: &Mdp, dfa: &Dfa, human: &[String], restarts: &[RobotStateId]) -> Game {
        Game::construct(mdp, dfa, human, restarts, Route::Explicit, usize::MAX).expect("no limit")
    }

    /// Nodes of the game: player-1, player-2 and valuation classes.
    pub fn num_nodes(&self) -> usize {
        self.p1.len() + self.p2.len() + self.groups.len()
    }

    fn construct(
        mdp: &Mdp,
        dfa: &Dfa,
        human: &[String],
        restarts: &[RobotStateId],
        route: Route,
        max_states: usize,
    ) -> Result<Game, TooLarge> {
        assert!(human.len() <= MAX_HUMAN_PROPOSITIONS, "checked by the caller");
        assert!(
            route == Route::Symbolic || human.len() <= MAX_EXPLICIT_HUMAN_PROPOSITIONS,
            "the explicit route steps every valuation"
        );
        let nq = dfa.num_states();
        let bit_of = |name: &str| dfa.prop_id(name).map_or(0, |p| 1u64 << p.0);
        let robot_letter: Vec<u64> = mdp
            .states
            .iter()
            .map(|s| {
                (0..mdp.propositions.len())
                    .filter(|&i| s.label >> i & 1 == 1)
                    .fold(0, |acc, i| acc | bit_of(&mdp.propositions[i]))
            })
            .collect();
        let hbits: Vec<u64> = human.iter().map(|h| bit_of(h)).collect();
        // Only the explicit oracle lists the valuations.
        let nv = if route == Route::Explicit { 1usize << human.len() } else { 0 };
        let human_letter: Vec<u64> =
            (0..nv).map(|v| (0..human.len()).filter(|&i| v >> i & 1 == 1).fold(0, |acc, i| acc | hbits[i])).collect();
        // Per DFA proposition, the human proposition it is (bit in a valuation).
        let human_of_prop: Vec<Option<u32>> = (0..dfa.propositions().len())
            .map(|p| human.iter().position(|h| dfa.prop_id(h).is_some_and(|q| q.0 as usize == p)).map(|i| i as u32))
            .collect();
        let mut classes = ClassCache { rows: vec![None; 0], nh: human.len() as u32 };
        let mut labels: Vec<u64> = robot_letter.clone();
        labels.sort_unstable();
        labels.dedup();
        let label_of = robot_letter.iter().map(|l| labels.binary_search(l).expect("present") as u32).collect();
        let mut cache = StepCache { rows: vec![None; labels.len() * nq], labels, label_of };
        classes.rows = vec![None; cache.labels.len() * nq];
        let mut g = Game {
            human: human.to_vec(),
            p1: Vec::new(),
            p2: Vec::new(),
            groups: Vec::new(),
            succ: Vec::new(),
            accepting: Vec::new(),
            roots: Vec::new(),
            robot_letter,
            human_bit: hbits,
            p1_index: vec![u32::MAX; mdp.num_states() * nq],
            nq,
            human_of_prop: human_of_prop.clone(),
            class_cubes: 0,
            class_rows: Vec::new(),
            label_of: Vec::new(),
            nlabels: 0,
        };
        let q0 = dfa.initial();
        let mut roots = vec![mdp.initial];
        roots.extend(restarts.iter().copied().filter(|&r| r != mdp.initial));
        for r in roots {
            let id = g.intern(r, q0, dfa);
            if !g.roots.contains(&id) {
                g.roots.push(id);
            }
        }
        let mut scratch = Scratch { stamp: vec![u32::MAX; nq], slot: vec![0u32; nq], multi: HashMap::new() };
        let mut next = 0usize;
        while next < g.p1.len() {
            if g.num_nodes() > max_states {
                return Err(TooLarge { reached: g.num_nodes(), limit: max_states, player1: g.p1.len() });
            }
            let v = P1Id(next as u32);
            next += 1;
            let node = g.p1[v.0 as usize];
            let state = &mdp.states[node.robot.0 as usize];
            g.p1[v.0 as usize].first_p2 = g.p2.len() as u32;
            for (ai, action) in state.actions.iter().enumerate() {
                let p2 = P2Id(g.p2.len() as u32);
                let first_group = g.groups.len() as u32;
                // Partition valuations by the tuple of DFA successors:
                // `reps` (smallest valuation), `sizes` and the tuples, in
                // increasing order of their smallest valuation.
                let mut reps: Vec<u32> = Vec::new();
                let mut sizes: Vec<u64> = Vec::new();
                let mut tuples: Vec<Vec<u32>> = Vec::new();
                if route == Route::Symbolic {
                    for &(s, _) in &action.outcomes {
                        classes.row(dfa, node.q, s, &cache, &g.robot_letter, &human_of_prop);
                    }
                    let per: Vec<&[Class]> =
                        action.outcomes.iter().map(|&(s, _)| classes.get(node.q, s, &cache)).collect();
                    g.class_cubes += classes.partition(&per, &mut scratch.multi, &mut reps, &mut sizes, &mut tuples);
                } else {
                    for &(s, _) in &action.outcomes {
                        cache.row(dfa, node.q, s, &g.robot_letter, &human_letter);
                    }
                    let rows: Vec<&[u32]> = action.outcomes.iter().map(|&(s, _)| cache.get(node.q, s)).collect();
                    partition_explicit(&rows, nv, p2.0, &mut scratch, &mut reps, &mut sizes);
                    tuples = reps.iter().map(|&rep| rows.iter().map(|r| r[rep as usize]).collect()).collect();
                }
                for (gi, targets) in tuples.iter().enumerate() {
                    g.add_group(p2, sizes[gi], reps[gi], &action.outcomes, targets, dfa);
                }
                g.p2.push(P2Node { p1: v, action: ai as u32, first_group, groups: reps.len() as u32 });
            }
        }
        g.class_rows = std::mem::take(&mut classes.rows);
        g.label_of = cache.label_of;
        g.nlabels = cache.labels.len();
        Ok(g)
    }

    /// A valuation class of player-2 node `p2`: `size` valuations, the
    /// smallest `witness`, leading with each of `outcomes` to the DFA state
    /// of `targets` (one per outcome).
    fn add_group(
        &mut self,
        p2: P2Id,
        size: u64,
        witness: u32,
        outcomes: &[(RobotStateId, f64)],
        targets: &[u32],
        dfa: &Dfa,
    ) {
        let first_succ = self.succ.len() as u32;
        for (oi, &(s, p)) in outcomes.iter().enumerate() {
            let t = self.intern(s, StateId(targets[oi]), dfa);
            self.succ.push((t, p));
        }
        self.groups.push(Group { p2, size, witness, first_succ, succs: outcomes.len() as u32 });
    }

    fn intern(&mut self, robot: RobotStateId, q: StateId, dfa: &Dfa) -> P1Id {
        let key = robot.0 as usize * self.nq + q.0 as usize;
        if self.p1_index[key] == u32::MAX {
            self.p1_index[key] = self.p1.len() as u32;
            self.p1.push(P1Node { robot, q, first_p2: 0 });
            self.accepting.push(dfa.is_accepting(q));
        }
        P1Id(self.p1_index[key])
    }

    /// The player-1 node for `(robot, q)`, if reachable.
    pub fn p1_of(&self, robot: RobotStateId, q: StateId) -> Option<P1Id> {
        let i = *self.p1_index.get(robot.0 as usize * self.nq + q.0 as usize)?;
        (i != u32::MAX).then_some(P1Id(i))
    }

    /// The player-2 children of a player-1 node, one per robot action.
    pub fn actions(&self, v: P1Id) -> std::ops::Range<u32> {
        let first = self.p1[v.0 as usize].first_p2;
        let end = self.p1.get(v.0 as usize + 1).map_or(self.p2.len() as u32, |n| n.first_p2);
        // P1 nodes are expanded in id order, so children are consecutive.
        first..end.max(first)
    }

    /// The groups of a player-2 node.
    pub fn groups_of(&self, u: P2Id) -> std::ops::Range<u32> {
        let n = self.p2[u.0 as usize];
        n.first_group..n.first_group + n.groups
    }

    /// The random successors of a group.
    pub fn successors(&self, e: GroupId) -> &[(P1Id, f64)] {
        let g = self.groups[e.0 as usize];
        &self.succ[g.first_succ as usize..(g.first_succ + g.succs) as usize]
    }

    /// The DFA letter for human valuation `v` and robot state `s`.
    pub fn letter(&self, v: u32, s: RobotStateId) -> u64 {
        let mut l = self.robot_letter[s.0 as usize];
        let mut bits = v;
        while bits != 0 {
            l |= self.human_bit[bits.trailing_zeros() as usize];
            bits &= bits - 1;
        }
        l
    }

    /// Number of human valuations per step, `2^|human|`.
    pub fn valuations(&self) -> u64 {
        1 << self.human.len()
    }

    /// The valuations in a group, in increasing order: the members of the
    /// group's cubes ([`Game::cubes_of`]), so the cost grows with the
    /// group's size, not with `2^|human|`.
    pub fn valuations_of(&self, e: GroupId, mdp: &Mdp, dfa: &Dfa) -> Vec<u32> {
        let nh = self.human.len() as u32;
        let mut out: Vec<u32> = Vec::with_capacity(self.groups[e.0 as usize].size as usize);
        for (care, val) in self.cubes_of(e, mdp, dfa) {
            let free = !care & ((1u64 << nh) - 1) as u32;
            // Every subset of the free bits (Gosper-free: count down the submasks).
            let mut sub = free;
            loop {
                out.push(val | sub);
                if sub == 0 {
                    break;
                }
                sub = (sub - 1) & free;
            }
        }
        out.sort_unstable();
        out
    }

    /// The valuations in a group by stepping every valuation through the
    /// DFA (the oracle of [`Game::valuations_of`]).
    #[doc(hidden)]
    pub fn valuations_of_explicit(&self, e: GroupId, mdp: &Mdp, dfa: &Dfa) -> Vec<u32> {
        let g = self.groups[e.0 as usize];
        let p2 = self.p2[g.p2.0 as usize];
        let p1 = self.p1[p2.p1.0 as usize];
        let action = &mdp.states[p1.robot.0 as usize].actions[p2.action as usize];
        let target: Vec<StateId> = self.successors(e).iter().map(|&(t, _)| self.p1[t.0 as usize].q).collect();
        (0..self.valuations() as u32)
            .filter(|&v| {
                action.outcomes.iter().zip(&target).all(|(&(s, _), &t)| dfa.step(p1.q, self.letter(v, s)) == t)
            })
            .collect()
    }

    /// A group's valuations as disjoint cubes `(care, value)` over the human
    /// bits: the DFA's diagram paths to the group's targets, one per robot
    /// outcome, intersected.
    pub fn cubes_of(&self, e: GroupId, mdp: &Mdp, dfa: &Dfa) -> Vec<(u32, u32)> {
        let g = self.groups[e.0 as usize];
        let p2 = self.p2[g.p2.0 as usize];
        let p1 = self.p1[p2.p1.0 as usize];
        let action = &mdp.states[p1.robot.0 as usize].actions[p2.action as usize];
        let human_of_prop = &self.human_of_prop;
        let mut parts: Vec<(u32, u32)> = vec![(0, 0)];
        for (&(s, _), &(t, _)) in action.outcomes.iter().zip(self.successors(e)) {
            let want = self.p1[t.0 as usize].q;
            let mut next = Vec::new();
            let cached = self
                .class_rows
                .get(p1.q.0 as usize * self.nlabels + *self.label_of.get(s.0 as usize).unwrap_or(&0) as usize)
                .and_then(|r| r.as_deref());
            let paths: Vec<(StateId, (u32, u32))> = match cached {
                Some(row) => row.iter().map(|c| (StateId(c.target), (c.care, c.val))).collect(),
                None => human_paths(dfa, p1.q, self.robot_letter[s.0 as usize], human_of_prop),
            };
            for (_, (c2, v2)) in paths.into_iter().filter(|(q, _)| *q == want) {
                for &(c, v) in &parts {
                    if (v ^ v2) & c & c2 == 0 {
                        next.push((c | c2, v | v2));
                    }
                }
            }
            parts = next;
        }
        parts
    }

    /// Node numbering of [`Game::graph`]: player-1 nodes, then player-2, then groups.
    pub fn node_of_p2(&self, u: P2Id) -> u32 {
        self.p1.len() as u32 + u.0
    }

    /// See [`Game::node_of_p2`].
    pub fn node_of_group(&self, e: GroupId) -> u32 {
        (self.p1.len() + self.p2.len()) as u32 + e.0
    }

    /// The solver graph, without the groups in `removed`, and with the
    /// player-2 nodes that have a group in `live` turned into fair nodes
    /// (the "fair game": a random node choosing between a copy of the
    /// player-2 node with all its remaining edges and each live edge).
    /// Copies are appended after the groups; returns the graph and the
    /// target flags.
    pub fn graph(&self, removed: Option<&[bool]>, live: Option<&[bool]>) -> (Graph, Vec<bool>) {
        self.base_graph(removed).with_live(live)
    }

    /// The solver graph without the groups in `removed` and without fair
    /// nodes, kept to make fair games from ([`BaseGraph::with_live`]) when
    /// many live sets are tried against the same removed set.
    pub fn base_graph(&self, removed: Option<&[bool]>) -> BaseGraph {
        let n1 = self.p1.len() as u32;
        let n2 = self.p2.len() as u32;
        let ng = self.groups.len() as u32;
        let is_removed = |e: u32| removed.is_some_and(|r| r[e as usize]);
        let mut g = Graph::with_capacity((n1 + n2 + ng) as usize, self.succ.len() + 2 * self.groups.len());
        let mut target = Vec::with_capacity((n1 + n2 + ng) as usize);
        let mut slot = vec![u32::MAX; self.groups.len()];
        for (i, _) in self.p1.iter().enumerate() {
            g.push(Kind::P1, self.actions(P1Id(i as u32)).map(|u| n1 + u));
            target.push(self.accepting[i]);
        }
        for (ui, u) in self.p2.iter().enumerate() {
            let at = g.succ.len() as u32;
            let mut k = 0;
            g.push(
                Kind::P2,
                self.groups_of(P2Id(ui as u32)).filter(|&e| !is_removed(e)).map(|e| {
                    slot[e as usize] = at + k;
                    k += 1;
                    n1 + n2 + e
                }),
            );
            target.push(self.accepting[u.p1.0 as usize]);
        }
        for e in &self.groups {
            let succ = &self.succ[e.first_succ as usize..(e.first_succ + e.succs) as usize];
            g.push_random(succ.iter().map(|&(t, p)| (t.0, p)));
            target.push(self.accepting[self.p2[e.p2.0 as usize].p1.0 as usize]);
        }
        BaseGraph { graph: g, target, slot }
    }

    /// Player-1 nodes reachable from the initial node only (for counting as in Def. 9),
    /// without the groups in `removed`. Returns (player-1, player-2, valuation edges) counts.
    pub fn reachable_counts(&self, removed: Option<&[bool]>) -> (usize, usize, u64) {
        let mut seen = vec![false; self.p1.len()];
        let mut stack = vec![self.roots[0]];
        seen[self.roots[0].0 as usize] = true;
        let (mut n1, mut n2, mut nv) = (0usize, 0usize, 0u64);
        while let Some(v) = stack.pop() {
            n1 += 1;
            for u in self.actions(v) {
                n2 += 1;
                for e in self.groups_of(P2Id(u)) {
                    if removed.is_some_and(|r| r[e as usize]) {
                        continue;
                    }
                    nv += self.groups[e as usize].size;
                    for &(t, _) in self.successors(GroupId(e)) {
                        if !seen[t.0 as usize] {
                            seen[t.0 as usize] = true;
                            stack.push(t);
                        }
                    }
                }
            }
        }
        (n1, n2, nv)
    }
}
