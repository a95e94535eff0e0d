//! A study session: the robot and the participant in lockstep, advice per
//! condition, collisions, violations and resets, and one log record per step.

use std::sync::Arc;

use layout::{HumanInput, HumanMove, Inventories, Inventory, Layout, Pose, Target, TrayId};
use serde::{Deserialize, Serialize};
use synthesis::tables::fnv1a64;
use synthesis::{NamedCube, RobotStateId, Tables};

use crate::condition::{Condition, Options, ViolationRule};

/// Why a kitchen cannot be made from tables.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KitchenError {
    /// The tables are for an explicit MDP, not a kitchen.
    #[error("the tables have no kitchen layout (scenario `{0}` is an explicit MDP)")]
    NoKitchen(String),
    /// The robot has no delivery plan.
    #[error("the tables have no delivery plan")]
    NoDelivery,
    /// The tables do not fit together.
    #[error("inconsistent tables: {0}")]
    Inconsistent(String),
}

const NONE: u32 = u32::MAX;

/// The runtime form of advice tables: dense lookups for the step function.
#[derive(Debug)]
pub struct Kitchen {
    tables: Tables,
    nq: usize,
    /// `strategy[robot * nq + q]`: action index or NONE.
    strategy: Vec<u32>,
    /// `advice[(action_base[robot] + action) * nq + q]`: index into `tables.advice` or NONE.
    advice: Vec<u32>,
    action_base: Vec<u32>,
    /// Per tray, the bit of its human proposition in DFA letters (0 if unused).
    human_bit: Vec<u64>,
    /// Per tray, the index of its human proposition in `propositions.human`.
    human_prop: Vec<Option<usize>>,
    /// Per robot state, its label as a DFA letter.
    robot_letter: Vec<u64>,
    delivering: Vec<bool>,
    /// The human's poses, their moves (target pose index, move), and the
    /// walking distance from each pose to reach each target (trays, then the plate).
    human_poses: Vec<Pose>,
    human_moves: Vec<Vec<(u32, HumanMove)>>,
    human_dist: Vec<Vec<u32>>,
    /// The NextMove policy, decoded: sorted keys and their moves.
    policy: Option<(Vec<u64>, Vec<HumanMove>)>,
    /// Per advice entry, its sentence (the `text` condition).
    advice_text: Vec<String>,
    /// Per advice entry, its cubes as bits.
    advice_bits: Vec<AdviceBits>,
}

impl Kitchen {
    /// Index the tables for fast stepping.
    pub fn new(tables: Tables) -> Result<Kitchen, KitchenError> {
        let Some(kitchen) = &tables.kitchen else { return Err(KitchenError::NoKitchen(tables.scenario.id.clone())) };
        let layout = &kitchen.layout;
        let delivery = tables.delivery.as_ref().ok_or(KitchenError::NoDelivery)?;
        let nr = tables.robot.states.len();
        let nq = tables.dfa.states.len();
        if delivery.action.len() != nr {
            return Err(KitchenError::Inconsistent("delivery plan size".into()));
        }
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
        let policy = match &tables.next_move {
            Some(plan) => {
                let p = &plan.policy;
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
        let advice_text =
            tables.advice.iter().map(|a| crate::words::sentence(&a.forbidden, &a.encouraged, &names)).collect();
        let human_poses = layout.human_poses();
        let index = |p: Pose| human_poses.iter().position(|&q| q == p).map(|i| i as u32);
        let human_moves: Vec<Vec<(u32, HumanMove)>> = human_poses
            .iter()
            .map(|&p| layout.human_moves(p).into_iter().filter_map(|(q, m)| index(q).map(|i| (i, m))).collect())
            .collect();
        // Backward breadth-first search from the poses that reach each target.
        let targets: Vec<Target> =
            (0..layout.trays.len()).map(|i| Target::Tray(TrayId(i as u8))).chain([Target::Plate]).collect();
        let n = human_poses.len();
        let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (v, ms) in human_moves.iter().enumerate() {
            for &(w, _) in ms {
                preds[w as usize].push(v as u32);
            }
        }
        let human_dist = targets
            .iter()
            .map(|&t| {
                let mut d = vec![u32::MAX; n];
                let mut queue: std::collections::VecDeque<u32> = (0..n as u32)
                    .filter(|&i| human_poses[i as usize].reach == Some(t))
                    .inspect(|&i| d[i as usize] = 0)
                    .collect();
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
            .collect();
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
        let advice_bits = tables
            .advice
            .iter()
            .zip(&advice_text)
            .map(|(a, text): (&synthesis::tables::AdviceEntry, &String)| AdviceBits {
                forbidden: bits(&a.forbidden),
                encouraged: bits(&a.encouraged),
                pictograms_shown: a.forbidden.iter().chain(&a.encouraged).any(names_a_tray),
                encouraged_listed: a.encouraged.iter().any(names_a_tray),
                text_shown: !text.is_empty(),
            })
            .collect();
        Ok(Kitchen {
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
        })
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

    fn initial_robot(&self) -> RobotStateId {
        self.tables.robot.initial
    }
}

/// What the robot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Working on the task; the DFA state.
    Task(u32),
    /// The task is done; walking to the plate to deliver. The DFA state (the
    /// accepting one, or where a step after acceptance led): the task's
    /// safety, and so its advice, holds on the way too.
    Delivering(u32),
}

/// What one step did ([`Session::step_fast`]): the parts of its record that
/// need no strings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stepped {
    /// The move the human made.
    pub human_move: HumanMove,
    /// Both reached into the same non-help tray.
    pub collision: bool,
    /// The condition's violation rule fired.
    pub violation: bool,
    /// The session was reset (a violation, with resets on).
    pub reset: bool,
    /// The human delivered a burger.
    pub human_burger: bool,
    /// The robot delivered a burger.
    pub robot_burger: bool,
    /// Whether the advice shown was followed (`None` without advice).
    pub followed: Option<bool>,
    /// Advice was on screen for this step.
    pub shown: bool,
}

/// [`Session::advice_masks`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AdviceMasks {
    /// Human propositions of forbidden cubes (positive literals).
    pub forbidden: u32,
    /// Human propositions of encouraged cubes (positive literals).
    pub encouraged: u32,
    /// The NextMove advice.
    pub next_move: Option<HumanMove>,
}

/// One step's state change, with what the record needs.
struct Transition {
    step: Stepped,
    from: RobotStateId,
    action: u32,
    robot: RobotStateId,
    /// The human's pose after the step (before a reset).
    human: Pose,
    dfa: u32,
    /// Both inventories after the step (before a reset).
    inventories: Inventories,
}

/// An advice entry as bit cubes over the human propositions (bit `i`:
/// `propositions.human[i]`), and what its pictograms and sentence show.
#[derive(Clone, Debug)]
struct AdviceBits {
    forbidden: Vec<(u32, u32)>,
    encouraged: Vec<(u32, u32)>,
    /// Some cube names a tray (LeastLimiting shows it).
    pictograms_shown: bool,
    /// An encouraged tray is named (so following means taking it).
    encouraged_listed: bool,
    /// The sentence is not empty.
    text_shown: bool,
}

/// The advice shown for the coming step.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Advice {
    /// Nothing is shown.
    None,
    /// LeastLimiting: red crosses (do not reach into these trays now) and
    /// green arrows (come and help here), as ingredient names.
    LeastLimiting {
        /// Ingredients whose tray the human must not reach into now.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        forbidden: Vec<String>,
        /// Ingredients whose tray the human is asked to reach into (eventually).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        encouraged: Vec<String>,
    },
    /// NextMove: the move to make now.
    NextMove {
        /// The advised move.
        human_move: HumanMove,
    },
    /// Text: the least-limiting advice as a sentence.
    Text {
        /// As in [`Advice::LeastLimiting`].
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        forbidden: Vec<String>,
        /// As in [`Advice::LeastLimiting`].
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        encouraged: Vec<String>,
        /// What the robot says (generated by [`crate::words`] from the cubes).
        sentence: String,
    },
}

impl Advice {
    /// Whether anything is shown.
    pub fn is_shown(&self) -> bool {
        match self {
            Advice::None => false,
            Advice::LeastLimiting { forbidden, encouraged } => !forbidden.is_empty() || !encouraged.is_empty(),
            Advice::NextMove { .. } => true,
            Advice::Text { sentence, .. } => !sentence.is_empty(),
        }
    }
}

/// The direction of the NextMove arrow pictogram.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arrow {
    /// Up.
    Up,
    /// Down (also every reach into a tray).
    Down,
    /// Left.
    Left,
    /// Right.
    Right,
    /// Wait (or the automatic withdrawal).
    Idle,
}

impl Arrow {
    /// The arrow for an advised move: a reach shows its direction (a tray is
    /// always below the human), waiting and withdrawing the idle symbol.
    pub fn of(m: HumanMove) -> Arrow {
        let d = match m {
            HumanMove::Move(d) | HumanMove::Reach(d) => d,
            HumanMove::Wait | HumanMove::Withdraw => return Arrow::Idle,
        };
        match d {
            layout::Dir::Up => Arrow::Up,
            layout::Dir::Down => Arrow::Down,
            layout::Dir::Left => Arrow::Left,
            layout::Dir::Right => Arrow::Right,
        }
    }
}

/// Running totals of a session.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Counters {
    /// Steps taken.
    pub steps: u32,
    /// Violations (per the condition's rule).
    pub violations: u32,
    /// Collisions (both reached into the same non-help tray).
    pub collisions: u32,
    /// Human burgers delivered.
    pub human_burgers: u32,
    /// Robot burgers delivered.
    pub robot_burgers: u32,
    /// Steps in which advice was shown.
    pub advice_shown: u32,
    /// Steps in which shown advice was followed.
    pub advice_followed: u32,
}

/// The full state of a session (everything the next step depends on).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct State {
    /// Robot decision state.
    pub robot: RobotStateId,
    /// Task or delivery.
    pub phase: Phase,
    /// Where the human is.
    pub human: Pose,
    /// Both inventories.
    pub human_inventory: Inventory,
    /// The robot's inventory.
    pub robot_inventory: Inventory,
    /// The NextMove round's progress: bit 0 the robot delivered, bit 1 the
    /// human made a burger (both: a new round, 0).
    pub progress: u8,
    /// The random generator's state (robot action outcomes).
    pub rng: u64,
    /// A reset happened in the last step (the screen fades).
    pub fading: bool,
    /// Totals.
    pub counters: Counters,
}

impl State {
    /// A 64-bit FNV-1a hash over a fixed little-endian encoding of every field.
    pub fn hash(&self) -> String {
        let c = &self.counters;
        let (phase, q) = match self.phase {
            Phase::Task(q) => (0u32, q),
            Phase::Delivering(q) => (1, q),
        };
        let reach = match self.human.reach {
            None => 0u32,
            Some(Target::Plate) => 1,
            Some(Target::Tray(t)) => 2 + t.0 as u32,
        };
        let words: [u64; 16] = [
            self.robot.0 as u64,
            phase as u64,
            q as u64,
            self.human.pos.x as u64 | (self.human.pos.y as u64) << 8 | (reach as u64) << 16,
            self.human_inventory.0 as u64,
            self.robot_inventory.0 as u64,
            self.progress as u64,
            self.rng,
            self.fading as u64,
            c.steps as u64,
            c.violations as u64,
            c.collisions as u64,
            c.human_burgers as u64,
            c.robot_burgers as u64,
            c.advice_shown as u64,
            c.advice_followed as u64,
        ];
        let mut bytes = [0u8; 128];
        for (i, w) in words.iter().enumerate() {
            bytes[i * 8..i * 8 + 8].copy_from_slice(&w.to_le_bytes());
        }
        format!("{:016x}", fnv1a64(&bytes))
    }
}

/// What the participant must see before the coming step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Steps taken so far.
    pub step: u32,
    /// The robot's pose.
    pub robot: Pose,
    /// The robot's move for the coming step (`idle`, `up`, `interact`, ...).
    pub robot_next: String,
    /// The human's pose.
    pub human: Pose,
    /// The human's ingredients, in tray order.
    pub human_inventory: Vec<String>,
    /// The robot's ingredients, in tray order.
    pub robot_inventory: Vec<String>,
    /// Human burgers delivered.
    pub human_burgers: u32,
    /// Robot burgers delivered.
    pub robot_burgers: u32,
    /// Violations so far.
    pub violations: u32,
    /// Advice for the coming step.
    pub advice: Advice,
    /// The NextMove arrow, when the condition shows one.
    pub arrow: Option<Arrow>,
    /// The marker over the human's plate: the human's inventory is complete.
    pub delivery_marker: bool,
    /// A reset just happened: fade to black.
    pub fading: bool,
    /// The robot is delivering (task done).
    pub delivering: bool,
    /// The human is reaching in; the next step is the automatic withdrawal.
    pub withdrawing: bool,
}

/// One step of the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index, from 0.
    pub index: u32,
    /// Milliseconds since the session started, if the front-end recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_ms: Option<f64>,
    /// The input.
    pub input: HumanInput,
    /// The human's move.
    pub human_move: HumanMove,
    /// The robot's action (name).
    pub robot_move: String,
    /// The human's pose after the step (before any reset).
    pub human: Pose,
    /// The robot's state after the step (before any reset).
    pub robot: RobotStateId,
    /// The robot's pose after the step.
    pub robot_pose: Pose,
    /// Human propositions true in this step.
    pub valuation: Vec<String>,
    /// DFA state after the step (on the way to deliver too; the initial state
    /// once delivered).
    pub dfa: Option<u32>,
    /// The advice that was shown for this step.
    pub advice: Advice,
    /// Whether shown advice was followed (`None` if none was shown).
    pub followed: Option<bool>,
    /// Both reached into the same non-help tray.
    pub collision: bool,
    /// A violation per the condition's rule.
    pub violation: bool,
    /// Positions, inventories and the task were reset.
    pub reset: bool,
    /// The human's inventory after the step.
    pub human_inventory: Vec<String>,
    /// The robot's inventory after the step.
    pub robot_inventory: Vec<String>,
    /// Human burgers so far.
    pub human_burgers: u32,
    /// Robot burgers so far.
    pub robot_burgers: u32,
    /// Hash of the full session state after the step.
    pub state_hash: String,
}

/// The result of a step.
#[derive(Clone, Debug, PartialEq)]
pub enum StepOutcome {
    /// The input does nothing (a key into a wall, or no key while not reaching); no step.
    Ignored,
    /// A step was taken.
    Stepped(Box<StepRecord>),
}

/// A session in progress.
#[derive(Clone, Debug)]
pub struct Session {
    kitchen: Arc<Kitchen>,
    condition: Condition,
    options: Options,
    state: State,
}

/// The kitchen's random generator (splitmix64): advances `state` and returns
/// 64 fresh bits. Every seeded choice in sessions, bots and tools uses it.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Session {
    /// A new session at the start cells.
    pub fn new(kitchen: Arc<Kitchen>, condition: Condition, seed: u64, options: Options) -> Session {
        let state = State {
            robot: kitchen.initial_robot(),
            phase: Phase::Task(kitchen.tables.dfa.initial),
            human: Pose::at(kitchen.layout().human.start),
            human_inventory: Inventory::default(),
            robot_inventory: Inventory::default(),
            progress: 0,
            rng: seed,
            fading: false,
            counters: Counters::default(),
        };
        Session { kitchen, condition, options, state }
    }

    /// A session that continues from `state` (for tests and tools; a real
    /// session starts with [`Session::new`]).
    pub fn with_state(kitchen: Arc<Kitchen>, condition: Condition, options: Options, state: State) -> Session {
        Session { kitchen, condition, options, state }
    }

    /// The kitchen.
    pub fn kitchen(&self) -> &Arc<Kitchen> {
        &self.kitchen
    }

    /// The condition.
    pub fn condition(&self) -> Condition {
        self.condition
    }

    /// The options.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The full state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The robot's action index for the coming step.
    fn robot_action(&self) -> u32 {
        let k = &self.kitchen;
        let s = &self.state;
        match s.phase {
            Phase::Task(q) => {
                let a = k.strategy[s.robot.0 as usize * k.nq + q as usize];
                if a == NONE { 0 } else { a }
            }
            Phase::Delivering(_) => {
                k.tables.delivery.as_ref().expect("checked").action[s.robot.0 as usize].unwrap_or(0)
            }
        }
    }

    fn advice_index(&self, action: u32) -> Option<usize> {
        let k = &self.kitchen;
        let (Phase::Task(q) | Phase::Delivering(q)) = self.state.phase;
        let i = k.advice[(k.action_base[self.state.robot.0 as usize] + action) as usize * k.nq + q as usize];
        (i != NONE).then_some(i as usize)
    }

    fn advice_entry(&self, action: u32) -> Option<&synthesis::tables::AdviceEntry> {
        self.advice_index(action).map(|i| &self.kitchen.tables.advice[i])
    }

    /// The NextMove policy's move in the current joint state.
    fn policy_move(&self) -> Option<HumanMove> {
        let k = &self.kitchen;
        let (keys, moves) = k.policy.as_ref()?;
        let plan = k.tables.next_move.as_ref()?;
        let s = &self.state;
        let (q, delivering) = match s.phase {
            Phase::Task(q) => (q, false),
            Phase::Delivering(q) => (q, true),
        };
        let pose = k.human_poses.iter().position(|&p| p == s.human)? as u32;
        let key = plan.policy.key(s.robot.0, q, delivering, pose, s.human_inventory.0, s.progress);
        keys.binary_search(&key).ok().map(|i| moves[i])
    }

    fn ingredients(&self, cubes: &[NamedCube]) -> Vec<String> {
        let layout = self.kitchen.layout();
        let mut out: Vec<(usize, String)> = Vec::new();
        for c in cubes {
            // A cube with one positive human literal names a tray; others
            // (two trays at once) cannot be made by one person and are not shown.
            if let [p] = c.pos.as_slice() {
                for (i, t) in layout.trays.iter().enumerate() {
                    if layout.human_proposition(Target::Tray(TrayId(i as u8))) == *p && !out.iter().any(|o| o.0 == i) {
                        out.push((i, t.ingredient.clone()));
                    }
                }
            }
        }
        out.sort();
        out.into_iter().map(|o| o.1).collect()
    }

    /// The advice for the coming step as bit masks over the human
    /// propositions (bit `i`: `propositions.human[i]` is a positive literal of
    /// a forbidden, or an encouraged, cube) and the NextMove move, per the
    /// condition: what [`Session::advice`] says, without strings.
    pub fn advice_masks(&self) -> AdviceMasks {
        let mut m = AdviceMasks::default();
        match self.condition {
            Condition::NoAdvice => {}
            Condition::LeastLimiting | Condition::Text => {
                if let Some(i) = self.advice_index(self.robot_action()) {
                    let b = &self.kitchen.advice_bits[i];
                    m.forbidden = b.forbidden.iter().fold(0, |acc, &(_, value)| acc | value);
                    m.encouraged = b.encouraged.iter().fold(0, |acc, &(_, value)| acc | value);
                }
            }
            Condition::NextMove => m.next_move = self.policy_move(),
        }
        m
    }

    /// The advice for the coming step, per the condition.
    pub fn advice(&self) -> Advice {
        match self.condition {
            Condition::NoAdvice => Advice::None,
            Condition::LeastLimiting => match self.advice_entry(self.robot_action()) {
                Some(a) => Advice::LeastLimiting {
                    forbidden: self.ingredients(&a.forbidden),
                    encouraged: self.ingredients(&a.encouraged),
                },
                None => Advice::None,
            },
            Condition::Text => match self.advice_index(self.robot_action()) {
                Some(i) => {
                    let a = &self.kitchen.tables.advice[i];
                    Advice::Text {
                        forbidden: self.ingredients(&a.forbidden),
                        encouraged: self.ingredients(&a.encouraged),
                        sentence: self.kitchen.advice_text[i].clone(),
                    }
                }
                None => Advice::None,
            },
            Condition::NextMove => match self.policy_move() {
                Some(m) => Advice::NextMove { human_move: m },
                None => Advice::None,
            },
        }
    }

    fn names(&self, inv: Inventory) -> Vec<String> {
        let layout = self.kitchen.layout();
        (0..layout.trays.len())
            .filter(|&i| inv.has(TrayId(i as u8)))
            .map(|i| layout.trays[i].ingredient.clone())
            .collect()
    }

    /// What the participant must see now.
    pub fn view(&self) -> View {
        let s = &self.state;
        let k = &self.kitchen;
        let advice = self.advice();
        let arrow = match &advice {
            Advice::NextMove { human_move } => Some(Arrow::of(*human_move)),
            _ => None,
        };
        let action = self.robot_action();
        View {
            step: s.counters.steps,
            robot: k.robot_pose(s.robot),
            robot_next: k.tables.robot.states[s.robot.0 as usize].actions[action as usize].name.clone(),
            human: s.human,
            human_inventory: self.names(s.human_inventory),
            robot_inventory: self.names(s.robot_inventory),
            human_burgers: s.counters.human_burgers,
            robot_burgers: s.counters.robot_burgers,
            violations: s.counters.violations,
            advice,
            arrow,
            delivery_marker: s.human_inventory == k.layout().full_inventory(),
            fading: s.fading,
            delivering: matches!(s.phase, Phase::Delivering(_)),
            withdrawing: s.human.reach.is_some(),
        }
    }

    /// One lockstep step: the robot's decided move and the participant's input.
    pub fn step(&mut self, input: HumanInput) -> StepOutcome {
        self.step_at(input, None)
    }

    /// [`Session::step`] with a timestamp (milliseconds since the start) for the log.
    pub fn step_at(&mut self, input: HumanInput, time_ms: Option<f64>) -> StepOutcome {
        let advice = self.advice();
        let Some(t) = self.transition(input) else { return StepOutcome::Ignored };
        let k = &*self.kitchen;
        let s = &self.state;
        let valuation: Vec<String> = Layout::reach_tray(t.human.reach)
            .and_then(|tr| k.human_prop[tr.0 as usize].map(|i| k.tables.propositions.human[i].clone()))
            .into_iter()
            .collect();
        let robot_move = k.tables.robot.states[t.from.0 as usize].actions[t.action as usize].name.clone();
        let record = StepRecord {
            index: s.counters.steps - 1,
            time_ms,
            input,
            human_move: t.step.human_move,
            robot_move,
            human: t.human,
            robot: t.robot,
            robot_pose: k.robot_pose(t.robot),
            valuation,
            dfa: Some(t.dfa),
            advice,
            followed: t.step.followed,
            collision: t.step.collision,
            violation: t.step.violation,
            reset: t.step.reset,
            human_inventory: self.names(t.inventories.human),
            robot_inventory: self.names(t.inventories.robot),
            human_burgers: s.counters.human_burgers,
            robot_burgers: s.counters.robot_burgers,
            state_hash: s.hash(),
        };
        StepOutcome::Stepped(Box::new(record))
    }

    /// [`Session::step`] without the step record: the same state change and
    /// counters, and what happened, with no string built (simulation and
    /// learning at speed). `None` if the input is not possible (nothing changes).
    pub fn step_fast(&mut self, input: HumanInput) -> Option<Stepped> {
        self.transition(input).map(|t| t.step)
    }

    /// The state change of one step; [`Session::step_at`] and
    /// [`Session::step_fast`] share it.
    fn transition(&mut self, input: HumanInput) -> Option<Transition> {
        let kitchen = Arc::clone(&self.kitchen);
        let k = &*kitchen;
        let layout = k.layout();
        let (pose, human_move) = layout.human_step(self.state.human, input)?;
        let action = self.robot_action();
        let index = self.advice_index(action);
        let entry = index.filter(|_| matches!(self.condition, Condition::LeastLimiting | Condition::Text));
        let safety = index.map(|i| &k.advice_bits[i]);
        let plan_move = if self.condition == Condition::NextMove { self.policy_move() } else { None };
        let s = &mut self.state;
        s.fading = false;
        let from = s.robot;
        // Chance resolves the robot's action.
        let robot_state = &k.tables.robot.states[s.robot.0 as usize];
        let outcomes = &robot_state.actions[action as usize].outcomes;
        let next = if outcomes.len() == 1 {
            outcomes[0].0
        } else {
            let x = (splitmix64(&mut s.rng) >> 11) as f64 / (1u64 << 53) as f64;
            let mut acc = 0.0;
            let mut pick = outcomes[outcomes.len() - 1].0;
            for &(t, p) in outcomes {
                acc += p;
                if x < acc {
                    pick = t;
                    break;
                }
            }
            pick
        };
        let robot_pose = k.robot_pose(next);
        // Trays and plates.
        let inv = Inventories { human: s.human_inventory, robot: s.robot_inventory };
        let ex = layout.exchange(pose.reach, robot_pose.reach, inv);
        let inv = layout.apply(&ex, inv);
        let human_tray = Layout::reach_tray(pose.reach);
        let sigma = human_tray.and_then(|t| k.human_prop[t.0 as usize]).map_or(0u32, |i| 1 << i);
        let human_letter = human_tray.map_or(0, |t| k.human_bit[t.0 as usize]);
        // Advice followed, and violations (the safety advice holds in every condition).
        let forbidden_taken = safety.is_some_and(|b| b.forbidden.iter().any(|&(care, value)| sigma & care == value));
        let (followed, shown) = match (self.condition, entry.map(|i| &k.advice_bits[i])) {
            (Condition::NoAdvice, _) | (Condition::LeastLimiting | Condition::Text, None) => (None, false),
            (Condition::LeastLimiting | Condition::Text, Some(b)) => {
                let encouraged_taken = b.encouraged.iter().any(|&(care, value)| sigma & care == value);
                let shown = if self.condition == Condition::Text { b.text_shown } else { b.pictograms_shown };
                (Some(!forbidden_taken && (!b.encouraged_listed || encouraged_taken)), shown)
            }
            (Condition::NextMove, _) => (plan_move.map(|m| m == human_move), plan_move.is_some()),
        };
        let collision = ex.collision.is_some();
        let violation = match (self.options.violation, self.condition) {
            (ViolationRule::CollisionOnly, _) => collision,
            (ViolationRule::Study, Condition::NextMove) => plan_move.map_or(collision, |m| m != human_move),
            (ViolationRule::Study, _) => forbidden_taken || collision,
        };
        // The task automaton.
        let letter = human_letter | k.robot_letter[next.0 as usize];
        let delivered = matches!(s.phase, Phase::Delivering(_)) && k.delivering[next.0 as usize];
        let mut phase = match s.phase {
            Phase::Task(q) => {
                let q2 = k.tables.dfa.step(q, letter).unwrap_or(q);
                if k.tables.dfa.accepting.contains(&q2) { Phase::Delivering(q2) } else { Phase::Task(q2) }
            }
            Phase::Delivering(_) if k.delivering[next.0 as usize] => Phase::Task(k.tables.dfa.initial),
            Phase::Delivering(q) => Phase::Delivering(k.tables.dfa.step(q, letter).unwrap_or(q)),
        };
        let (Phase::Task(q2) | Phase::Delivering(q2)) = phase;
        // A task that can no longer be won restarts (only without resets).
        if let Phase::Task(q) = phase
            && k.strategy[next.0 as usize * k.nq + q as usize] == NONE
        {
            phase = Phase::Task(k.tables.dfa.initial);
        }
        s.robot = next;
        s.human = pose;
        s.human_inventory = inv.human;
        s.robot_inventory = inv.robot;
        s.phase = phase;
        s.counters.steps += 1;
        s.counters.collisions += u32::from(collision);
        s.counters.violations += u32::from(violation);
        s.counters.human_burgers += u32::from(ex.human_burger);
        s.counters.robot_burgers += u32::from(ex.robot_burger);
        s.counters.advice_shown += u32::from(shown);
        s.counters.advice_followed += u32::from(followed == Some(true));
        // The NextMove round: a robot delivery and a human burger.
        s.progress |= u8::from(delivered) | u8::from(ex.human_burger) << 1;
        if s.progress == 3 {
            s.progress = 0;
        }
        let reset = violation && self.options.reset_on_violation;
        if reset {
            s.robot = k.initial_robot();
            s.human = Pose::at(layout.human.start);
            s.human_inventory = Inventory::default();
            s.robot_inventory = Inventory::default();
            s.phase = Phase::Task(k.tables.dfa.initial);
            s.progress = 0;
            s.fading = true;
        }
        let step = Stepped {
            human_move,
            collision,
            violation,
            reset,
            human_burger: ex.human_burger,
            robot_burger: ex.robot_burger,
            followed,
            shown,
        };
        Some(Transition { step, from, action, robot: next, human: pose, dfa: q2, inventories: inv })
    }
}
