//! The next moves of a step with several humans, by the bounded planner's
//! rule for several ([`tables::BOUNDED_CROWD_RULE`]). Each human's moves
//! are those its own part of the split allows (so the joint moves stay
//! inside the joint assumption, which is what the split guarantees), ranked
//! by the one-human rule over its own walk ahead, in which a tray its part
//! forbids now is put off (it does not wait at it, in a partner's way).
//!
//! A human about to reach in (or withdraw) does so; the others' walking
//! steps come from the walks planned together ([`super::joint`]): every
//! human to the goal of its walk ahead with the fewest steps summed, no two
//! on one cell, nobody onto a cell someone stands on, so two humans do not
//! stop each other for good. Where that search is too large, one human at
//! a time: the one asked to help first (help duties go to one human, the
//! nearest), then the others in the step's priority order, each never onto
//! a cell another stands on or is advised onto, and a human standing where
//! an earlier one's best move leads steps aside if it can.

use layout::{HumanMove, Pos};

use super::index::{CoverBits, Crowd, HumanIndex};
use super::joint::{Walker, first_steps};
use super::plan::Plan;
use super::record::CrowdState;
use crate::bounded;

/// One human's ranked moves (cost, move, target pose) and its walk.
struct Ranked<'g> {
    ranked: Vec<(u64, HumanMove, u32)>,
    walker: Option<Walker<'g>>,
}

/// Per human, its advised move of the coming step (`None`: the tables have
/// no bounded plan, or nothing its part allows is free).
pub(crate) fn next_moves(c: &Crowd, state: &CrowdState, plan: &Plan<'_>) -> Vec<Option<HumanMove>> {
    let k = c.humans.len();
    if c.bounded.len() != k {
        return vec![None; k];
    }
    // The plan's own way of meeting the duties (the nearest helper): alone,
    // with one way, and where the walks together do not fit.
    let fallback = || match rank_all(c, state, plan, &plan.asked) {
        Some(base) => one_at_a_time(c, state, plan, &base),
        None => vec![None; k],
    };
    let ways = assignments(c, plan);
    if k == 1 || ways.len() == 1 {
        let Some(base) = rank_all(c, state, plan, &plan.asked) else { return vec![None; k] };
        if k > 1
            && let Some((_, moves)) = together(&base)
        {
            return moves;
        }
        return one_at_a_time(c, state, plan, &base);
    }
    // Who helps: of the ways to meet the step's duties, the one whose
    // walks together are shortest (ties: the first).
    let mut best: Option<(u32, Vec<Option<HumanMove>>)> = None;
    for asked in ways {
        let Some(all) = rank_all(c, state, plan, &asked) else { continue };
        if let Some((cost, moves)) = together(&all)
            && best.as_ref().is_none_or(|b| cost < b.0)
        {
            best = Some((cost, moves));
        }
    }
    best.map_or_else(fallback, |b| b.1)
}

/// The most ways of meeting a step's duties that are compared.
const MAX_ASSIGNMENTS: usize = 16;

/// Every way of meeting the step's duties (one option per duty) as the
/// parts asked of each human; the plan's own when there are too many.
fn assignments<'c>(c: &'c Crowd, plan: &Plan<'c>) -> Vec<Vec<Vec<&'c CoverBits>>> {
    let k = c.humans.len();
    let Some(e) = plan.entry else { return vec![plan.asked.clone()] };
    let duties = &c.splits[e].duties;
    let count = duties.iter().try_fold(1usize, |a, d| a.checked_mul(d.len().max(1)));
    if count.is_none_or(|n| n > MAX_ASSIGNMENTS) {
        return vec![plan.asked.clone()];
    }
    let mut out: Vec<Vec<Vec<&CoverBits>>> = vec![vec![Vec::new(); k]];
    for opts in duties.iter().filter(|d| !d.is_empty()) {
        out = out
            .into_iter()
            .flat_map(|asked| {
                opts.iter().map(move |o| {
                    let mut a = asked.clone();
                    for (&h, part) in o.humans.iter().zip(&o.parts) {
                        a[h].push(part);
                    }
                    a
                })
            })
            .collect();
    }
    out
}

/// Every human's ranked moves and walk when `asked` are the parts asked of
/// each (`None`: a human stands on no pose of its index).
fn rank_all<'c>(
    c: &'c Crowd,
    state: &CrowdState,
    plan: &Plan<'_>,
    asked: &[Vec<&CoverBits>],
) -> Option<Vec<Ranked<'c>>> {
    let k = c.humans.len();
    let mut all: Vec<Ranked> = Vec::with_capacity(k);
    for (h, asked) in asked.iter().enumerate() {
        let idx = &c.humans[h];
        let i = idx.pose_index(state.humans[h])?;
        let cover = &c.covers[plan.forbidden[h] as usize];
        let encouraged: Vec<(u32, u32)> = asked.iter().flat_map(|p| p.cubes.iter().copied()).collect();
        // Alone, the one-human rule (which waits at a tray forbidden now).
        let put_off: Vec<usize> = if k > 1 { cover.trays.iter().map(|t| t.0 as usize).collect() } else { Vec::new() };
        let step = bounded::Step {
            from: i as u32,
            moves: &idx.moves[i],
            poses: &idx.poses,
            dist: &idx.dist,
            forbidden: &cover.cubes,
            encouraged: &encouraged,
            inventory: state.inventories[h],
            put_off: &put_off,
        };
        let ranked = c.bounded[h].ranked(&step);
        // Without a goal (what it misses is put off) it only keeps out of
        // the others' way; else it makes the reach its walk ahead starts with.
        let goal = c.bounded[h].goal(&step);
        let frozen = state.humans[h].reach.is_some()
            || goal.is_some()
                && ranked.first().is_some_and(|r| matches!(r.1, HumanMove::Reach(_) | HumanMove::Withdraw));
        let walker = walker(idx, state.humans[h].pos, goal, frozen);
        all.push(Ranked { ranked, walker });
    }
    Some(all)
}

/// Human `idx`'s walk from `at` to the cells it reaches target `goal`
/// (trays, then its plate) from (every cell when there is no goal).
fn walker(idx: &HumanIndex, at: Pos, goal: Option<usize>, frozen: bool) -> Option<Walker<'_>> {
    let g = &idx.walk;
    let goal = &g.goals[goal.unwrap_or(g.goals.len() - 1)];
    Some(Walker { graph: g, at: g.cell(at)?, goal, frozen })
}

/// The moves from the walks planned together, if that search fits and
/// every walking step it gives is one the human's part allows.
fn together(all: &[Ranked<'_>]) -> Option<(u32, Vec<Option<HumanMove>>)> {
    let walkers: Vec<Walker<'_>> = all.iter().map(|r| r.walker).collect::<Option<_>>()?;
    let (cost, steps) = first_steps(&walkers)?;
    let moves = all
        .iter()
        .zip(walkers.iter().zip(steps))
        .map(|(r, (w, step))| {
            let m = if w.frozen { r.ranked.first()?.1 } else { step };
            r.ranked.iter().any(|x| x.1 == m).then_some(Some(m))
        })
        .collect::<Option<_>>()?;
    Some((cost, moves))
}

/// One human at a time (the search did not fit): helpers first, then the
/// priority order; never onto a cell another human stands on or is advised
/// onto; a human standing where an earlier one's best move leads steps
/// aside if it can.
fn one_at_a_time(c: &Crowd, state: &CrowdState, plan: &Plan<'_>, all: &[Ranked<'_>]) -> Vec<Option<HumanMove>> {
    let k = all.len();
    let mut out = vec![None; k];
    let helps = |h: usize| plan.asked[h].iter().any(|p| !p.trays.is_empty());
    let first = plan.order.map_or(0, |o| c.first_of_order(o as usize));
    let mut turn: Vec<usize> = (0..k).collect();
    turn.sort_by_key(|&h| (!helps(h), (h + k - first) % k));
    // Cells advised onto, and cells an earlier human's best move needs.
    let mut advised: Vec<Pos> = Vec::with_capacity(k);
    let mut wanted: Vec<Pos> = Vec::new();
    for (n, &h) in turn.iter().enumerate() {
        let idx = &c.humans[h];
        let ranked = &all[h].ranked;
        let to = |w: u32| idx.poses[w as usize].pos;
        let held = |p: Pos| state.humans.iter().enumerate().any(|(j, q)| j != h && q.pos == p);
        let free = |&&(_, m, w): &&(u64, HumanMove, u32)| {
            !matches!(m, HumanMove::Move(_)) || !(advised.contains(&to(w)) || held(to(w)))
        };
        let walks = |r: &&(u64, HumanMove, u32)| matches!(r.1, HumanMove::Move(_));
        let aside = if wanted.contains(&state.humans[h].pos) { ranked.iter().filter(walks).find(free) } else { None };
        let Some(&(_, m, w)) = aside.or_else(|| ranked.iter().find(free)) else { continue };
        // Its best move leads onto a later human's cell: that one steps aside.
        if let Some(&(_, HumanMove::Move(_), bw)) = ranked.first()
            && turn[n + 1..].iter().any(|&j| state.humans[j].pos == to(bw))
        {
            wanted.push(to(bw));
        }
        if matches!(m, HumanMove::Move(_)) {
            advised.push(to(w));
        }
        out[h] = Some(m);
    }
    out
}
