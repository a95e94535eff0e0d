//! A session with several humans and one robot: every human and the robot
//! step in lockstep (a step happens when every human has an input), each
//! human is shown its own part of the split advice, and collisions,
//! violations, burgers and advice followed are counted per human; a
//! violation resets everyone, as in the study.

use std::sync::Arc;

use layout::{HumanId, HumanInput, HumanMove, Inventory, Layout, Pose, Target, TrayId};

use super::index::{Crowd, CrowdOptions, Duty};
use super::next::next_moves;
use super::plan::{Plan, plan_of};
use super::record::{CrowdRecord, CrowdState, CrowdView, HumanCounters};
use crate::advice::Advice;
use crate::condition::{Condition, ViolationRule};
use crate::kitchen::NONE;
use crate::state::Phase;
use crate::step::RobotStep;

/// The result of a step with several humans.
#[derive(Clone, Debug, PartialEq)]
pub enum CrowdOutcome {
    /// The step happened.
    Stepped(Box<CrowdRecord>),
    /// Some human's input does nothing now: no step (nothing changed).
    Ignored,
}

/// Why a session with several humans cannot start.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CrowdError {
    /// The condition needs advice the tables do not hold (a next-move
    /// condition without a bounded NextMove plan).
    #[error("{0}")]
    NoAdvice(String),
    /// The options do not fit the tables.
    #[error("{0}")]
    Options(String),
}

/// A session with several humans in progress.
#[derive(Clone, Debug)]
pub struct CrowdSession {
    crowd: Arc<Crowd>,
    condition: Condition,
    options: CrowdOptions,
    state: CrowdState,
}

impl CrowdSession {
    /// A new session at the start cells.
    pub fn new(
        crowd: Arc<Crowd>,
        condition: Condition,
        seed: u64,
        options: CrowdOptions,
    ) -> Result<CrowdSession, CrowdError> {
        crowd.kitchen.supports(condition).map_err(|e| CrowdError::NoAdvice(e.to_string()))?;
        if condition == Condition::NextMove && crowd.bounded.is_empty() {
            return Err(CrowdError::NoAdvice(format!(
                "scenario `{}`: its exact NextMove policy is for a one-human session; \
                 a session with several humans needs the bounded planner's plan",
                crowd.kitchen.tables().scenario.id
            )));
        }
        crowd.check_options(&options).map_err(CrowdError::Options)?;
        let k = crowd.kitchen();
        let layout = k.layout();
        let state = CrowdState {
            robot: k.initial_robot(),
            phase: k.start_phase(),
            humans: layout.humans().map(|i| Pose::at(layout.human_side(i).start)).collect(),
            inventories: vec![Inventory::default(); layout.num_humans()],
            robot_inventory: Inventory::default(),
            rng: seed,
            fading: false,
            steps: 0,
            robot_burgers: 0,
            counters: vec![HumanCounters::default(); layout.num_humans()],
            resets: 0,
        };
        Ok(CrowdSession { crowd, condition, options, state })
    }

    /// A session that continues from `state` (one of a session of the same
    /// crowd, for example another condition's): what oracles and
    /// what-if tools start from.
    pub fn with_state(
        crowd: Arc<Crowd>,
        condition: Condition,
        options: CrowdOptions,
        state: CrowdState,
    ) -> Result<CrowdSession, CrowdError> {
        let mut s = CrowdSession::new(crowd, condition, state.rng, options)?;
        let k = s.crowd.humans.len();
        if state.humans.len() != k || state.inventories.len() != k || state.counters.len() != k {
            return Err(CrowdError::Options(format!(
                "the state is of {} humans, the crowd of {k}",
                state.humans.len()
            )));
        }
        s.state = state;
        Ok(s)
    }

    /// The index.
    pub fn crowd(&self) -> &Arc<Crowd> {
        &self.crowd
    }

    /// The condition.
    pub fn condition(&self) -> Condition {
        self.condition
    }

    /// The options.
    pub fn options(&self) -> &CrowdOptions {
        &self.options
    }

    /// The full state.
    pub fn state(&self) -> &CrowdState {
        &self.state
    }

    fn robot_action(&self) -> u32 {
        self.crowd.kitchen.robot_action(self.state.robot, self.state.phase)
    }

    /// Who is asked to help: the options' rule, but one helper (the
    /// nearest) when each human is told its next move.
    fn duty(&self) -> Duty {
        if self.condition == Condition::NextMove { Duty::Nearest } else { self.options.duty }
    }

    /// The advice of the coming step.
    pub(crate) fn plan(&self) -> Plan<'_> {
        plan_of(&self.crowd, &self.state, &self.options, self.duty())
    }

    /// Per human, its next move in `plan` (none but in the next-move condition).
    fn next(&self, plan: &Plan<'_>) -> Vec<Option<HumanMove>> {
        if self.condition == Condition::NextMove {
            next_moves(&self.crowd, &self.state, plan)
        } else {
            vec![None; self.crowd.humans.len()]
        }
    }

    fn advice_for(&self, plan: &Plan<'_>, h: usize, next: Option<HumanMove>) -> Advice {
        let c = &*self.crowd;
        if self.condition == Condition::NextMove {
            return next.map_or(Advice::None, |m| Advice::NextMove { human_move: m });
        }
        let Some(_) = plan.entry else { return Advice::None };
        let layout = c.kitchen.layout();
        let names = |trays: &mut dyn Iterator<Item = TrayId>| -> Vec<String> {
            let mut ts: Vec<TrayId> = trays.collect();
            ts.sort();
            ts.dedup();
            ts.into_iter().map(|t| layout.trays[t.0 as usize].ingredient.clone()).collect()
        };
        let forbidden = names(&mut c.covers[plan.forbidden[h] as usize].trays.iter().copied());
        let encouraged = names(&mut plan.asked[h].iter().flat_map(|p| p.trays.iter().copied()));
        match self.condition {
            Condition::NoAdvice | Condition::NextMove => Advice::None,
            Condition::LeastLimiting => Advice::LeastLimiting { forbidden, encouraged },
            Condition::Light => Advice::Light { forbidden, encouraged },
            Condition::Sound => {
                crate::signals::sound_of(layout, HumanId(h as u32), self.state.humans[h], forbidden, encouraged)
            }
            Condition::Text => {
                let sentence = c.sentence(h, plan.forbidden[h], &plan.asked[h], self.options.base.language);
                Advice::Text { forbidden, encouraged, sentence }
            }
        }
    }

    /// What the players must see now.
    pub fn view(&self) -> CrowdView {
        let s = &self.state;
        let k = &*self.crowd.kitchen;
        let full = k.layout().full_inventory();
        let action = self.robot_action();
        CrowdView {
            step: s.steps,
            robot: k.robot_pose(s.robot),
            robot_next: k.action_name(s.robot, action),
            humans: s.humans.clone(),
            human_inventories: s.inventories.iter().map(|&i| k.names(i)).collect(),
            robot_inventory: k.names(s.robot_inventory),
            human_burgers: s.counters.iter().map(|c| c.burgers).collect(),
            robot_burgers: s.robot_burgers,
            violations: s.counters.iter().map(|c| c.violations).collect(),
            advice: self.advice(),
            delivery_markers: s.inventories.iter().map(|&i| i == full).collect(),
            fading: s.fading,
            delivering: matches!(s.phase, Phase::Delivering(_)),
            withdrawing: s.humans.iter().map(|p| p.reach.is_some()).collect(),
        }
    }

    /// Why each human's least-limiting and text advice is what it is (what
    /// the studio shows): the joint assumption's entry at the robot's state,
    /// decided action and DFA state, the split order the step uses, and each
    /// human's own part of it (its safety cubes, and the fairness cubes it
    /// is asked to meet). `None` where the robot assumes nothing of the humans.
    pub fn assumption(&self) -> Option<CrowdWhy<'_>> {
        let k = &*self.crowd.kitchen;
        let (Phase::Task(q) | Phase::Delivering(q)) = self.state.phase;
        let i = k.advice[k.slot(self.state.robot, self.robot_action(), q)];
        let joint = (i != crate::kitchen::NONE).then(|| &k.tables.advice[i as usize])?;
        let plan = self.plan();
        let named = |i: u32| self.crowd.covers.get(i as usize).map_or(&[][..], |c| &c.named[..]);
        Some(CrowdWhy {
            joint,
            order: plan.order,
            forbidden: plan.forbidden.iter().map(|&i| named(i).to_vec()).collect(),
            asked: plan
                .asked
                .iter()
                .map(|parts| parts.iter().flat_map(|p| p.named.iter().cloned()).collect())
                .collect(),
        })
    }

    /// The advice each human sees for the coming step.
    pub fn advice(&self) -> Vec<Advice> {
        let plan = self.plan();
        let next = self.next(&plan);
        (0..self.crowd.humans.len()).map(|h| self.advice_for(&plan, h, next[h])).collect()
    }

    /// Whether `inputs` would make a joint valuation the joint assumption
    /// forbids (whatever the robot's outcome, which the assumption does not
    /// depend on); if so, the human to hold back: of those whose reach the
    /// broken cube mentions, the last one in the turn order starting at `first`.
    pub fn joint_conflict(&self, inputs: &[HumanInput], first: usize) -> Option<usize> {
        let c = &*self.crowd;
        let kitchen = &*c.kitchen;
        let k = c.humans.len();
        let action = self.robot_action();
        let (Phase::Task(q) | Phase::Delivering(q)) = self.state.phase;
        let joint = kitchen.advice[kitchen.slot(self.state.robot, action, q)];
        if joint == NONE || inputs.len() != k {
            return None;
        }
        let stepped = kitchen.layout().humans_step(&self.state.humans, inputs);
        let sigma: Vec<u32> = stepped
            .iter()
            .enumerate()
            .map(|(h, s)| {
                s.and_then(|s| Layout::reach_tray(s.pose.reach)).map_or(0, |t| c.humans[h].prop[t.0 as usize])
            })
            .collect();
        let all = sigma.iter().fold(0, |a, b| a | b);
        let broken =
            kitchen.advice_bits[joint as usize].forbidden.iter().find(|&&(care, value)| all & care == value)?;
        (0..k).map(|j| (first + k - 1 - j) % k).find(|&h| sigma[h] & broken.0 != 0)
    }

    /// One lockstep step: the robot's decided move and every human's input.
    pub fn step(&mut self, inputs: &[HumanInput]) -> CrowdOutcome {
        self.step_at(inputs, None)
    }

    /// [`CrowdSession::step`] with a timestamp (milliseconds since the start) for the log.
    pub fn step_at(&mut self, inputs: &[HumanInput], time_ms: Option<f64>) -> CrowdOutcome {
        match self.transition(inputs, true) {
            Some(t) => CrowdOutcome::Stepped(Box::new(self.record(inputs, t, time_ms))),
            None => CrowdOutcome::Ignored,
        }
    }

    /// [`CrowdSession::step`] without the step record: the same state
    /// change and counters, no string built (simulation at speed). Whether
    /// the step happened.
    pub fn step_quiet(&mut self, inputs: &[HumanInput]) -> bool {
        self.transition(inputs, false).is_some()
    }

    /// Whether each human sees advice in `plan` (as [`Advice::is_shown`]
    /// of `advice`, which is built only when a record is).
    fn seen(&self, plan: &Plan<'_>, advice: &[Advice], next: &[Option<HumanMove>]) -> Vec<bool> {
        let c = &*self.crowd;
        (0..c.humans.len())
            .map(|h| match (advice.get(h), self.condition) {
                (Some(a), _) => a.is_shown(),
                (None, Condition::NextMove) => next[h].is_some(),
                (None, Condition::Sound) => self.advice_for(plan, h, None).is_shown(),
                (None, Condition::LeastLimiting | Condition::Light) => {
                    plan.entry.is_some()
                        && (!c.covers[plan.forbidden[h] as usize].trays.is_empty()
                            || plan.asked[h].iter().any(|p| !p.trays.is_empty()))
                }
                (None, Condition::Text) => {
                    // Shown when its sentence is not empty (in any language alike: English decides).
                    plan.entry.is_some()
                        && !c.sentence(h, plan.forbidden[h], &plan.asked[h], crate::words::Language::English).is_empty()
                }
                (None, _) => false,
            })
            .collect()
    }

    /// Per human, whether it followed its advice, collided and violated
    /// the condition's rule, given what each reached into (`sigma`, its own
    /// propositions' bits), the joint assumption's cubes it broke, and (in
    /// the next-move condition) its advised and its own move (the one it
    /// chose, blocked or not).
    fn judge(&self, plan: &Plan<'_>, sigma: &[u32], joint_broken: &[(u32, u32)], moves: Moves) -> Judged {
        let Moves { next, own, collisions } = moves;
        let c = &*self.crowd;
        let k = c.humans.len();
        let mut followed = vec![None; k];
        let mut violations = vec![false; k];
        for h in 0..k {
            let own_mask: u32 = c.humans[h].prop.iter().fold(0, |a, b| a | b);
            let forbidden_taken = c.covers[plan.forbidden[h] as usize].matches(sigma[h]);
            let involved = joint_broken.iter().any(|&(care, _)| care & own_mask != 0);
            if plan.entry.is_some() && self.condition.is_least_limiting() {
                let listed = plan.asked[h].iter().any(|p| !p.trays.is_empty());
                let taken = plan.asked[h].iter().any(|p| p.matches(sigma[h]));
                followed[h] = Some(!forbidden_taken && (!listed || taken));
            }
            if self.condition == Condition::NextMove {
                followed[h] = next[h].map(|m| m == own[h]);
            }
            violations[h] = match (self.options.base.violation, self.condition) {
                (ViolationRule::CollisionOnly, _) => collisions[h],
                (ViolationRule::Study, c) if c.is_least_limiting() => collisions[h] || forbidden_taken,
                (ViolationRule::Study, Condition::NextMove) => {
                    collisions[h] || next[h].map_or(involved, |m| m != own[h])
                }
                (ViolationRule::Study, _) => collisions[h] || involved,
            };
        }
        Judged { followed, collisions, violations }
    }

    /// The state change of one step, with the advice of the step built if
    /// `record` (for [`CrowdSession::record`]). `None` if some input is not
    /// possible now (nothing changes).
    fn transition(&mut self, inputs: &[HumanInput], record: bool) -> Option<CrowdTransition> {
        let crowd = Arc::clone(&self.crowd);
        let c = &*crowd;
        let kitchen = &*c.kitchen;
        let layout = kitchen.layout();
        let k = c.humans.len();
        if inputs.len() != k {
            return None;
        }
        let stepped: Vec<layout::Stepped> =
            layout.humans_step(&self.state.humans, inputs).into_iter().collect::<Option<_>>()?;
        let plan = plan_of(c, &self.state, &self.options, self.duty());
        let next = self.next(&plan);
        let advice: Vec<Advice> =
            if record { (0..k).map(|h| self.advice_for(&plan, h, next[h])).collect() } else { Vec::new() };
        let seen = self.seen(&plan, &advice, &next);
        let (Phase::Task(q0) | Phase::Delivering(q0)) = self.state.phase;
        let joint = kitchen.advice[kitchen.slot(self.state.robot, self.robot_action(), q0)];
        let s = &mut self.state;
        s.fading = false;
        let robot = kitchen.robot_step(s.robot, s.phase, &mut s.rng);
        let poses: Vec<Pose> = stepped.iter().map(|x| x.pose).collect();
        let reaches: Vec<Option<Target>> = poses.iter().map(|p| p.reach).collect();
        let ex = layout.humans_exchange(&reaches, robot.pose.reach, &s.inventories, s.robot_inventory);
        let (invs, robot_inv) = layout.humans_apply(&ex, &s.inventories, s.robot_inventory);
        // Each human's propositions and letter bits.
        let trays: Vec<Option<TrayId>> = reaches.iter().map(|&r| Layout::reach_tray(r)).collect();
        let sigma: Vec<u32> =
            trays.iter().enumerate().map(|(h, t)| t.map_or(0, |t| c.humans[h].prop[t.0 as usize])).collect();
        let joint_sigma = sigma.iter().fold(0, |a, b| a | b);
        let mut letter = kitchen.robot_letter[robot.next.0 as usize];
        for (h, t) in trays.iter().enumerate() {
            letter |= t.map_or(0, |t| c.humans[h].letter[t.0 as usize]);
        }
        // The joint assumption broken, and by whom.
        let joint_broken: Vec<(u32, u32)> = if joint == NONE {
            Vec::new()
        } else {
            let cubes = &kitchen.advice_bits[joint as usize].forbidden;
            cubes.iter().copied().filter(|&(care, value)| joint_sigma & care == value).collect()
        };
        let own = stepped.iter().map(|x| x.blocked.map_or(x.human_move, HumanMove::Move)).collect();
        let collisions = ex.collision.iter().map(Option::is_some).collect();
        let judged = self.judge(&plan, &sigma, &joint_broken, Moves { next, own, collisions });
        let advance = kitchen.advance(self.state.phase, robot.next, letter);
        let s = &mut self.state;
        s.robot = robot.next;
        s.humans.clone_from(&poses);
        s.inventories.clone_from(&invs);
        s.robot_inventory = robot_inv;
        s.phase = advance.phase;
        s.steps += 1;
        s.robot_burgers += u32::from(ex.robot_burger);
        for h in 0..k {
            let cn = &mut s.counters[h];
            cn.violations += u32::from(judged.violations[h]);
            cn.collisions += u32::from(judged.collisions[h]);
            cn.burgers += u32::from(ex.burger[h]);
            cn.advice_shown += u32::from(seen[h] && judged.followed[h].is_some());
            cn.advice_followed += u32::from(judged.followed[h] == Some(true));
            cn.blocked += u32::from(stepped[h].blocked.is_some());
        }
        let reset = judged.violations.iter().any(|&v| v) && self.options.base.reset_on_violation;
        s.resets += u32::from(reset);
        if reset {
            s.robot = kitchen.initial_robot();
            s.humans = layout.humans().map(|i: HumanId| Pose::at(layout.human_side(i).start)).collect();
            s.inventories = vec![Inventory::default(); k];
            s.robot_inventory = Inventory::default();
            s.phase = kitchen.start_phase();
            s.fading = true;
        }
        let order = plan.order;
        Some(CrowdTransition {
            robot,
            stepped,
            order,
            advice,
            judged,
            joint_sigma,
            invs,
            robot_inv,
            dfa: advance.dfa,
            reset,
        })
    }

    /// The record of step `t`, taken with `inputs` (the state is the one after it).
    fn record(&self, inputs: &[HumanInput], t: CrowdTransition, time_ms: Option<f64>) -> CrowdRecord {
        let kitchen = &*self.crowd.kitchen;
        let props = &kitchen.tables().propositions.human;
        let valuation: Vec<String> =
            props.iter().enumerate().filter(|(b, _)| t.joint_sigma >> b & 1 == 1).map(|(_, p)| p.clone()).collect();
        let s = &self.state;
        CrowdRecord {
            index: s.steps - 1,
            time_ms,
            inputs: inputs.to_vec(),
            human_moves: t.stepped.iter().map(|x| x.human_move).collect(),
            blocked: t.stepped.iter().map(|x| x.blocked).collect(),
            robot_move: kitchen.action_name(t.robot.from, t.robot.action),
            humans: t.stepped.iter().map(|x| x.pose).collect(),
            robot: t.robot.next,
            robot_pose: t.robot.pose,
            valuation,
            dfa: Some(t.dfa),
            order: t.order,
            advice: t.advice,
            followed: t.judged.followed,
            collisions: t.judged.collisions,
            violations: t.judged.violations,
            reset: t.reset,
            human_inventories: t.invs.iter().map(|&i| kitchen.names(i)).collect(),
            robot_inventory: kitchen.names(t.robot_inv),
            human_burgers: s.counters.iter().map(|c| c.burgers).collect(),
            robot_burgers: s.robot_burgers,
            state_hash: s.hash(),
            seats: Vec::new(),
        }
    }
}

/// Per human: its advised move (next-move condition), its own move and
/// whether it collided with the robot.
struct Moves {
    next: Vec<Option<HumanMove>>,
    own: Vec<HumanMove>,
    collisions: Vec<bool>,
}

/// Per human: what one step's judgement found.
struct Judged {
    followed: Vec<Option<bool>>,
    collisions: Vec<bool>,
    violations: Vec<bool>,
}

/// One step's state change, with what its record needs.
struct CrowdTransition {
    robot: RobotStep,
    stepped: Vec<layout::Stepped>,
    order: Option<u32>,
    /// The advice shown for the step (empty when no record is made).
    advice: Vec<Advice>,
    judged: Judged,
    /// Every human's propositions of the step, as bits.
    joint_sigma: u32,
    /// The inventories after the step (before a reset).
    invs: Vec<Inventory>,
    robot_inv: Inventory,
    dfa: u32,
    reset: bool,
}

/// Why a step's advice is what it is with several humans ([`CrowdSession::assumption`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdWhy<'a> {
    /// The joint assumption's entry (robot state, action, DFA state, its cubes over every human's propositions).
    pub joint: &'a tables::AdviceEntry,
    /// The split order used (`None`: the split is the same in every order).
    pub order: Option<u32>,
    /// Per human: the safety cubes of its part (what it must not do).
    pub forbidden: Vec<Vec<tables::NamedCube>>,
    /// Per human: the fairness cubes it is asked to meet.
    pub asked: Vec<Vec<tables::NamedCube>>,
}
