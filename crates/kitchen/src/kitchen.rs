//! [`Kitchen`]: advice tables indexed for stepping (dense strategy and
//! advice lookups, the human's moves and distances, the decoded NextMove
//! policy, advice cubes as bits and as sentences).

use layout::{HumanMove, Layout, Pose, Target, TrayId};
use tables::{NamedCube, RobotStateId, Tables};

use crate::state::Phase;

/// Why a kitchen cannot be made from tables.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KitchenError {
    /// The tables are for an explicit MDP, not a kitchen.
    #[error("the tables have no kitchen layout (scenario `{0}` is an explicit MDP)")]
    NoKitchen(String),
    /// The robot has no delivery plan.
    #[error("the tables have no delivery plan")]
    NoDelivery,
    /// The tables are for several humans: they run in a `CrowdSession`.
    #[error(
        "the tables of scenario `{0}` are for {1} humans, and a one-human session cannot run them (several humans play in a crowd session: `adviser simulate`, `adviser replay` and the game's `?humans=2`; the study server does not run them yet)"
    )]
    SeveralHumans(String, usize),
    /// The tables do not fit together.
    #[error("inconsistent tables: {0}")]
    Inconsistent(String),
    /// The condition shows advice the tables do not hold: `next-move`
    /// without a NextMove plan would show nothing at all.
    #[error(
        "the tables of scenario `{scenario}` hold no NextMove plan ({reason}), so the `{condition}` condition would show no advice; give the planner a larger budget (`adviser synth --plan-max-states`), pick a smaller kitchen, or leave `{condition}` out"
    )]
    NoAdvice {
        /// The scenario.
        scenario: String,
        /// The condition that needs the advice.
        condition: crate::condition::Condition,
        /// Why the tables have no plan (the synthesis's words).
        reason: String,
    },
}

/// "No entry" in the dense lookups.
pub(crate) const NONE: u32 = u32::MAX;

/// The runtime form of advice tables: dense lookups for the step function.
#[derive(Debug)]
pub struct Kitchen {
    pub(crate) tables: Tables,
    pub(crate) nq: usize,
    /// `strategy[robot * nq + q]`: action index or NONE.
    pub(crate) strategy: Vec<u32>,
    /// `advice[(action_base[robot] + action) * nq + q]`: index into `tables.advice` or NONE.
    pub(crate) advice: Vec<u32>,
    pub(crate) action_base: Vec<u32>,
    /// Per tray, the bit of its human proposition in DFA letters (0 if unused).
    pub(crate) human_bit: Vec<u64>,
    /// Per tray, the index of its human proposition in `propositions.human`.
    pub(crate) human_prop: Vec<Option<usize>>,
    /// Per robot state, its label as a DFA letter.
    pub(crate) robot_letter: Vec<u64>,
    pub(crate) delivering: Vec<bool>,
    /// The human's poses, their moves (target pose index, move), and the
    /// walking distance from each pose to reach each target (trays, then the plate).
    pub(crate) human_poses: Vec<Pose>,
    pub(crate) human_moves: Vec<Vec<(u32, HumanMove)>>,
    pub(crate) human_dist: Vec<Vec<u32>>,
    /// The NextMove policy, decoded: sorted keys and their moves.
    pub(crate) policy: Option<(Vec<u64>, Vec<HumanMove>)>,
    /// Per advice entry, its sentence (the `text` condition).
    /// Each advice's sentence, per language (`Language::index`).
    pub(crate) advice_text: Vec<Vec<String>>,
    /// Per advice entry, its cubes as bits.
    pub(crate) advice_bits: Vec<AdviceBits>,
    /// The bounded NextMove planner, when the tables' plan is its.
    pub(crate) bounded: Option<crate::bounded::Bounded>,
}

impl Kitchen {
    /// Index the tables of a one-human kitchen for fast stepping
    /// ([`crate::Session`]); tables for several humans are refused (they
    /// run in a [`crate::CrowdSession`], see [`Kitchen::with_humans`]).
    pub fn new(tables: Tables) -> Result<Kitchen, KitchenError> {
        if let Some(k) = &tables.kitchen
            && (k.layout.num_humans() > 1 || tables.humans.is_some())
        {
            return Err(KitchenError::SeveralHumans(tables.scenario.id.clone(), k.layout.num_humans()));
        }
        Kitchen::with_humans(tables)
    }

    /// Index the tables of a kitchen with any number of humans (the
    /// robot's strategy, the joint advice and the DFA; the per-human parts
    /// are indexed by [`crate::Crowd::new`]).
    pub fn with_humans(tables: Tables) -> Result<Kitchen, KitchenError> {
        let Some(kitchen) = &tables.kitchen else { return Err(KitchenError::NoKitchen(tables.scenario.id.clone())) };
        let layout = &kitchen.layout;
        let humans_in_tables = tables.humans.as_ref().map_or(1, |h| h.propositions.len());
        if humans_in_tables != layout.num_humans() {
            return Err(KitchenError::Inconsistent(format!(
                "{} humans in the kitchen, {humans_in_tables} in the advice",
                layout.num_humans()
            )));
        }
        if let Some(h) = &tables.humans {
            h.check().map_err(KitchenError::Inconsistent)?;
        }
        let delivery = tables.delivery.as_ref().ok_or(KitchenError::NoDelivery)?;
        let nr = tables.robot.states.len();
        tables.dfa.check().map_err(KitchenError::Inconsistent)?;
        let nq = tables.dfa.num_states();
        if delivery.action.len() != nr {
            return Err(KitchenError::Inconsistent("delivery plan size".into()));
        }
        let (strategy, action_base, advice) = dense_lookups(&tables, nq)?;
        let dprop = |name: &str| tables.dfa.propositions.iter().position(|p| p == name);
        let human_bit = (0..layout.trays.len())
            .map(|i| dprop(&layout.human_proposition(Target::Tray(TrayId(i as u8)))).map_or(0, |b| 1u64 << b))
            .collect();
        let human_prop = (0..layout.trays.len())
            .map(|i| {
                let name = layout.human_proposition(Target::Tray(TrayId(i as u8)));
                tables.propositions.human.iter().position(|p| *p == name)
            })
            .collect();
        let mut robot_letter = Vec::with_capacity(nr);
        for s in &tables.robot.states {
            let pose =
                s.pose.ok_or_else(|| KitchenError::Inconsistent(format!("robot state {} has no pose", s.name)))?;
            robot_letter.push(pose.reach.and_then(|t| dprop(&layout.robot_proposition(t))).map_or(0, |b| 1u64 << b));
        }
        let mut delivering = vec![false; nr];
        for s in &delivery.delivery_states {
            *delivering.get_mut(s.0 as usize).ok_or_else(|| KitchenError::Inconsistent("delivery state".into()))? =
                true;
        }
        let policy = match tables.next_move.as_ref().and_then(|plan| plan.policy.as_ref()) {
            Some(p) => {
                if p.dfa_states as usize != nq
                    || p.trays as usize != layout.trays.len()
                    || p.poses != layout.human_poses()
                {
                    return Err(KitchenError::Inconsistent("NextMove policy dimensions".into()));
                }
                Some(p.decode().map_err(|e| KitchenError::Inconsistent(e.to_string()))?)
            }
            None => None,
        };
        let names = crate::words::Names::of_layout(layout);
        let advice_text: Vec<Vec<String>> = crate::words::Language::ALL
            .iter()
            .map(|&lang| {
                tables
                    .advice
                    .iter()
                    .map(|a| crate::words::sentence_in(lang, &a.forbidden, &a.encouraged, &names))
                    .collect()
            })
            .collect();
        let human_poses = layout.human_poses();
        let index = |p: Pose| human_poses.iter().position(|&q| q == p).map(|i| i as u32);
        let human_moves: Vec<Vec<(u32, HumanMove)>> = human_poses
            .iter()
            .map(|&p| layout.human_moves(p).into_iter().filter_map(|(q, m)| index(q).map(|i| (i, m))).collect())
            .collect();
        let human_dist = walking_distances(&human_poses, &human_moves, layout.trays.len());
        let advice_bits = advice_bits(&tables, layout, &advice_text[crate::words::Language::English.index()]);
        let mut k = Kitchen {
            tables,
            nq,
            strategy,
            advice,
            action_base,
            human_bit,
            human_prop,
            robot_letter,
            delivering,
            human_poses,
            human_moves,
            human_dist,
            policy,
            advice_bits,
            advice_text,
            bounded: None,
        };
        if k.policy.is_none() && k.tables.next_move.as_ref().is_some_and(|p| p.bounded.is_some()) {
            let bits = k.human_prop.iter().map(|p| p.map_or(0, |i| 1u32 << i)).collect();
            k.bounded = Some(crate::bounded::Bounded::new(&k.human_poses, &k.human_dist, bits));
        }
        Ok(k)
    }

    /// Whether the tables hold the advice `condition` shows: every
    /// condition but `next-move` needs only the assumptions (always there);
    /// `next-move` needs a NextMove plan.
    pub fn supports(&self, condition: crate::condition::Condition) -> Result<(), KitchenError> {
        if condition != crate::condition::Condition::NextMove || self.policy.is_some() || self.bounded.is_some() {
            return Ok(());
        }
        let reason = match &self.tables.next_move_error {
            Some(e) => e.clone(),
            None => "the tables were made without one".to_string(),
        };
        Err(KitchenError::NoAdvice { scenario: self.tables.scenario.id.clone(), condition, reason })
    }

    /// The human's possible steps from `pose`: (next pose, move), in the layout's order.
    pub fn human_moves(&self, pose: Pose) -> impl Iterator<Item = (Pose, HumanMove)> + '_ {
        let i = self.human_poses.iter().position(|&q| q == pose);
        i.into_iter().flat_map(move |i| self.human_moves[i].iter().map(|&(w, m)| (self.human_poses[w as usize], m)))
    }

    /// Steps for the human from `pose` until it reaches into `target`, if possible.
    pub fn human_distance(&self, pose: Pose, target: Target) -> Option<u32> {
        let i = self.human_poses.iter().position(|&q| q == pose)?;
        let t = match target {
            Target::Tray(id) => id.0 as usize,
            Target::Plate => self.human_dist.len() - 1,
        };
        let d = *self.human_dist.get(t)?.get(i)?;
        (d != u32::MAX).then_some(d)
    }

    /// The tables.
    pub fn tables(&self) -> &Tables {
        &self.tables
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.tables.kitchen.as_ref().expect("checked in new").layout
    }

    /// The pose of robot state `s`.
    pub fn robot_pose(&self, s: RobotStateId) -> Pose {
        self.tables.robot.states[s.0 as usize].pose.expect("checked in new")
    }

    /// The robot's action index in `phase` at robot state `robot`: the
    /// strategy's while working, the delivery plan's while delivering.
    pub(crate) fn robot_action(&self, robot: RobotStateId, phase: Phase) -> u32 {
        match phase {
            Phase::Task(q) => {
                let a = self.strategy[robot.0 as usize * self.nq + q as usize];
                if a == NONE { 0 } else { a }
            }
            Phase::Delivering(_) => {
                self.tables.delivery.as_ref().expect("checked").action[robot.0 as usize].unwrap_or(0)
            }
        }
    }

    /// The robot's next state after `action` at `robot`: chance resolved
    /// with the session's generator `rng`, drawn only when the action has
    /// several outcomes.
    pub(crate) fn robot_outcome(&self, robot: RobotStateId, action: u32, rng: &mut u64) -> RobotStateId {
        let outcomes = &self.tables.robot.states[robot.0 as usize].actions[action as usize].outcomes;
        if outcomes.len() == 1 {
            return outcomes[0].0;
        }
        let x = (crate::rng::splitmix64(rng) >> 11) as f64 / (1u64 << 53) as f64;
        let mut acc = 0.0;
        for &(t, p) in outcomes {
            acc += p;
            if x < acc {
                return t;
            }
        }
        outcomes[outcomes.len() - 1].0
    }

    /// The dense slot of player-2 node (robot, action, DFA state `q`).
    pub(crate) fn slot(&self, robot: RobotStateId, action: u32, q: u32) -> usize {
        (self.action_base[robot.0 as usize] + action) as usize * self.nq + q as usize
    }

    /// Number of humans in the kitchen.
    pub fn num_humans(&self) -> usize {
        self.layout().num_humans()
    }

    pub(crate) fn initial_robot(&self) -> RobotStateId {
        self.tables.robot.initial
    }
}

/// The strategy, the first action slot per robot state, and the advice, dense.
type DenseLookups = (Vec<u32>, Vec<u32>, Vec<u32>);

/// The dense strategy (`[robot * nq + q]`), the first action slot of each
/// robot state, and the dense advice (`[(action_base[robot] + action) * nq + q]`),
/// every entry checked against the robot and the DFA.
fn dense_lookups(tables: &Tables, nq: usize) -> Result<DenseLookups, KitchenError> {
    let nr = tables.robot.states.len();
    let mut strategy = vec![NONE; nr * nq];
    for e in &tables.strategy {
        let (r, q) = (e.robot as usize, e.dfa as usize);
        if r >= nr || q >= nq || e.action as usize >= tables.robot.states[r].actions.len() {
            return Err(KitchenError::Inconsistent(format!("strategy entry {r},{q}")));
        }
        strategy[r * nq + q] = e.action;
    }
    let mut action_base = Vec::with_capacity(nr);
    let mut total = 0u32;
    for s in &tables.robot.states {
        action_base.push(total);
        total += s.actions.len() as u32;
    }
    let mut advice = vec![NONE; total as usize * nq];
    for (i, a) in tables.advice.iter().enumerate() {
        let (r, q) = (a.robot as usize, a.dfa as usize);
        if r >= nr || q >= nq || a.action as usize >= tables.robot.states[r].actions.len() {
            return Err(KitchenError::Inconsistent(format!("advice entry {r},{q}")));
        }
        advice[(action_base[r] + a.action) as usize * nq + q] = i as u32;
    }
    Ok((strategy, action_base, advice))
}

/// Every advice entry as bit cubes over the human propositions, and what
/// its pictograms (`layout`'s trays) and its sentence (`advice_text`) show.
fn advice_bits(tables: &Tables, layout: &Layout, advice_text: &[String]) -> Vec<AdviceBits> {
    let tray_props: Vec<String> =
        (0..layout.trays.len()).map(|i| layout.human_proposition(Target::Tray(TrayId(i as u8)))).collect();
    let names_a_tray = |c: &NamedCube| matches!(c.pos.as_slice(), [p] if tray_props.contains(p));
    let bit = |name: &String| tables.propositions.human.iter().position(|h| h == name).map(|i| 1u32 << i);
    let bits = |cubes: &[NamedCube]| -> Vec<(u32, u32)> {
        cubes
            .iter()
            .filter_map(|c| {
                // An unknown positive literal never holds; an unknown negative one always does.
                let pos = c.pos.iter().map(bit).collect::<Option<Vec<u32>>>()?.into_iter().fold(0, |a, b| a | b);
                let neg = c.neg.iter().filter_map(bit).fold(0, |a, b| a | b);
                Some((pos | neg, pos))
            })
            .collect()
    };
    tables
        .advice
        .iter()
        .zip(advice_text)
        .map(|(a, text)| AdviceBits {
            forbidden: bits(&a.forbidden),
            encouraged: bits(&a.encouraged),
            pictograms_shown: a.forbidden.iter().chain(&a.encouraged).any(names_a_tray),
            encouraged_listed: a.encouraged.iter().any(names_a_tray),
            text_shown: !text.is_empty(),
        })
        .collect()
}

/// Per target (the trays, then the plate), per pose: the steps from the pose
/// until reaching into the target (`u32::MAX`: never), by a backward
/// breadth-first search from the poses that reach it.
pub(crate) fn walking_distances(poses: &[Pose], moves: &[Vec<(u32, HumanMove)>], trays: usize) -> Vec<Vec<u32>> {
    let n = poses.len();
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (v, ms) in moves.iter().enumerate() {
        for &(w, _) in ms {
            preds[w as usize].push(v as u32);
        }
    }
    (0..trays)
        .map(|t| Target::Tray(TrayId(t as u8)))
        .chain([Target::Plate])
        .map(|t| {
            let mut d = vec![u32::MAX; n];
            let mut queue: std::collections::VecDeque<u32> =
                (0..n as u32).filter(|&i| poses[i as usize].reach == Some(t)).inspect(|&i| d[i as usize] = 0).collect();
            while let Some(w) = queue.pop_front() {
                for &v in &preds[w as usize] {
                    if d[v as usize] == u32::MAX {
                        d[v as usize] = d[w as usize] + 1;
                        queue.push_back(v);
                    }
                }
            }
            d
        })
        .collect()
}

/// An advice entry as bit cubes over the human propositions (bit `i`:
/// `propositions.human[i]`), and what its pictograms and sentence show.
#[derive(Clone, Debug)]
pub(crate) struct AdviceBits {
    pub(crate) forbidden: Vec<(u32, u32)>,
    pub(crate) encouraged: Vec<(u32, u32)>,
    /// Some cube names a tray (LeastLimiting shows it).
    pub(crate) pictograms_shown: bool,
    /// An encouraged tray is named (so following means taking it).
    pub(crate) encouraged_listed: bool,
    /// The sentence is not empty.
    pub(crate) text_shown: bool,
}
