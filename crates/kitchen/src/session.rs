//! A study session: the robot and the participant in lockstep, advice per
//! condition, collisions, violations and resets, and one log record per step.

use std::sync::Arc;

use layout::{HumanId, HumanInput, HumanMove, Inventories, Inventory, Layout, Pose, Target, TrayId};
use tables::NamedCube;

use crate::advice::{Advice, AdviceMasks, Arrow};
use crate::bounded::{self, Bounded};
use crate::condition::{Condition, Options, ViolationRule};
use crate::kitchen::{Kitchen, NONE};
use crate::record::{StepOutcome, StepRecord, View};
use crate::state::{Counters, Phase, State};
use crate::step::RobotStep;

/// What one step did ([`Session::step_fast`]): the parts of its record that
/// need no strings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepSummary {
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
    /// The task could no longer be won and started again (only without
    /// resets: a step the safety advice allows never leads there).
    pub restarted: bool,
}

/// One step's state change, with what the record needs.
struct Transition {
    step: StepSummary,
    robot: RobotStep,
    /// The human's pose after the step (before a reset).
    human: Pose,
    dfa: u32,
    /// Both inventories after the step (before a reset).
    inventories: Inventories,
    /// The NextMove move advised for the step (next-move only).
    plan_move: Option<HumanMove>,
}

/// A session in progress.
#[derive(Clone, Debug)]
pub struct Session {
    kitchen: Arc<Kitchen>,
    condition: Condition,
    options: Options,
    state: State,
}

impl Session {
    /// A new session at the start cells.
    pub fn new(kitchen: Arc<Kitchen>, condition: Condition, seed: u64, options: Options) -> Session {
        let state = State {
            robot: kitchen.initial_robot(),
            phase: kitchen.start_phase(),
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
        self.kitchen.robot_action(self.state.robot, self.state.phase)
    }

    fn advice_index(&self, action: u32) -> Option<usize> {
        let k = &self.kitchen;
        let (Phase::Task(q) | Phase::Delivering(q)) = self.state.phase;
        let i = k.advice[k.slot(self.state.robot, action, q)];
        (i != NONE).then_some(i as usize)
    }

    fn advice_entry(&self, action: u32) -> Option<&tables::AdviceEntry> {
        self.advice_index(action).map(|i| &self.kitchen.tables.advice[i])
    }

    /// The NextMove policy's move in the current joint state.
    fn policy_move(&self) -> Option<HumanMove> {
        let k = &self.kitchen;
        if let Some(b) = &k.bounded {
            return self.bounded_move(b);
        }
        let (keys, moves) = k.policy.as_ref()?;
        let plan = k.tables.next_move.as_ref()?.policy.as_ref()?;
        let s = &self.state;
        let (q, delivering) = match s.phase {
            Phase::Task(q) => (q, false),
            Phase::Delivering(q) => (q, true),
        };
        let pose = k.human_poses.iter().position(|&p| p == s.human)? as u32;
        let key = plan.key(s.robot.0, q, delivering, pose, s.human_inventory.0, s.progress);
        keys.binary_search(&key).ok().map(|i| moves[i])
    }

    /// The bounded planner's move in the current state, from the advice of
    /// the coming step.
    fn bounded_move(&self, b: &Bounded) -> Option<HumanMove> {
        let k = &self.kitchen;
        let pose = k.human_poses.iter().position(|&p| p == self.state.human)?;
        let bits = self.advice_index(self.robot_action()).map(|i| &k.advice_bits[i]);
        b.advise(&bounded::Step {
            from: pose as u32,
            moves: &k.human_moves[pose],
            poses: &k.human_poses,
            dist: &k.human_dist,
            forbidden: bits.map_or(&[][..], |b| &b.forbidden),
            encouraged: bits.map_or(&[][..], |b| &b.encouraged),
            inventory: self.state.human_inventory,
            put_off: &[],
        })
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
            Condition::LeastLimiting | Condition::Text | Condition::Light | Condition::Sound => {
                if let Some(i) = self.advice_index(self.robot_action()) {
                    let b = &self.kitchen.advice_bits[i];
                    m.forbidden = b.forbidden.iter().fold(0, |acc, &(_, value)| acc | value);
                    m.encouraged = b.encouraged.iter().fold(0, |acc, &(_, value)| acc | value);
                    if self.condition == Condition::Sound {
                        // What is heard: only the forbidden trays one key away.
                        let k = &self.kitchen;
                        let near = k.layout().trays_one_key_away(self.state.human);
                        let bits = near.iter().filter_map(|t| k.human_prop[t.0 as usize]).fold(0, |a, i| a | 1 << i);
                        m.forbidden &= bits;
                    }
                }
            }
            Condition::NextMove => m.next_move = self.policy_move(),
        }
        m
    }

    /// The assumption behind the coming step's least-limiting and text
    /// advice: the tables' entry for the robot's state and decided action
    /// at the DFA state, with its safety cubes (`forbidden`) and fairness
    /// cubes (`encouraged`); `None` where the robot assumes nothing of the
    /// human. The same in every condition (what the studio shows as why).
    pub fn assumption(&self) -> Option<&tables::AdviceEntry> {
        self.advice_entry(self.robot_action())
    }

    /// The advice for the coming step, per the condition.
    pub fn advice(&self) -> Advice {
        let c = self.condition;
        if c == Condition::NextMove {
            return self.policy_move().map_or(Advice::None, |m| Advice::NextMove { human_move: m });
        }
        let Some(i) = self.advice_index(self.robot_action()).filter(|_| c.is_least_limiting()) else {
            return Advice::None;
        };
        let a = &self.kitchen.tables.advice[i];
        let (forbidden, encouraged) = (self.ingredients(&a.forbidden), self.ingredients(&a.encouraged));
        match c {
            Condition::Text => {
                let sentence = self.kitchen.advice_text[self.options.language.index()][i].clone();
                Advice::Text { forbidden, encouraged, sentence }
            }
            Condition::Light => Advice::Light { forbidden, encouraged },
            Condition::Sound => {
                crate::signals::sound_of(self.kitchen.layout(), HumanId(0), self.state.human, forbidden, encouraged)
            }
            _ => Advice::LeastLimiting { forbidden, encouraged },
        }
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
            robot_next: k.action_name(s.robot, action),
            human: s.human,
            human_inventory: self.kitchen.names(s.human_inventory),
            robot_inventory: self.kitchen.names(s.robot_inventory),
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
        // The next move is planned once, by the transition (the bounded
        // planner's is not a lookup); every other condition's advice here.
        let other = (self.condition != Condition::NextMove).then(|| self.advice());
        let Some(t) = self.transition(input) else { return StepOutcome::Ignored };
        let planned = t.plan_move.map_or(Advice::None, |m| Advice::NextMove { human_move: m });
        let advice = other.unwrap_or(planned);
        let k = &*self.kitchen;
        let s = &self.state;
        let valuation: Vec<String> = Layout::reach_tray(t.human.reach)
            .and_then(|tr| k.human_prop[tr.0 as usize].map(|i| k.tables.propositions.human[i].clone()))
            .into_iter()
            .collect();
        let record = StepRecord {
            index: s.counters.steps - 1,
            time_ms,
            input,
            human_move: t.step.human_move,
            robot_move: k.action_name(t.robot.from, t.robot.action),
            human: t.human,
            robot: t.robot.next,
            robot_pose: t.robot.pose,
            valuation,
            dfa: Some(t.dfa),
            advice,
            followed: t.step.followed,
            collision: t.step.collision,
            violation: t.step.violation,
            reset: t.step.reset,
            human_inventory: self.kitchen.names(t.inventories.human),
            robot_inventory: self.kitchen.names(t.inventories.robot),
            human_burgers: s.counters.human_burgers,
            robot_burgers: s.counters.robot_burgers,
            state_hash: s.hash(),
        };
        StepOutcome::Stepped(Box::new(record))
    }

    /// [`Session::step`] without the step record: the same state change and
    /// counters, and what happened, with no string built (simulation and
    /// learning at speed). `None` if the input is not possible (nothing changes).
    pub fn step_fast(&mut self, input: HumanInput) -> Option<StepSummary> {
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
        let entry = index.filter(|_| self.condition.is_least_limiting());
        // What is heard depends on where the human stands, not on the
        // entry alone (and is only worked out when it is heard at all).
        let heard = self.condition == Condition::Sound && self.advice().is_shown();
        let safety = index.map(|i| &k.advice_bits[i]);
        let plan_move = if self.condition == Condition::NextMove { self.policy_move() } else { None };
        let s = &mut self.state;
        s.fading = false;
        // Chance resolves the robot's action.
        let robot = k.robot_step(s.robot, s.phase, &mut s.rng);
        // Trays and plates.
        let inv = Inventories { human: s.human_inventory, robot: s.robot_inventory };
        let ex = layout.exchange(pose.reach, robot.pose.reach, inv);
        let inv = layout.apply(&ex, inv);
        let human_tray = Layout::reach_tray(pose.reach);
        let sigma = human_tray.and_then(|t| k.human_prop[t.0 as usize]).map_or(0u32, |i| 1 << i);
        let human_letter = human_tray.map_or(0, |t| k.human_bit[t.0 as usize]);
        // Advice followed, and violations (the safety advice holds in every condition).
        let forbidden_taken = safety.is_some_and(|b| b.forbidden.iter().any(|&(care, value)| sigma & care == value));
        let (followed, shown) = match (self.condition, entry.map(|i| &k.advice_bits[i])) {
            (Condition::NextMove, _) => (plan_move.map(|m| m == human_move), plan_move.is_some()),
            (_, None) => (None, false),
            (c, Some(b)) => {
                let encouraged_taken = b.encouraged.iter().any(|&(care, value)| sigma & care == value);
                let shown = match c {
                    Condition::Text => b.text_shown,
                    Condition::Sound => heard,
                    _ => b.pictograms_shown,
                };
                (Some(!forbidden_taken && (!b.encouraged_listed || encouraged_taken)), shown)
            }
        };
        let collision = ex.collision.is_some();
        let violation = match (self.options.violation, self.condition) {
            (ViolationRule::CollisionOnly, _) => collision,
            (ViolationRule::Study, Condition::NextMove) => plan_move.map_or(collision, |m| m != human_move),
            (ViolationRule::Study, _) => forbidden_taken || collision,
        };
        // The task automaton.
        let advance = k.advance(s.phase, robot.next, human_letter | k.robot_letter[robot.next.0 as usize]);
        s.robot = robot.next;
        s.human = pose;
        s.human_inventory = inv.human;
        s.robot_inventory = inv.robot;
        s.phase = advance.phase;
        s.counters.steps += 1;
        s.counters.collisions += u32::from(collision);
        s.counters.violations += u32::from(violation);
        s.counters.human_burgers += u32::from(ex.human_burger);
        s.counters.robot_burgers += u32::from(ex.robot_burger);
        s.counters.advice_shown += u32::from(shown);
        s.counters.advice_followed += u32::from(followed == Some(true));
        // The NextMove round: a robot delivery and a human burger.
        s.progress |= u8::from(advance.delivered) | u8::from(ex.human_burger) << 1;
        if s.progress == 3 {
            s.progress = 0;
        }
        let reset = violation && self.options.reset_on_violation;
        if reset {
            s.robot = k.initial_robot();
            s.human = Pose::at(layout.human.start);
            s.human_inventory = Inventory::default();
            s.robot_inventory = Inventory::default();
            s.phase = k.start_phase();
            s.progress = 0;
            s.fading = true;
        }
        let step = StepSummary {
            human_move,
            collision,
            violation,
            reset,
            human_burger: ex.human_burger,
            robot_burger: ex.robot_burger,
            followed,
            shown,
            restarted: advance.restarted,
        };
        Some(Transition { step, robot, human: pose, dfa: advance.dfa, inventories: inv, plan_move })
    }
}
