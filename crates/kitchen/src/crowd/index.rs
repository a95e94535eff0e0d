//! The runtime index of a kitchen with several humans: per human its
//! proposition bits, poses and walking distances, and per advised state the
//! split advice (every pool cover as bits, tray names and a sentence).

use std::sync::Arc;

use layout::{HumanId, HumanMove, Layout, Pose, Target, TrayId};
use serde::{Deserialize, Serialize};
use tables::NamedCube;

use crate::kitchen::{Kitchen, KitchenError, NONE};
use crate::words::Names;

/// Which split order a step uses (the orders are the tables' sound rotations).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "kebab-case")]
pub enum Priority {
    /// Always the same order (index into the tables' orders; 0: human 1 first).
    Fixed {
        /// The order's index.
        order: u32,
    },
    /// The order rotates with the task rounds (robot burgers).
    Alternate,
    /// The human nearest to a tray the split gives to one of them goes first.
    Nearest,
}

impl std::str::FromStr for Priority {
    type Err = ();
    /// `fixed` (order 0), `fixed:N`, `alternate` or `nearest`.
    fn from_str(s: &str) -> Result<Priority, ()> {
        match s {
            "fixed" => Ok(Priority::Fixed { order: 0 }),
            "alternate" => Ok(Priority::Alternate),
            "nearest" => Ok(Priority::Nearest),
            other => other
                .strip_prefix("fixed:")
                .and_then(|n| n.parse().ok())
                .map(|order| Priority::Fixed { order })
                .ok_or(()),
        }
    }
}

/// Who is asked to meet a fairness duty that several humans can meet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Duty {
    /// Every capable human ("one of you, please ...").
    Every,
    /// The capable human nearest to the duty's tray (ties: the first).
    Nearest,
}

impl std::str::FromStr for Duty {
    type Err = ();
    /// `every` or `nearest`.
    fn from_str(s: &str) -> Result<Duty, ()> {
        match s {
            "every" => Ok(Duty::Every),
            "nearest" => Ok(Duty::Nearest),
            _ => Err(()),
        }
    }
}

/// Options of a session with several humans.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdOptions {
    /// The one-human options (violation rule, resets).
    #[serde(flatten)]
    pub base: crate::condition::Options,
    /// The split order per step.
    pub priority: Priority,
    /// The duty rule.
    pub duty: Duty,
}

impl Default for CrowdOptions {
    fn default() -> CrowdOptions {
        CrowdOptions {
            base: crate::condition::Options::default(),
            priority: Priority::Fixed { order: 0 },
            duty: Duty::Every,
        }
    }
}

/// A cover of what one human must not do, or is asked to do, as bits.
#[derive(Clone, Debug, Default)]
pub(crate) struct CoverBits {
    /// Cubes `(care, value)` over `propositions.human`.
    pub(crate) cubes: Vec<(u32, u32)>,
    /// The trays it names (cubes with one positive literal of a tray), sorted.
    pub(crate) trays: Vec<TrayId>,
    /// The cubes by name.
    pub(crate) named: Vec<NamedCube>,
}

impl CoverBits {
    pub(crate) fn matches(&self, sigma: u32) -> bool {
        self.cubes.iter().any(|&(care, value)| sigma & care == value)
    }
}

/// One way of meeting a duty.
#[derive(Clone, Debug)]
pub(crate) struct DutyOption {
    pub(crate) humans: Vec<usize>,
    /// Per human of `humans`, its part of the cube.
    pub(crate) parts: Vec<CoverBits>,
}

/// The split advice at one player-2 node.
#[derive(Clone, Debug)]
pub(crate) struct SplitAt {
    /// Per order (one entry when exact), per human: index into `covers`.
    pub(crate) forbidden: Vec<Vec<u32>>,
    /// Per fairness edge, the ways of meeting it.
    pub(crate) duties: Vec<Vec<DutyOption>>,
}

/// Per human: its poses, its steps and its walking distances.
#[derive(Clone, Debug)]
pub(crate) struct HumanIndex {
    pub(crate) poses: Vec<Pose>,
    pub(crate) moves: Vec<Vec<(u32, HumanMove)>>,
    /// Per target (trays, then its plate), per pose: steps until it reaches in.
    pub(crate) dist: Vec<Vec<u32>>,
    /// Per tray: its proposition's bit in `propositions.human` (0 if unused).
    pub(crate) prop: Vec<u32>,
    /// Per tray: its proposition's bit in DFA letters (0 if unused).
    pub(crate) letter: Vec<u64>,
    /// The names of its propositions, for sentences.
    pub(crate) names: Names,
    /// Its walking cells, for the walks planned together.
    pub(crate) walk: super::joint::WalkGraph,
    /// Pose index by [`pose_slot`] (`u32::MAX`: no such pose).
    slots: Vec<u32>,
    width: usize,
    targets: usize,
}

/// The slot of a pose in [`HumanIndex::slots`].
fn pose_slot(p: Pose, width: usize, targets: usize) -> usize {
    let reach = match p.reach {
        None => 0,
        Some(Target::Plate) => 1,
        Some(Target::Tray(t)) => 2 + t.0 as usize,
    };
    (p.pos.y as usize * width + p.pos.x as usize) * (targets + 2) + reach
}

impl HumanIndex {
    pub(crate) fn pose_index(&self, p: Pose) -> Option<usize> {
        if p.pos.x as usize >= self.width {
            return None;
        }
        let i = *self.slots.get(pose_slot(p, self.width, self.targets))?;
        (i != u32::MAX).then_some(i as usize)
    }

    /// Steps until reaching into `t` from `p`.
    pub(crate) fn distance(&self, p: Pose, t: Target) -> Option<u32> {
        let i = self.pose_index(p)?;
        let ti = match t {
            Target::Tray(id) => id.0 as usize,
            Target::Plate => self.dist.len() - 1,
        };
        let d = self.dist[ti][i];
        (d != u32::MAX).then_some(d)
    }
}

/// The index of a kitchen with several humans (one works too: its advice is
/// the joint advice, which is then the split).
#[derive(Debug)]
pub struct Crowd {
    pub(crate) kitchen: Arc<Kitchen>,
    pub(crate) humans: Vec<HumanIndex>,
    /// Dense over player-2 slots: index into `splits`, or NONE.
    pub(crate) split: Vec<u32>,
    pub(crate) splits: Vec<SplitAt>,
    /// Every cover, as bits.
    pub(crate) covers: Vec<CoverBits>,
    /// The source cubes of `covers` (for sentences).
    pub(crate) cover_cubes: Vec<Vec<NamedCube>>,
    /// Number of sound orders.
    pub(crate) orders: usize,
    /// Per sound order, the human that chooses first.
    pub(crate) order_first: Vec<usize>,
    /// Whether any order may be used at any step.
    pub(crate) mixed_sound: bool,
    /// Per human, the bounded NextMove planner (empty unless the tables'
    /// plan is the bounded planner's).
    pub(crate) bounded: Vec<crate::bounded::Bounded>,
}

fn human_index(layout: &Layout, i: HumanId, props: &[String], dprops: &[String]) -> HumanIndex {
    let floor = layout.floor(layout::Actor::Human);
    let mut poses = Vec::new();
    for p in floor {
        poses.push(Pose::at(p));
        let mut ts: Vec<Target> =
            layout::Dir::ALL.iter().filter_map(|&d| layout.human_target_in_dir(i, p, d)).collect();
        ts.sort();
        ts.dedup();
        poses.extend(ts.into_iter().map(|t| Pose { pos: p, reach: Some(t) }));
    }
    let index = |p: Pose| poses.iter().position(|&q| q == p).map(|x| x as u32);
    let moves: Vec<Vec<(u32, HumanMove)>> = poses
        .iter()
        .map(|&p| layout.human_moves_of(i, p).into_iter().filter_map(|(q, m)| index(q).map(|x| (x, m))).collect())
        .collect();
    let dist = crate::kitchen::walking_distances(&poses, &moves, layout.trays.len());
    let tray = |t: usize| layout.human_proposition_of(i, Target::Tray(TrayId(t as u8)));
    let prop =
        (0..layout.trays.len()).map(|t| props.iter().position(|p| *p == tray(t)).map_or(0, |b| 1u32 << b)).collect();
    let letter =
        (0..layout.trays.len()).map(|t| dprops.iter().position(|p| *p == tray(t)).map_or(0, |b| 1u64 << b)).collect();
    let (width, targets) = (layout.width as usize, layout.trays.len());
    let mut slots = vec![u32::MAX; width * layout.height as usize * (targets + 2)];
    for (x, &p) in poses.iter().enumerate() {
        slots[pose_slot(p, width, targets)] = x as u32;
    }
    let walk = super::joint::WalkGraph::of(&poses, &moves, targets + 1);
    HumanIndex { poses, moves, dist, prop, letter, names: Names::of_human(layout, i), walk, slots, width, targets }
}

impl Crowd {
    /// Index `kitchen` (from [`Kitchen::with_humans`]) for sessions with its humans.
    pub fn new(kitchen: Arc<Kitchen>) -> Result<Crowd, KitchenError> {
        let t = kitchen.tables();
        let layout = kitchen.layout();
        let props = &t.propositions.human;
        let humans: Vec<HumanIndex> =
            layout.humans().map(|i| human_index(layout, i, props, &t.dfa.propositions)).collect();
        let bit = |name: &String| props.iter().position(|h| h == name).map(|b| 1u32 << b);
        let bits_of = |cubes: &[NamedCube], h: usize| -> CoverBits {
            let mut out = CoverBits::default();
            for c in cubes {
                // An unknown positive literal never holds; an unknown negative one always does.
                let Some(pos) = c.pos.iter().map(bit).collect::<Option<Vec<u32>>>() else { continue };
                let pos = pos.into_iter().fold(0, |a, b| a | b);
                let neg = c.neg.iter().filter_map(bit).fold(0, |a, b| a | b);
                out.cubes.push((pos | neg, pos));
                out.named.push(c.clone());
                if let [p] = c.pos.as_slice() {
                    for tr in 0..layout.trays.len() {
                        let id = TrayId(tr as u8);
                        if layout.human_proposition_of(HumanId(h as u32), Target::Tray(id)) == *p
                            && !out.trays.contains(&id)
                        {
                            out.trays.push(id);
                        }
                    }
                }
            }
            out.trays.sort();
            out
        };
        let mut split = vec![NONE; kitchen.advice.len()];
        let mut splits = Vec::new();
        let (covers, cover_cubes, order_first, mixed_sound) = match &t.humans {
            Some(h) => {
                let human_of = |c: &Vec<NamedCube>| -> usize {
                    // A pool cover's literals are one human's.
                    c.iter()
                        .flat_map(|x| x.pos.iter().chain(&x.neg))
                        .find_map(|p| h.propositions.iter().position(|ps| ps.contains(p)))
                        .unwrap_or(0)
                };
                let covers: Vec<CoverBits> = h.covers.iter().map(|c| bits_of(c, human_of(c))).collect();
                for e in &h.advice {
                    let r = tables::RobotStateId(e.robot);
                    if e.robot as usize >= t.robot.states.len()
                        || e.action as usize >= t.robot.states[e.robot as usize].actions.len()
                        || e.dfa as usize >= kitchen.nq
                    {
                        return Err(KitchenError::Inconsistent(format!("split entry {},{}", e.robot, e.dfa)));
                    }
                    split[kitchen.slot(r, e.action, e.dfa)] = splits.len() as u32;
                    let duties = e
                        .duties
                        .iter()
                        .map(|opts| {
                            opts.iter()
                                .map(|d| {
                                    let humans: Vec<usize> = d.humans.iter().map(|&x| x as usize).collect();
                                    let parts = humans
                                        .iter()
                                        .map(|&x| {
                                            let mine = |p: &String| h.propositions[x].contains(p);
                                            let cube = NamedCube {
                                                pos: d.cube.pos.iter().filter(|p| mine(p)).cloned().collect(),
                                                neg: d.cube.neg.iter().filter(|p| mine(p)).cloned().collect(),
                                            };
                                            bits_of(&[cube], x)
                                        })
                                        .collect();
                                    DutyOption { humans, parts }
                                })
                                .collect()
                        })
                        .collect();
                    splits.push(SplitAt { forbidden: e.forbidden.clone(), duties });
                }
                (covers, h.covers.clone(), h.orders.iter().map(|o| o[0] as usize).collect::<Vec<_>>(), h.mixed_sound)
            }
            None => {
                // One human: the joint advice is the split.
                let mut covers = vec![CoverBits::default()];
                let mut cover_cubes = vec![Vec::new()];
                for (slot, &a) in kitchen.advice.iter().enumerate() {
                    if a == NONE {
                        continue;
                    }
                    let e = &t.advice[a as usize];
                    covers.push(bits_of(&e.forbidden, 0));
                    cover_cubes.push(e.forbidden.clone());
                    let duties = e
                        .encouraged
                        .iter()
                        .map(|c| vec![DutyOption { humans: vec![0], parts: vec![bits_of(std::slice::from_ref(c), 0)] }])
                        .collect();
                    split[slot] = splits.len() as u32;
                    splits.push(SplitAt { forbidden: vec![vec![covers.len() as u32 - 1]], duties });
                }
                (covers, cover_cubes, vec![0], true)
            }
        };
        let orders = order_first.len();
        let bounded = if t.next_move.as_ref().is_some_and(|p| p.bounded.is_some()) {
            humans.iter().map(|x| crate::bounded::Bounded::new(&x.poses, &x.dist, x.prop.clone())).collect()
        } else {
            Vec::new()
        };
        Ok(Crowd { kitchen, humans, split, splits, covers, cover_cubes, orders, order_first, mixed_sound, bounded })
    }

    /// The kitchen.
    pub fn kitchen(&self) -> &Arc<Kitchen> {
        &self.kitchen
    }

    /// Number of humans.
    pub fn num_humans(&self) -> usize {
        self.humans.len()
    }

    /// Number of sound split orders.
    pub fn orders(&self) -> usize {
        self.orders
    }

    /// The human that chooses first in sound order `o`.
    pub(crate) fn first_of_order(&self, o: usize) -> usize {
        self.order_first.get(o).copied().unwrap_or(0)
    }

    /// Whether `opts` can be used with these tables: a fixed order that
    /// exists, and a rule that mixes orders only where mixing is sound.
    pub fn check_options(&self, opts: &CrowdOptions) -> Result<(), String> {
        match opts.priority {
            Priority::Fixed { order } if order as usize >= self.orders => {
                Err(format!("split order {order} does not exist; the tables have {} sound orders", self.orders))
            }
            Priority::Alternate | Priority::Nearest if !self.mixed_sound => Err(
                "these tables' split orders may not be mixed (the mixed assumption was not sound); use a fixed order"
                    .to_string(),
            ),
            _ => Ok(()),
        }
    }

    /// The sentence for human `h` of a forbidden cover and the duty parts asked of it.
    pub(crate) fn sentence(&self, h: usize, cover: u32, asked: &[&CoverBits], lang: crate::words::Language) -> String {
        let forbidden = &self.cover_cubes[cover as usize];
        let mut encouraged: Vec<NamedCube> = Vec::new();
        for c in asked.iter().flat_map(|c| c.named.iter()) {
            if !encouraged.contains(c) {
                encouraged.push(c.clone());
            }
        }
        crate::words::sentence_in(lang, forbidden, &encouraged, &self.humans[h].names)
    }
}
