//! `CrowdCore`: the stepping core of the PettingZoo environment (one agent
//! per human of a kitchen for several humans; flat integer observations per
//! agent, the session's log kept so an episode can be replayed).

use std::sync::Arc;

use kitchen::crowd::{Crowd, CrowdLog, CrowdOptions, CrowdOutcome, CrowdRecord, CrowdSession};
use kitchen::{Advice, Condition, LogEnd, Options};
use layout::HumanInput;
use numpy::{PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{condition_of, duty_of, priority_of};
use crate::env::{ACTIONS, move_code, reach_code};
use crate::tables::PyTables;

/// The observation row length of one human of `crowd`.
pub(crate) fn width_of(crowd: &Crowd) -> usize {
    6 + 3 * (crowd.num_humans() - 1) + 4 * crowd.kitchen().layout().trays.len() + 1
}

/// Every human's observation row of `session` ([`CrowdCore`]'s layout), one after another into `out`.
pub(crate) fn observe_all(crowd: &Crowd, session: &CrowdSession, out: &mut [i64]) {
    let k = crowd.num_humans();
    let w = width_of(crowd);
    let kitchen = crowd.kitchen();
    let layout = kitchen.layout();
    let trays = layout.trays.len();
    let st = session.state();
    let rp = kitchen.robot_pose(st.robot);
    let advice = session.advice();
    let tray_of = |name: &str| layout.trays.iter().position(|t| t.ingredient == name);
    for h in 0..k {
        let o = &mut out[h * w..(h + 1) * w];
        let me = st.humans[h];
        o[..6].copy_from_slice(&[
            me.pos.x as i64,
            me.pos.y as i64,
            reach_code(me.reach),
            rp.pos.x as i64,
            rp.pos.y as i64,
            reach_code(rp.reach),
        ]);
        let mut at = 6;
        for (j, other) in st.humans.iter().enumerate() {
            if j != h {
                o[at..at + 3].copy_from_slice(&[other.pos.x as i64, other.pos.y as i64, reach_code(other.reach)]);
                at += 3;
            }
        }
        for t in 0..trays {
            o[at + t] = i64::from(st.inventories[h].0 >> t & 1);
            o[at + trays + t] = i64::from(st.robot_inventory.0 >> t & 1);
            o[at + 2 * trays + t] = 0;
            o[at + 3 * trays + t] = 0;
        }
        let mut advised = 5;
        match &advice[h] {
            // Under sound, what is heard: the warned and the called trays.
            Advice::LeastLimiting { forbidden, encouraged }
            | Advice::Text { forbidden, encouraged, .. }
            | Advice::Light { forbidden, encouraged }
            | Advice::Sound { warn: forbidden, call: encouraged } => {
                for (names, off) in [(forbidden, 2 * trays), (encouraged, 3 * trays)] {
                    for t in names.iter().filter_map(|n| tray_of(n)) {
                        o[at + off + t] = 1;
                    }
                }
            }
            Advice::NextMove { human_move } => advised = move_code(Some(*human_move)),
            Advice::None => {}
        }
        o[at + 4 * trays] = advised;
    }
}

/// One lockstep step of `session` with `inputs` as an agent chose them: a
/// human reaching into something withdraws, whatever its input; a move
/// that is not possible is a wait (each such human in turn, last first).
/// The step's record, or `None` when not even waiting is possible.
pub(crate) fn step_inputs(session: &mut CrowdSession, mut inputs: Vec<HumanInput>) -> Option<CrowdRecord> {
    let k = inputs.len();
    for (h, input) in inputs.iter_mut().enumerate() {
        if session.state().humans[h].reach.is_some() {
            *input = HumanInput::None;
        }
    }
    for _ in 0..=k {
        match session.step(&inputs) {
            CrowdOutcome::Stepped(r) => return Some(*r),
            CrowdOutcome::Ignored => {
                let st = session.state();
                let h = (0..k).rev().find(|&h| inputs[h] != HumanInput::Wait && st.humans[h].reach.is_none())?;
                inputs[h] = HumanInput::Wait;
            }
        }
    }
    None
}

/// The PettingZoo environment's core: one session of a kitchen for `k`
/// humans, stepped in lockstep with one action per human.
///
/// Observation layout (int64), per agent `h`: its own x, y, reach; the
/// robot's x, y, reach (reach: 0 none, 1 plate, 2 + t tray t); every other
/// human's x, y, reach (in human order, `h` left out); its inventory (one
/// flag per tray); the robot's inventory; the advice it is shown: forbidden
/// and encouraged trays (one flag each), the advised move (0 up, 1 down, 2
/// left, 3 right, 4 wait, 5 none).
#[pyclass(module = "adviser._adviser", name = "CrowdCore")]
pub(crate) struct CrowdCore {
    crowd: Arc<Crowd>,
    condition: Condition,
    options: CrowdOptions,
    session: CrowdSession,
    log: CrowdLog,
    max_steps: u32,
    penalty: f64,
}

impl CrowdCore {
    fn humans(&self) -> usize {
        self.crowd.num_humans()
    }

    fn width(&self) -> usize {
        width_of(&self.crowd)
    }

    fn observe(&self, out: &mut [i64]) {
        observe_all(&self.crowd, &self.session, out);
    }

    fn fresh(&self, seed: u64, session_id: &str, ids: &[String]) -> PyResult<(CrowdSession, CrowdLog)> {
        let session = CrowdSession::new(Arc::clone(&self.crowd), self.condition, seed, self.options)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let log = CrowdLog::new(&session, seed, session_id, ids);
        Ok((session, log))
    }

    fn obs_slice<'a>(&self, obs: &'a mut PyReadwriteArray2<'_, i64>) -> PyResult<&'a mut [i64]> {
        let (k, w) = (self.humans(), self.width());
        let out = obs.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if out.len() != k * w {
            return Err(PyValueError::new_err(format!("obs has {} entries, expected {k} x {w}", out.len())));
        }
        Ok(out)
    }
}

#[pymethods]
impl CrowdCore {
    /// A session of `tables` (a kitchen for several humans) under
    /// `condition`, each episode `max_steps` long; a violation costs
    /// `violation_penalty`; `priority` and `duty` as in `CrowdSession`.
    #[new]
    #[pyo3(signature = (tables, condition, max_steps, violation_penalty, *, priority="nearest", duty=None, reset_on_violation=true))]
    fn new(
        tables: &PyTables,
        condition: &str,
        max_steps: u32,
        violation_penalty: f64,
        priority: &str,
        duty: Option<&str>,
        reset_on_violation: bool,
    ) -> PyResult<CrowdCore> {
        if max_steps == 0 {
            return Err(PyValueError::new_err("max_steps must be positive"));
        }
        let crowd = tables.crowd()?;
        let cond = condition_of(condition)?;
        let Some(priority) = priority_of(priority)? else {
            return Err(PyValueError::new_err("priority `central` is a simulation baseline, not a session's"));
        };
        let options = CrowdOptions {
            base: Options { reset_on_violation, ..Options::default() },
            priority,
            duty: duty_of(duty, cond)?,
        };
        crowd.check_options(&options).map_err(PyValueError::new_err)?;
        let session = CrowdSession::new(Arc::clone(&crowd), cond, 0, options)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let ids: Vec<String> = (1..=crowd.num_humans()).map(|h| format!("human-{h}")).collect();
        let log = CrowdLog::new(&session, 0, "pettingzoo", &ids);
        Ok(CrowdCore { crowd, condition: cond, options, session, log, max_steps, penalty: violation_penalty })
    }

    /// Number of humans (agents).
    #[getter]
    fn humans_count(&self) -> usize {
        self.humans()
    }

    /// Length of one agent's observation vector.
    #[getter]
    fn observation_width(&self) -> usize {
        self.width()
    }

    /// (grid width, grid height, trays, humans).
    #[getter]
    fn dims(&self) -> (u32, u32, usize, usize) {
        let l = self.crowd.kitchen().layout();
        (l.width as u32, l.height as u32, l.trays.len(), self.humans())
    }

    /// Steps taken in this episode.
    #[getter]
    fn steps(&self) -> u32 {
        self.session.state().steps
    }

    /// A new episode with session seed `seed`, its log under `session_id`
    /// and `participant_ids` (as `adviser simulate` names its sessions);
    /// writes every agent's observation into `obs` (humans x width).
    #[pyo3(signature = (seed, obs, session_id="pettingzoo", participant_ids=None))]
    fn reset(
        &mut self,
        seed: u64,
        mut obs: PyReadwriteArray2<'_, i64>,
        session_id: &str,
        participant_ids: Option<Vec<String>>,
    ) -> PyResult<()> {
        let k = self.humans();
        let ids = participant_ids.unwrap_or_else(|| (1..=k).map(|h| format!("human-{h}")).collect());
        if ids.len() != k {
            return Err(PyValueError::new_err(format!("{} participant ids for {k} humans", ids.len())));
        }
        let (session, log) = self.fresh(seed, session_id, &ids)?;
        self.session = session;
        self.log = log;
        let out = self.obs_slice(&mut obs)?;
        self.observe(out);
        Ok(())
    }

    /// One lockstep step with `actions[h]` for human `h` (0 up, 1 down, 2
    /// left, 3 right, 4 wait; a human reaching into something withdraws,
    /// whatever its action; a move that is not possible is a wait). Writes
    /// the observations and each human's reward (+1 per burger it
    /// delivers, minus the penalty per violation of its own); returns
    /// whether the episode is truncated (`max_steps` reached).
    fn step(
        &mut self,
        actions: PyReadonlyArray1<'_, i64>,
        mut obs: PyReadwriteArray2<'_, i64>,
        mut rewards: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<bool> {
        let k = self.humans();
        let actions = actions.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if actions.len() != k {
            return Err(PyValueError::new_err(format!("{} actions for {k} humans", actions.len())));
        }
        if let Some((h, a)) = actions.iter().enumerate().find(|(_, a)| !(0..5).contains(*a)) {
            return Err(PyValueError::new_err(format!("human {h}: action {a} is not 0 to 4")));
        }
        {
            let r = rewards.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
            if r.len() != k {
                return Err(PyValueError::new_err(format!("rewards has {} entries, expected {k}", r.len())));
            }
        }
        let st = self.session.state();
        let inputs: Vec<HumanInput> = (0..k).map(|h| ACTIONS[actions[h] as usize]).collect();
        let before: Vec<(u32, u32)> = st.counters.iter().map(|c| (c.burgers, c.violations)).collect();
        if let Some(r) = step_inputs(&mut self.session, inputs) {
            self.log.steps.push(r);
        }
        let st = self.session.state();
        let r = rewards.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        for h in 0..k {
            let (b, v) = (st.counters[h].burgers, st.counters[h].violations);
            r[h] = f64::from(b.saturating_sub(before[h].0)) - self.penalty * f64::from(v.saturating_sub(before[h].1));
        }
        let out = self.obs_slice(&mut obs)?;
        self.observe(out);
        Ok(self.session.state().steps >= self.max_steps)
    }

    /// The episode's log so far as JSON lines, with an end line: a crowd log
    /// that `adviser replay` and `replay_crowd` check.
    fn log(&self) -> String {
        let mut log = self.log.clone();
        let n = log.steps.len() as u32;
        log.end = Some(LogEnd::new(n as f64 * self.options.base.step_ms as f64, n));
        log.to_jsonl()
    }

    /// Per human results of the episode so far (as `CrowdSession.results`).
    fn results(&self, py: Python<'_>) -> PyResult<PyObject> {
        crate::convert::ser(py, &self.log.results())
    }

    /// The kitchen as text, top row first: `#` wall, `.` floor, tray
    /// initials, `p` plates, `1`..`9` the humans, `R` the robot (lower
    /// case or `*` while reaching), then the step and the burgers.
    fn render(&self) -> String {
        let kitchen = self.crowd.kitchen();
        let layout = kitchen.layout();
        let st = self.session.state();
        let rp = kitchen.robot_pose(st.robot);
        let mut out = String::new();
        for y in (0..layout.height).rev() {
            for x in 0..layout.width {
                let p = layout::Pos::new(x, y);
                let human = st.humans.iter().position(|h| h.pos == p);
                let c = match human {
                    Some(h) if st.humans[h].reach.is_some() => '*',
                    Some(h) => char::from_digit((h + 1) as u32 % 10, 10).unwrap_or('H'),
                    None if rp.pos == p => {
                        if rp.reach.is_some() {
                            'r'
                        } else {
                            'R'
                        }
                    }
                    None => crate::env::cell_char(layout, p),
                };
                out.push(c);
            }
            out.push('\n');
        }
        let burgers: Vec<String> = st.counters.iter().map(|c| c.burgers.to_string()).collect();
        out.push_str(&format!("step {}, burgers {} / robot {}\n", st.steps, burgers.join(" "), st.robot_burgers));
        out
    }

    /// The kitchen grid as cell codes for an image, row by row from the
    /// top: 0 wall, 1 robot floor, 2 human floor, 3 tray, 4 plate, 5 the
    /// robot, 10 + h human `h`.
    fn grid(&self) -> Vec<Vec<u32>> {
        let kitchen = self.crowd.kitchen();
        let layout = kitchen.layout();
        let st = self.session.state();
        let rp = kitchen.robot_pose(st.robot);
        (0..layout.height)
            .rev()
            .map(|y| {
                (0..layout.width)
                    .map(|x| {
                        let p = layout::Pos::new(x, y);
                        if let Some(h) = st.humans.iter().position(|h| h.pos == p) {
                            return 10 + h as u32;
                        }
                        if rp.pos == p {
                            return 5;
                        }
                        match layout.cell(p) {
                            Some(layout::Cell::Floor(layout::Actor::Robot)) => 1,
                            Some(layout::Cell::Floor(_)) => 2,
                            Some(layout::Cell::Tray(_)) => 3,
                            Some(layout::Cell::Plate(_)) => 4,
                            _ => 0,
                        }
                    })
                    .collect()
            })
            .collect()
    }
}
