//! Which part of the split advice each human is shown in a step: the
//! split entry of the robot's coming move, the order of priority where the
//! sound orders differ (fixed, alternating or the nearest human first) and
//! who is asked to help (every capable human or the nearest).

use layout::{Target, TrayId};

use super::index::{CoverBits, Crowd, CrowdOptions, Duty, Priority, SplitAt};
use super::record::CrowdState;
use crate::kitchen::NONE;
use crate::state::Phase;

/// The advice of the coming step, per human.
#[derive(Clone, Debug, Default)]
pub(crate) struct Plan<'c> {
    /// The split entry, if any.
    pub(crate) entry: Option<usize>,
    /// The order used where the orders differ.
    pub(crate) order: Option<u32>,
    /// Per human: its forbidden cover (index into `covers`).
    pub(crate) forbidden: Vec<u32>,
    /// Per human: the duty parts asked of it.
    pub(crate) asked: Vec<Vec<&'c CoverBits>>,
}

/// Human `h`'s walking distance to the nearest of `trays` (0 without trays).
fn nearest(c: &Crowd, state: &CrowdState, h: usize, trays: &[TrayId]) -> u32 {
    if trays.is_empty() {
        return 0;
    }
    let idx = &c.humans[h];
    trays.iter().filter_map(|&t| idx.distance(state.humans[h], Target::Tray(t))).min().unwrap_or(u32::MAX)
}

/// The order whose first human is nearest to a tray the orders disagree on.
fn nearest_order(c: &Crowd, state: &CrowdState, at: &SplitAt) -> u32 {
    let k = c.humans.len();
    let mut contested: Vec<TrayId> = Vec::new();
    for h in 0..k {
        for per in &at.forbidden {
            for &t in &c.covers[per[h] as usize].trays {
                let everywhere = at.forbidden.iter().all(|o| c.covers[o[h] as usize].trays.contains(&t));
                if !everywhere && !contested.contains(&t) {
                    contested.push(t);
                }
            }
        }
    }
    let first = (0..k).min_by_key(|&h| (nearest(c, state, h, &contested), h)).unwrap_or(0);
    (0..at.forbidden.len()).find(|&o| c.first_of_order(o) == first).unwrap_or(0) as u32
}

/// The advice of the coming step in `state`, with help duties asked by
/// `duty` (the options' rule, or [`Duty::Nearest`] for next moves: one
/// helper).
pub(crate) fn plan_of<'c>(c: &'c Crowd, state: &CrowdState, options: &CrowdOptions, duty: Duty) -> Plan<'c> {
    let k = c.humans.len();
    let (Phase::Task(q) | Phase::Delivering(q)) = state.phase;
    let slot = c.kitchen.slot(state.robot, c.kitchen.robot_action(state.robot, state.phase), q);
    let e = c.split[slot];
    if e == NONE {
        return Plan { entry: None, order: None, forbidden: vec![0; k], asked: vec![Vec::new(); k] };
    }
    let at = &c.splits[e as usize];
    let order = if at.forbidden.len() == 1 {
        None
    } else {
        Some(match options.priority {
            Priority::Fixed { order } => order,
            Priority::Alternate => state.robot_burgers % at.forbidden.len() as u32,
            Priority::Nearest => nearest_order(c, state, at),
        })
    };
    let forbidden = at.forbidden[order.unwrap_or(0) as usize].clone();
    let mut asked: Vec<Vec<&CoverBits>> = vec![Vec::new(); k];
    for opts in &at.duties {
        let chosen: Vec<usize> = match duty {
            Duty::Every => (0..opts.len()).collect(),
            Duty::Nearest => {
                let cost = |o: usize| {
                    let d = &opts[o];
                    d.humans.iter().zip(&d.parts).map(|(&h, p)| nearest(c, state, h, &p.trays)).max().unwrap_or(0)
                };
                (0..opts.len()).min_by_key(|&o| (cost(o), o)).into_iter().collect()
            }
        };
        for o in chosen {
            for (&h, part) in opts[o].humans.iter().zip(&opts[o].parts) {
                asked[h].push(part);
            }
        }
    }
    Plan { entry: Some(e as usize), order, forbidden, asked }
}
