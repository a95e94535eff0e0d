//! Assumptions on the human (paper Def. 10): the unique weakest safety
//! assumption, a locally minimal (optionally a proven minimum) sufficient
//! fairness assumption, and progress strategies that prefer fewer expected
//! steps.

use crate::fair_check::FairChecker;
use crate::game::{Game, GroupId, P2Id};
use crate::solve::{Graph, Kind, Mode, Solution, almost_sure, almost_sure_below, almost_sure_with};

/// The weakest safety assumption and the regions it is computed from.
#[derive(Clone, Debug)]
pub struct Safety {
    /// Cooperative almost-sure winning region on the full game graph.
    pub coop: Solution,
    /// Per group: it leaves the cooperative region from a cooperatively winning node.
    pub removed: Vec<bool>,
}

/// `E_s`: the player-2 edges from cooperatively winning player-2 nodes into
/// nodes from which even cooperation cannot win almost surely. It is the
/// unique weakest sufficient safety assumption.
///
/// A player-2 node with an accepting DFA state is a goal, not a licence: the
/// game goes on after acceptance (the robot delivers, then the task
/// restarts), and a `G` conjunct holds at every step. So at such a node the
/// edges that may lead to a player-1 node outside the cooperative region (a
/// DFA state from which the task can no longer be accepted, such as the sink
/// after a collision) are forbidden too, as long as some edge of the node
/// avoids them: an assumption the human cannot meet would be no assumption.
pub fn safety(game: &Game) -> Safety {
    safety_and_plain(game).0
}

/// [`safety`], and [`robot_alone`] without any assumption (what decides
/// whether the robot needs the human at all), from one graph.
pub fn safety_and_plain(game: &Game) -> (Safety, Solution) {
    let (g, target) = game.graph(None, None);
    let (ps, pr) = g.predecessors();
    let coop = almost_sure_with(&g, &ps, &pr, &target, Mode::Cooperative);
    let plain = almost_sure_with(&g, &ps, &pr, &target, Mode::Adversarial);
    let mut removed = vec![false; game.groups.len()];
    let stays = |e: u32| game.successors(GroupId(e)).iter().all(|&(t, _)| coop.win[t.0 as usize]);
    for (ui, u) in game.p2.iter().enumerate() {
        let uid = P2Id(ui as u32);
        if !coop.win[game.node_of_p2(uid) as usize] {
            continue;
        }
        let groups = game.groups_of(uid);
        if game.accepting[u.p1.0 as usize] {
            if groups.clone().any(stays) {
                for e in groups.filter(|&e| !stays(e)) {
                    removed[e as usize] = true;
                }
            }
        } else {
            for e in groups {
                removed[e as usize] = !coop.win[game.node_of_group(GroupId(e)) as usize];
            }
        }
    }
    (Safety { coop, removed }, plain)
}

/// The part of `safety` at player-2 nodes with an accepting DFA state: what
/// stays assumed when the robot wins the task alone (the task's `G`
/// conjuncts after acceptance still need the human).
pub fn after_acceptance(game: &Game, safety: &Safety) -> Vec<bool> {
    let mut removed = safety.removed.clone();
    for (e, grp) in game.groups.iter().enumerate() {
        if !game.accepting[game.p2[grp.p2.0 as usize].p1.0 as usize] {
            removed[e] = false;
        }
    }
    removed
}

/// Whether player 1 wins almost surely from every cooperatively winnable root
/// when the groups in `removed` are never taken and those in `live` are taken
/// fairly: by solving the fair game ([`crate::solve::fair_graph`]) on the
/// whole graph. The fairness search checks with the faster
/// `FairChecker` (undetermined nodes only, no fair game built); this is
/// its oracle, and the check of a split's assumptions.
pub fn sufficient(game: &Game, coop: &Solution, removed: &[bool], live: &[bool]) -> bool {
    let (g, target) = game.graph(Some(removed), Some(live));
    let sol = almost_sure(&g, &target, Mode::Adversarial);
    game.roots.iter().all(|r| !coop.win[r.0 as usize] || sol.win[r.0 as usize])
}

/// The regions (game-node flags) of the fair games of `sets`, in order, as
/// the fairness search finds them: on the undetermined nodes only, each
/// solve started below the previous one's region (so each set must be a
/// subset of the one before it; the first starts from every node). `alone`
/// is the robot's own region under `removed`. For the tests: the fair game
/// on the whole graph is the oracle.
#[doc(hidden)]
pub fn fair_regions_by_checker(
    game: &Game,
    coop: &Solution,
    removed: &[bool],
    alone: &Solution,
    sets: &[Vec<GroupId>],
) -> Vec<Vec<bool>> {
    let checker = FairChecker::new(game, removed, coop, alone);
    let mut start = checker.localize(&vec![true; game.num_nodes()]);
    sets.iter()
        .map(|live| {
            let (_, win) = checker.check(live, &start);
            let out = checker.globalize(&win, alone);
            start = win;
            out
        })
        .collect()
}

/// The region and ranks (game nodes) of the fair game of `live`, solved in
/// place on the whole base graph as the search for progress edges does. For
/// the tests: [`crate::solve::fair_graph`]'s game is the oracle.
#[doc(hidden)]
pub fn fair_ranks_in_place(game: &Game, removed: &[bool], live: &[GroupId]) -> (Vec<bool>, Vec<u32>) {
    let n = game.num_nodes();
    let whole = FairChecker::whole(game.base_graph(Some(removed)), (game.p1.len() + game.p2.len()) as u32);
    let (mut win, mut rank) = whole.region(live, vec![true; n + 2]);
    win.truncate(n);
    rank.truncate(n);
    (win, rank)
}

/// Options for the fairness computation.
#[derive(Clone, Copy, Debug)]
pub struct FairnessOptions {
    /// Search for a proven minimum-cardinality set.
    pub exact: bool,
    /// Budget of sufficiency checks for the exact search.
    pub exact_budget: u64,
}

impl Default for FairnessOptions {
    fn default() -> FairnessOptions {
        FairnessOptions { exact: false, exact_budget: 20_000 }
    }
}

/// A sufficient fairness assumption.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fairness {
    /// The live edges, sorted.
    pub edges: Vec<GroupId>,
    /// Number of candidate edges (player-2 edges from nodes that are
    /// cooperatively winning but not winning for the robot alone).
    pub candidates: usize,
    /// Sufficiency checks (game solves) spent.
    pub checks: u64,
    /// With the exact search: whether `edges` is proven minimum.
    pub proven_minimum: Option<bool>,
}

/// Why no fairness assumption could be found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FairnessError {
    /// Not even cooperation wins from the initial node.
    Unrealizable,
}

/// The robot's own almost-sure winning region once the safety edges are removed.
pub fn robot_alone(game: &Game, removed: &[bool]) -> Solution {
    robot_alone_below(game, removed, None)
}

/// [`robot_alone`], solved below `coop` (the cooperative region contains
/// the robot's own): the same region and ranks in fewer rounds over fewer nodes.
pub fn robot_alone_below(game: &Game, removed: &[bool], coop: Option<&Solution>) -> Solution {
    let (g, target) = game.graph(Some(removed), None);
    let (ps, pr) = g.predecessors();
    let start = coop.map_or_else(|| vec![true; g.len()], |c| c.win.clone());
    almost_sure_below(&g, &ps, &pr, &target, Mode::Adversarial, start)
}

/// A locally minimal sufficient fairness assumption (removing any one edge
/// breaks sufficiency), computed deterministically; with
/// [`FairnessOptions::exact`] a minimum-cardinality one when the search
/// finishes within its budget.
pub fn fairness(
    game: &Game,
    safety: &Safety,
    alone: &Solution,
    opts: FairnessOptions,
) -> Result<Fairness, FairnessError> {
    fairness_with_region(game, safety, alone, opts).map(|(f, _)| f)
}

/// [`fairness`], and the region (game-node flags) of the game in which its
/// edges are live when one of its checks found it (to start the strategy's
/// solve below: [`strategy_below`]).
pub fn fairness_with_region(
    game: &Game,
    safety: &Safety,
    alone: &Solution,
    opts: FairnessOptions,
) -> Result<(Fairness, Option<Vec<bool>>), FairnessError> {
    let coop = &safety.coop;
    let removed = &safety.removed;
    if !coop.win[game.roots[0].0 as usize] {
        return Err(FairnessError::Unrealizable);
    }
    let ng = game.groups.len();
    let cand: Vec<u32> = (0..ng as u32)
        .filter(|&e| {
            let u = game.node_of_p2(game.groups[e as usize].p2) as usize;
            !removed[e as usize] && coop.win[u] && !alone.win[u]
        })
        .collect();
    let mut checks = 1u64; // the all-live solve below
    let needs = game.roots.iter().any(|r| coop.win[r.0 as usize] && !alone.win[r.0 as usize]);
    if !needs {
        let none = Fairness { edges: Vec::new(), candidates: cand.len(), checks: 0, proven_minimum: Some(true) };
        // (`alone` may be the region without any edge removed, smaller than this game's.)
        return Ok((none, None));
    }
    // All candidates live is sufficient whenever the root is cooperatively
    // winning; the one solve of that game also gives the progress edges its
    // rank strategy visits, to narrow to.
    let mut set = cand.clone();
    let (narrowed, all_sufficient, all_win) = progress_edges(game, coop, removed, &set);
    if !all_sufficient {
        return Err(FairnessError::Unrealizable);
    }
    // Each check solves only the nodes between the robot's own region and
    // the cooperative one, with the fair nodes in place (no fair game is
    // built), and starts below the region of a live set that contains the
    // one checked: the last accepted set while deleting (every later trial
    // is a subset of it), the all-live set in the exact search.
    let checker = FairChecker::new(game, removed, coop, alone);
    let all_live = checker.localize(&all_win);
    // The last set found sufficient, with its region (while deleting, the
    // region every later trial starts below; the exact search comes after).
    let mut last_ok: Option<(Vec<u32>, Vec<bool>)> = None;
    let mut check = |live: &[u32], from_all: bool| {
        checks += 1;
        let groups: Vec<GroupId> = live.iter().map(|&e| GroupId(e)).collect();
        let start = match &last_ok {
            Some((_, region)) if !from_all => region,
            _ => &all_live,
        };
        let (ok, win) = checker.check(&groups, start);
        if ok {
            last_ok = Some((live.to_vec(), win));
        }
        ok
    };
    if narrowed.len() < set.len() && check(&narrowed, false) {
        set = narrowed;
    }
    let mut set = greedy_delete(set, &mut |t| check(t, false));
    let mut proven = None;
    if opts.exact {
        let budget = opts.exact_budget;
        let mut spent = 0u64;
        let mut found: Option<Vec<u32>> = None;
        'sizes: for k in 0..set.len() {
            let mut idx: Vec<usize> = (0..k).collect();
            loop {
                if spent >= budget {
                    break 'sizes;
                }
                spent += 1;
                let trial: Vec<u32> = idx.iter().map(|&i| cand[i]).collect();
                if check(&trial, true) {
                    found = Some(trial);
                    break 'sizes;
                }
                if !next_combination(&mut idx, cand.len()) {
                    break;
                }
            }
        }
        match found {
            Some(smaller) => {
                set = smaller;
                proven = Some(true);
            }
            None => proven = Some(spent < budget),
        }
    }
    // The region of the set kept, if a check found it (with all candidates
    // live, the first solve did).
    let region = match last_ok {
        Some((live, win)) if live == set => Some(checker.globalize(&win, alone)),
        _ if set == cand => Some(all_win),
        _ => None,
    };
    set.sort_unstable();
    let fairness = Fairness {
        edges: set.into_iter().map(GroupId).collect(),
        candidates: cand.len(),
        checks,
        proven_minimum: proven,
    };
    Ok((fairness, region))
}

/// Greedy deletion in order: drop each element whose removal keeps `ok`
/// (monotone: supersets of an accepted set are accepted; `ok(set)` holds).
/// The result is locally minimal. From position `i`, one-by-one greedy drops
/// exactly the longest run `set[i..i + k]` whose removal at once is
/// accepted, then keeps the next element; a galloping search for `k` finds
/// the same set with a logarithmic number of checks per kept element
/// ([`greedy_delete_one_by_one`] is its oracle).
pub fn greedy_delete(mut set: Vec<u32>, ok: &mut dyn FnMut(&[u32]) -> bool) -> Vec<u32> {
    let mut i = 0;
    while i < set.len() {
        let without = |k: usize| -> Vec<u32> { set[..i].iter().chain(&set[i + k..]).copied().collect() };
        let rest = set.len() - i;
        // ok(without(lo)) holds and ok(without(hi)) does not.
        let (mut lo, mut hi) = (0usize, None::<usize>);
        let mut step = 1usize;
        while hi.is_none() && lo < rest {
            let k = (lo + step).min(rest);
            if ok(&without(k)) {
                lo = k;
            } else {
                hi = Some(k);
            }
            step *= 2;
        }
        if let Some(mut h) = hi {
            while h - lo > 1 {
                let mid = lo + (h - lo) / 2;
                if ok(&without(mid)) {
                    lo = mid;
                } else {
                    h = mid;
                }
            }
        }
        set = without(lo);
        i += 1; // `set[i]`, if any, is the element greedy keeps.
    }
    set
}

/// The plain greedy deletion, one check per element: the oracle of [`greedy_delete`].
#[doc(hidden)]
pub fn greedy_delete_one_by_one(mut set: Vec<u32>, ok: &mut dyn FnMut(&[u32]) -> bool) -> Vec<u32> {
    let mut i = 0;
    while i < set.len() {
        let mut trial = set.clone();
        trial.remove(i);
        if ok(&trial) {
            set = trial;
        } else {
            i += 1;
        }
    }
    set
}

fn next_combination(idx: &mut [usize], n: usize) -> bool {
    let k = idx.len();
    let mut i = k;
    while i > 0 {
        i -= 1;
        if idx[i] < n - k + i {
            idx[i] += 1;
            for j in i + 1..k {
                idx[j] = idx[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

/// For each fair node that the rank strategy of the game with `live` visits
/// from the roots, its lowest-ranked live edge; and whether `live` is
/// [`sufficient`] (from the same solve), with the region's game-node flags.
/// The fair game is solved in place on the base graph (its ranks are those
/// of [`crate::solve::fair_graph`]'s game, where a fair node's copy comes
/// between it and all of its edges).
fn progress_edges(game: &Game, coop: &Solution, removed: &[bool], live: &[u32]) -> (Vec<u32>, bool, Vec<bool>) {
    let n1 = game.p1.len() as u32;
    let n2 = game.p2.len() as u32;
    let whole = FairChecker::whole(game.base_graph(Some(removed)), n1 + n2);
    let live: Vec<GroupId> = live.iter().map(|&e| GroupId(e)).collect();
    let mut is_live = vec![false; game.groups.len()];
    for e in &live {
        is_live[e.0 as usize] = true;
    }
    let (mut win, rank) = whole.region(&live, vec![true; whole.graph().len()]);
    win.truncate(game.num_nodes());
    let g = whole.graph();
    let sufficient = game.roots.iter().all(|r| !coop.win[r.0 as usize] || win[r.0 as usize]);
    let mut seen = vec![false; g.len()];
    let mut stack: Vec<u32> = game.roots.iter().map(|r| r.0).filter(|&r| win[r as usize]).collect();
    for &r in &stack {
        seen[r as usize] = true;
    }
    let mut out = Vec::new();
    let mut next = Vec::new();
    while let Some(v) = stack.pop() {
        if whole.is_target(v) {
            continue;
        }
        let succ = g.successors(v);
        next.clear();
        if g.kind[v as usize] == Kind::P1 {
            next.extend(succ.iter().copied().min_by_key(|&w| (rank[w as usize], w)));
        } else {
            next.extend_from_slice(succ);
        }
        if (n1..n1 + n2).contains(&v) {
            // A fair node (a player-2 node with live edges): its lowest-ranked live edge.
            let best = succ
                .iter()
                .copied()
                .filter(|&w| is_live[(w - n1 - n2) as usize])
                .min_by_key(|&w| (rank[w as usize], w));
            if let Some(w) = best {
                out.push(w - n1 - n2);
            }
        }
        for &w in &next {
            if !seen[w as usize] {
                seen[w as usize] = true;
                stack.push(w);
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    (out, sufficient, win)
}

/// Expected number of robot steps to the target, per node, for the strategy
/// that only takes rank-decreasing player-1 edges and picks the lowest value,
/// against a player 2 maximising it. Losing nodes get `f64::INFINITY`.
pub fn expected_steps(g: &Graph, target: &[bool], sol: &Solution) -> Vec<f64> {
    let (pstart, pred) = g.predecessors();
    expected_steps_with(g, &pstart, &pred, target, sol)
}

/// [`expected_steps`] with the graph's predecessors given.
pub fn expected_steps_with(g: &Graph, pstart: &[u32], pred: &[u32], target: &[bool], sol: &Solution) -> Vec<f64> {
    let n = g.len();
    let mut order: Vec<u32> = (0..n as u32).filter(|&v| sol.win[v as usize] && !target[v as usize]).collect();
    order.sort_by_key(|&v| (sol.rank[v as usize], v));
    let mut val: Vec<f64> = (0..n).map(|v| if sol.win[v] { 0.0 } else { f64::INFINITY }).collect();
    // Gauss-Seidel sweeps in rank order. A node none of whose successors
    // changed since its last update would compute the same bits again, so
    // it is skipped: only nodes marked `dirty` (a successor changed) are
    // evaluated, and the values, the deltas and the number of sweeps are
    // exactly those of evaluating every node in every sweep.
    let mut dirty = vec![true; n];
    for _sweep in 0..10_000 {
        let mut delta: f64 = 0.0;
        for &v in &order {
            let vi = v as usize;
            if !dirty[vi] {
                continue;
            }
            dirty[vi] = false;
            let succ = g.successors(v);
            let r = sol.rank[vi];
            let new = match g.kind[vi] {
                Kind::P1 => {
                    1.0 + succ
                        .iter()
                        .filter(|&&w| sol.rank[w as usize] < r)
                        .map(|&w| val[w as usize])
                        .fold(f64::INFINITY, f64::min)
                }
                Kind::P2 => succ.iter().map(|&w| val[w as usize]).fold(0.0, f64::max),
                Kind::Random => succ.iter().zip(g.probabilities(v)).map(|(&w, &p)| p * val[w as usize]).sum(),
            };
            delta = delta.max((new - val[vi]).abs() / (1.0 + new.abs()));
            if new.to_bits() != val[vi].to_bits() {
                val[vi] = new;
                for &u in &pred[pstart[vi] as usize..pstart[vi + 1] as usize] {
                    dirty[u as usize] = true;
                }
            }
        }
        if delta < 1e-12 {
            break;
        }
    }
    val
}

/// How a player-1 node's action was chosen (the tables crate's type).
pub use tables::Guarantee;

/// The robot's strategy: per player-1 node, the index of the chosen action.
#[derive(Clone, Debug, PartialEq)]
pub struct Strategy {
    /// Chosen action index per player-1 node.
    pub action: Vec<u32>,
    /// How it was chosen.
    pub guarantee: Vec<Guarantee>,
    /// Expected robot steps to acceptance under the assumptions (worst case
    /// over the human's allowed choices, fair choices at probability 1/2).
    pub expected_steps: Vec<f64>,
}

/// The robot strategy in the game with `removed` edges never taken and `live`
/// edges taken fairly: rank-decreasing, fewest expected steps first, then
/// lowest rank, then first action.
pub fn strategy(game: &Game, coop: &Solution, removed: &[bool], live: &[GroupId]) -> (Strategy, Solution) {
    strategy_below(game, coop, removed, live, None)
}

/// [`strategy`], with its game solved below `region` (game-node flags that
/// contain the region of the game with `live` live, such as the one
/// [`fairness_with_region`] returns): the same strategy and solution in
/// fewer rounds.
pub fn strategy_below(
    game: &Game,
    coop: &Solution,
    removed: &[bool],
    live: &[GroupId],
    region: Option<&[bool]>,
) -> (Strategy, Solution) {
    let mut mask = vec![false; game.groups.len()];
    for e in live {
        mask[e.0 as usize] = true;
    }
    let (g, target) = game.graph(Some(removed), Some(&mask));
    let (ps, pr) = g.predecessors();
    let mut start = vec![true; g.len()];
    if let Some(r) = region {
        start[..r.len()].copy_from_slice(r);
    }
    let sol = almost_sure_below(&g, &ps, &pr, &target, Mode::Adversarial, start);
    let val = expected_steps_with(&g, &ps, &pr, &target, &sol);
    let n = game.p1.len();
    let mut action = vec![0u32; n];
    let mut guarantee = vec![Guarantee::Lost; n];
    let mut steps = vec![f64::INFINITY; n];
    for v in 0..n {
        let succ = g.successors(v as u32);
        if game.accepting[v] {
            guarantee[v] = Guarantee::Accepted;
            steps[v] = 0.0;
            continue;
        }
        let pick = |rank: &[u32], value: Option<&[f64]>| -> Option<u32> {
            let r = rank[v];
            (0..succ.len() as u32).filter(|&i| rank[succ[i as usize] as usize] < r).min_by(|&a, &b| {
                let (wa, wb) = (succ[a as usize] as usize, succ[b as usize] as usize);
                let va = value.map_or(0.0, |x| x[wa]);
                let vb = value.map_or(0.0, |x| x[wb]);
                va.total_cmp(&vb).then(rank[wa].cmp(&rank[wb])).then(a.cmp(&b))
            })
        };
        if sol.win[v] {
            action[v] = pick(&sol.rank, Some(&val)).expect("winning nodes have a progress move");
            guarantee[v] = Guarantee::Winning;
            steps[v] = val[v];
        } else if coop.win[v]
            && let Some(a) = pick(&coop.rank, None)
        {
            action[v] = a;
            guarantee[v] = Guarantee::Cooperative;
        }
    }
    (Strategy { action, guarantee, expected_steps: steps }, sol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn galloping_greedy_deletion_keeps_what_one_by_one_greedy_keeps() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut fast_checks, mut slow_checks) = (0, 0);
        for _ in 0..2000 {
            let n = (next() % 40) as u32;
            let set: Vec<u32> = (0..n).collect();
            // A monotone predicate: every required group has a member in the set.
            let groups: Vec<Vec<u32>> = (0..1 + next() % 4)
                .map(|_| (0..n).filter(|_| next() % 3 == 0).collect::<Vec<u32>>())
                .filter(|g: &Vec<u32>| !g.is_empty())
                .collect();
            let ok = |s: &[u32]| groups.iter().all(|g| g.iter().any(|e| s.contains(e)));
            if !ok(&set) {
                continue;
            }
            let fast = greedy_delete(set.clone(), &mut |s| {
                fast_checks += 1;
                ok(s)
            });
            let slow = greedy_delete_one_by_one(set, &mut |s| {
                slow_checks += 1;
                ok(s)
            });
            assert_eq!(fast, slow, "groups {groups:?}");
        }
        assert!(fast_checks < slow_checks, "{fast_checks} checks against {slow_checks}");
    }
}
