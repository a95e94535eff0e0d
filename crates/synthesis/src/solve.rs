//! Qualitative solving of turn-based 2.5-player reachability games: the
//! almost-sure winning region of player 1 (against player 2 and chance) or of
//! players 1 and 2 together, with attractor ranks for progress strategies.
//!
//! Exact: only the supports of probabilistic moves matter, no thresholds.

/// Who moves at a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Player 1 (the robot) picks a successor.
    P1,
    /// Player 2 (the human) picks a successor.
    P2,
    /// Chance picks a successor; every successor has positive probability.
    Random,
}

/// A game graph in compressed adjacency form.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    /// Who moves at each node.
    pub kind: Vec<Kind>,
    /// `succ[start[v]..start[v + 1]]` are the successors of `v`.
    pub start: Vec<u32>,
    /// Successor lists, back to back.
    pub succ: Vec<u32>,
    /// Probability of each successor of a random node (aligned with `succ`;
    /// 1 elsewhere). Solving ignores it; expected-step values use it.
    pub prob: Vec<f64>,
}

impl Graph {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.kind.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.kind.is_empty()
    }

    /// Successors of `v`.
    pub fn successors(&self, v: u32) -> &[u32] {
        &self.succ[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }

    /// Start a graph; add nodes in order with [`Graph::push`].
    pub fn with_capacity(nodes: usize, edges: usize) -> Graph {
        let mut start = Vec::with_capacity(nodes + 1);
        start.push(0);
        Graph {
            kind: Vec::with_capacity(nodes),
            start,
            succ: Vec::with_capacity(edges),
            prob: Vec::with_capacity(edges),
        }
    }

    /// Append a node with its successors; a random node picks them uniformly. Returns its id.
    pub fn push(&mut self, kind: Kind, succ: impl IntoIterator<Item = u32>) -> u32 {
        let id = self.kind.len() as u32;
        self.kind.push(kind);
        let from = self.succ.len();
        self.succ.extend(succ);
        let k = self.succ.len() - from;
        let p = if kind == Kind::Random && k > 0 { 1.0 / k as f64 } else { 1.0 };
        self.prob.extend(std::iter::repeat_n(p, k));
        self.start.push(self.succ.len() as u32);
        id
    }

    /// Append a random node with explicit successor probabilities. Returns its id.
    pub fn push_random(&mut self, succ: impl IntoIterator<Item = (u32, f64)>) -> u32 {
        let id = self.kind.len() as u32;
        self.kind.push(Kind::Random);
        for (w, p) in succ {
            self.succ.push(w);
            self.prob.push(p);
        }
        self.start.push(self.succ.len() as u32);
        id
    }

    /// Probabilities of the successors of `v` (aligned with [`Graph::successors`]).
    pub fn probabilities(&self, v: u32) -> &[f64] {
        &self.prob[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }

    /// Predecessor lists (`(start, pred)` in the same layout).
    pub fn predecessors(&self) -> (Vec<u32>, Vec<u32>) {
        let n = self.len();
        let mut count = vec![0u32; n + 1];
        for &w in &self.succ {
            count[w as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut pred = vec![0u32; self.succ.len()];
        for v in 0..n as u32 {
            for &w in self.successors(v) {
                pred[fill[w as usize] as usize] = v;
                fill[w as usize] += 1;
            }
        }
        (count, pred)
    }
}

/// The "fair game" for strong fairness on player-2 edges: every player-2 node
/// with a live edge (`live` is aligned with [`Graph::succ`]) becomes a random
/// node whose successors are a copy of itself (a player-2 node with all its
/// edges, appended after the existing nodes) and the targets of its live
/// edges. Player 1 wins almost surely in the result exactly when it wins
/// almost surely in `g` against every player 2 that takes each live edge
/// infinitely often when its source is visited infinitely often.
///
/// Returns the new graph and, per appended copy, the node it copies.
pub fn fair_graph(g: &Graph, live: &[bool]) -> (Graph, Vec<u32>) {
    let n = g.len() as u32;
    // The few player-2 nodes with a live edge; everything between two of
    // them is copied in bulk (successor offsets shifted).
    let fair: Vec<u32> = (0..n)
        .filter(|&v| {
            g.kind[v as usize] == Kind::P2
                && live[g.start[v as usize] as usize..g.start[v as usize + 1] as usize].iter().any(|&l| l)
        })
        .collect();
    let extra: usize = fair.iter().map(|&v| g.successors(v).len() + 1).sum();
    let mut out = Graph::with_capacity(g.len() + fair.len(), g.succ.len() + extra);
    let copy_range = |out: &mut Graph, from: u32, to: u32| {
        if from >= to {
            return;
        }
        let (a, b) = (g.start[from as usize] as usize, g.start[to as usize] as usize);
        out.kind.extend_from_slice(&g.kind[from as usize..to as usize]);
        let shift = out.succ.len() as i64 - a as i64;
        out.succ.extend_from_slice(&g.succ[a..b]);
        out.prob.extend_from_slice(&g.prob[a..b]);
        out.start.extend(g.start[from as usize + 1..=to as usize].iter().map(|&s| (s as i64 + shift) as u32));
    };
    let mut next = 0u32;
    for (i, &v) in fair.iter().enumerate() {
        copy_range(&mut out, next, v);
        let copy = n + i as u32;
        let range = g.start[v as usize] as usize..g.start[v as usize + 1] as usize;
        let targets = range.filter(|&k| live[k]).map(|k| g.succ[k]);
        out.push(Kind::Random, std::iter::once(copy).chain(targets));
        next = v + 1;
    }
    copy_range(&mut out, next, n);
    for &v in &fair {
        out.push(Kind::P2, g.successors(v).iter().copied());
    }
    (out, fair)
}

/// [`fair_graph`] node by node: its oracle.
#[cfg(test)]
fn fair_graph_node_by_node(g: &Graph, live: &[bool]) -> (Graph, Vec<u32>) {
    let n = g.len() as u32;
    let mut out = Graph::with_capacity(g.len(), g.succ.len() * 2);
    let mut copies = Vec::new();
    for v in 0..n {
        let range = g.start[v as usize] as usize..g.start[v as usize + 1] as usize;
        let has_live = g.kind[v as usize] == Kind::P2 && live[range.clone()].iter().any(|&l| l);
        if has_live {
            let copy = n + copies.len() as u32;
            copies.push(v);
            let targets = range.filter(|&i| live[i]).map(|i| g.succ[i]);
            out.push(Kind::Random, std::iter::once(copy).chain(targets));
        } else {
            out.kind.push(g.kind[v as usize]);
            out.succ.extend_from_slice(g.successors(v));
            out.prob.extend_from_slice(g.probabilities(v));
            out.start.push(out.succ.len() as u32);
        }
    }
    for &v in &copies {
        out.push(Kind::P2, g.successors(v).iter().copied());
    }
    (out, copies)
}

/// Whether player 2 works against player 1 or with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Player 2 is an adversary: `<<1>>`.
    Adversarial,
    /// Player 2 cooperates: `<<1,2>>`.
    Cooperative,
}

/// Rank of nodes outside the winning region.
pub const LOSING: u32 = u32::MAX;

/// The almost-sure winning region and attractor ranks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Solution {
    /// Whether each node is almost-surely winning.
    pub win: Vec<bool>,
    /// Attractor layer inside the winning region (0 = target), [`LOSING`] outside.
    ///
    /// From a winning node of rank `r > 0`: some player-1 successor (in
    /// cooperative mode also player-2 successor) has rank `< r`; all
    /// adversarial player-2 successors have rank `< r`; all random successors
    /// are winning and some has rank `< r`. Choosing a lower-ranked successor
    /// at player-1 nodes is an almost-sure winning memoryless strategy.
    pub rank: Vec<u32>,
    /// Number of outer (greatest fixpoint) iterations.
    pub iterations: u32,
}

/// Almost-sure reachability of `target`: `nu Y. mu X. target | Pre(X, Y)`.
///
/// O(n * m) in the worst case (each outer round removes a node and costs O(m)).
pub fn almost_sure(g: &Graph, target: &[bool], mode: Mode) -> Solution {
    let (pstart, pred) = g.predecessors();
    almost_sure_with(g, &pstart, &pred, target, mode)
}

/// [`almost_sure`] with precomputed predecessors (for repeated solving).
pub fn almost_sure_with(g: &Graph, pstart: &[u32], pred: &[u32], target: &[bool], mode: Mode) -> Solution {
    almost_sure_below(g, pstart, pred, target, mode, vec![true; g.len()])
}

/// [`almost_sure_with`], with the greatest fixpoint's iteration started from
/// `start` instead of from every node: `start` must contain the winning
/// region (for example the region of a game in which player 1 is at least
/// as strong). From any such start the decreasing iteration ends at the
/// same region with the same ranks (the largest post-fixpoint inside
/// `start` is the greatest fixpoint), in fewer rounds over fewer nodes.
pub fn almost_sure_below(
    g: &Graph,
    pstart: &[u32],
    pred: &[u32],
    target: &[bool],
    mode: Mode,
    start: Vec<bool>,
) -> Solution {
    let n = g.len();
    assert_eq!(start.len(), n, "a start flag per node");
    let mut in_y = start;
    let mut rank = vec![LOSING; n];
    let mut need = vec![0u32; n];
    let mut queue: Vec<u32> = Vec::with_capacity(n);
    let mut iterations = 0;
    loop {
        iterations += 1;
        // Inner least fixpoint restricted to Y.
        rank.fill(LOSING);
        queue.clear();
        for v in 0..n {
            if !in_y[v] {
                continue;
            }
            if target[v] {
                rank[v] = 0;
                queue.push(v as u32);
                continue;
            }
            let succ = g.successors(v as u32);
            need[v] = match (g.kind[v], mode) {
                (Kind::P1, _) | (Kind::P2, Mode::Cooperative) => 1,
                (Kind::P2, Mode::Adversarial) => succ.len() as u32,
                (Kind::Random, _) => {
                    if succ.iter().all(|&w| in_y[w as usize]) {
                        1
                    } else {
                        u32::MAX
                    }
                }
            };
            if succ.is_empty() {
                need[v] = u32::MAX; // a dead end never reaches the target
            }
        }
        let mut head = 0;
        while head < queue.len() {
            let w = queue[head];
            head += 1;
            let r = rank[w as usize];
            for &v in &pred[pstart[w as usize] as usize..pstart[w as usize + 1] as usize] {
                let vi = v as usize;
                if !in_y[vi] || rank[vi] != LOSING || need[vi] == u32::MAX {
                    continue;
                }
                need[vi] -= 1;
                if need[vi] == 0 {
                    rank[vi] = r + 1;
                    queue.push(v);
                }
            }
        }
        // Y := X.
        let mut changed = false;
        for v in 0..n {
            if in_y[v] && rank[v] == LOSING {
                in_y[v] = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Solution { win: in_y, rank, iterations }
}

/// Positive-probability reachability (some play reaches the target with
/// positive probability when both players and chance cooperate): plain graph
/// reachability backwards from `target`.
pub fn can_reach(g: &Graph, target: &[bool]) -> Vec<bool> {
    let (pstart, pred) = g.predecessors();
    let mut seen: Vec<bool> = target.to_vec();
    let mut stack: Vec<u32> = (0..g.len() as u32).filter(|&v| target[v as usize]).collect();
    while let Some(w) = stack.pop() {
        for &v in &pred[pstart[w as usize] as usize..pstart[w as usize + 1] as usize] {
            if !seen[v as usize] {
                seen[v as usize] = true;
                stack.push(v);
            }
        }
    }
    seen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulk_fair_graph_equals_the_node_by_node_one() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % m
        };
        for _ in 0..300 {
            let n = 1 + next(40) as u32;
            let mut g = Graph::with_capacity(n as usize, 0);
            for _ in 0..n {
                let kind = [Kind::P1, Kind::P2, Kind::Random][next(3) as usize];
                let k = next(4);
                let succ: Vec<u32> = (0..k).map(|_| next(n as u64) as u32).collect();
                g.push(kind, succ);
            }
            let live: Vec<bool> = (0..g.succ.len()).map(|_| next(5) == 0).collect();
            let (a, ca) = fair_graph(&g, &live);
            let (b, cb) = fair_graph_node_by_node(&g, &live);
            assert_eq!((a.kind, a.start, a.succ, a.prob, ca), (b.kind, b.start, b.succ, b.prob, cb));
        }
    }

    #[test]
    fn chance_loop_is_almost_sure_but_adversary_loop_is_not() {
        // 0 (random) -> {0, 1}; 1 target. 2 (P2) -> {2, 1}.
        let mut g = Graph::with_capacity(3, 4);
        g.push(Kind::Random, [0, 1]);
        g.push(Kind::P1, [1]);
        g.push(Kind::P2, [2, 1]);
        let target = [false, true, false];
        let adv = almost_sure(&g, &target, Mode::Adversarial);
        assert_eq!(adv.win, [true, true, false]);
        let coop = almost_sure(&g, &target, Mode::Cooperative);
        assert_eq!(coop.win, [true, true, true]);
    }

    #[test]
    fn random_node_with_a_losing_successor_is_losing() {
        // 0 random -> {1 target, 2 dead sink}.
        let mut g = Graph::with_capacity(3, 3);
        g.push(Kind::Random, [1, 2]);
        g.push(Kind::P1, [1]);
        g.push(Kind::P1, [2]);
        let s = almost_sure(&g, &[false, true, false], Mode::Cooperative);
        assert_eq!(s.win, [false, true, false]);
    }
}
