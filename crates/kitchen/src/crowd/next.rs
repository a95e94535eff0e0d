//! The next moves of a step with several humans, by the bounded planner's
//! rule for several ([`tables::BOUNDED_CROWD_RULE`]): each human is advised
//! the cheapest of the moves its own part of the split allows (so the joint
//! moves stay inside the joint assumption, which is what the split
//! guarantees), one human at a time: the human asked to help first (help
//! duties go to one human, the nearest), then the others in the step's
//! priority order.
//!
//! Two humans must not stop each other for good, so: a human is never
//! advised onto a cell another human stands on or is advised onto (no
//! advised move is blocked); a human standing where an earlier human's best
//! move leads steps aside if it can; and a tray the human's part forbids now
//! is left out of its walk ahead (it does not wait at it, in a partner's
//! way).

use layout::{HumanMove, Pos};

use super::index::Crowd;
use super::plan::Plan;
use super::record::CrowdState;
use crate::bounded;

/// Per human, its advised move of the coming step (`None`: the tables have
/// no bounded plan, or nothing its part allows is free).
pub(crate) fn next_moves(c: &Crowd, state: &CrowdState, plan: &Plan<'_>) -> Vec<Option<HumanMove>> {
    let k = c.humans.len();
    let mut out = vec![None; k];
    if c.bounded.len() != k {
        return out;
    }
    let helps = |h: usize| plan.asked[h].iter().any(|p| !p.trays.is_empty());
    let first = plan.order.map_or(0, |o| c.first_of_order(o as usize));
    let mut turn: Vec<usize> = (0..k).collect();
    turn.sort_by_key(|&h| (!helps(h), (h + k - first) % k));
    // Cells advised onto, and cells an earlier human's best move needs.
    let mut advised: Vec<Pos> = Vec::with_capacity(k);
    let mut wanted: Vec<Pos> = Vec::new();
    for (n, &h) in turn.iter().enumerate() {
        let idx = &c.humans[h];
        let Some(i) = idx.pose_index(state.humans[h]) else { continue };
        let cover = &c.covers[plan.forbidden[h] as usize];
        let encouraged: Vec<(u32, u32)> = plan.asked[h].iter().flat_map(|p| p.cubes.iter().copied()).collect();
        // Alone, the one-human rule (which waits at a tray forbidden now).
        let put_off: Vec<usize> = if k > 1 { cover.trays.iter().map(|t| t.0 as usize).collect() } else { Vec::new() };
        let step = bounded::Step {
            moves: &idx.moves[i],
            poses: &idx.poses,
            dist: &idx.dist,
            forbidden: &cover.cubes,
            encouraged: &encouraged,
            inventory: state.inventories[h],
            put_off: &put_off,
        };
        let ranked = c.bounded[h].ranked(&step);
        let to = |w: u32| idx.poses[w as usize].pos;
        let held = |p: Pos| state.humans.iter().enumerate().any(|(j, q)| j != h && q.pos == p);
        let free = |&&(_, m, w): &&(u64, HumanMove, u32)| {
            !matches!(m, HumanMove::Move(_)) || !(advised.contains(&to(w)) || held(to(w)))
        };
        let walks = |r: &&(u64, HumanMove, u32)| matches!(r.1, HumanMove::Move(_));
        let aside = if wanted.contains(&state.humans[h].pos) {
            ranked.iter().filter(walks).find(free)
        } else {
            None
        };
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
