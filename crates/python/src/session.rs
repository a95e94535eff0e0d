//! `adviser.Session`, `replay` and `simulate`: kitchen sessions from Python.

use kitchen::{BotKind, Log, LogEnd, Options, Session, StepOutcome};
use layout::HumanInput;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::convert::{condition_of, input_of, ser, to_py};
use crate::errors::{LogError, ReplayMismatch, with_attrs};
use crate::tables::PyTables;

/// One participant's session in a kitchen, stepped from Python.
#[pyclass(module = "adviser._adviser", name = "Session")]
pub(crate) struct PySession {
    session: Session,
    log: Log,
}

#[pymethods]
impl PySession {
    /// A session of `tables` under `condition` (`least-limiting`, `next-move`,
    /// `no-advice`, `text`) with generator `seed`. Options: `step_ms`,
    /// `fade_ms`, `duration_s`, `reset_on_violation`, `violation` (`study` or
    /// `collision-only`), `participant_id`.
    #[new]
    #[pyo3(signature = (tables, condition, seed, *, step_ms=None, fade_ms=None, duration_s=None, reset_on_violation=None, violation=None, participant_id=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        tables: &PyTables,
        condition: &str,
        seed: u64,
        step_ms: Option<u32>,
        fade_ms: Option<u32>,
        duration_s: Option<u32>,
        reset_on_violation: Option<bool>,
        violation: Option<&str>,
        participant_id: Option<&str>,
    ) -> PyResult<PySession> {
        let mut o = Options::default();
        o.step_ms = step_ms.unwrap_or(o.step_ms);
        o.fade_ms = fade_ms.unwrap_or(o.fade_ms);
        o.duration_s = duration_s.unwrap_or(o.duration_s);
        o.reset_on_violation = reset_on_violation.unwrap_or(o.reset_on_violation);
        o.violation = match violation.unwrap_or("study") {
            "study" => kitchen::ViolationRule::Study,
            "collision-only" => kitchen::ViolationRule::CollisionOnly,
            other => {
                return Err(PyValueError::new_err(format!("violation `{other}`: expected study or collision-only")));
            }
        };
        if o.step_ms == 0 {
            return Err(PyValueError::new_err("step_ms must be positive"));
        }
        let condition = condition_of(condition)?;
        let session = Session::new(tables.kitchen_for(condition)?, condition, seed, o);
        let log = Log::new(&session, seed, participant_id.unwrap_or("python"));
        Ok(PySession { session, log })
    }

    /// One step with the participant's input (`up`, `down`, `left`, `right`,
    /// `wait`; while the human reaches into something, any input is the
    /// automatic withdrawal). Returns the step record as a dict, or `None` if
    /// the move is not possible (nothing happens).
    fn step(&mut self, py: Python<'_>, input: &str) -> PyResult<PyObject> {
        let mut input = input_of(input)?;
        if self.session.state().human.reach.is_some() {
            input = HumanInput::None;
        }
        let t = self.log.steps.len() as f64 * self.session.options().step_ms as f64;
        match self.session.step_at(input, Some(t)) {
            StepOutcome::Stepped(r) => {
                let out = ser(py, &*r)?;
                self.log.steps.push(*r);
                Ok(out)
            }
            StepOutcome::Ignored => Ok(py.None()),
        }
    }

    /// What the participant sees now (the game's view) as a dict.
    fn view(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.session.view())
    }

    /// The session log so far as JSON lines (with an end line).
    fn log(&self) -> String {
        let mut log = self.log.clone();
        let n = log.steps.len() as u32;
        log.end = Some(LogEnd::new(n as f64 * self.session.options().step_ms as f64, n));
        log.to_jsonl()
    }

    /// The per-participant result of the session so far.
    fn result(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.log.result())
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> u32 {
        self.session.state().counters.steps
    }
}

/// Replay a session log against `tables`; returns the result dict or raises
/// `ReplayMismatch` (a step differs) or `LogError`.
#[pyfunction]
pub(crate) fn replay(py: Python<'_>, log_text: &str, tables: &PyTables) -> PyResult<PyObject> {
    let log = Log::from_jsonl(log_text).map_err(|e| LogError::new_err(e.to_string()))?;
    let k = tables.kitchen()?;
    match py.allow_threads(|| kitchen::replay(&k, &log)) {
        Ok(_) => ser(py, &log.result()),
        Err(kitchen::LogError::Divergence { step, field, expected, found }) => {
            let err = ReplayMismatch::new_err(format!(
                "step {step}: `{field}` differs: the log says {expected}, the replay gives {found}"
            ));
            let attrs = [
                ("step", step.into_pyobject(py)?.into_any().unbind()),
                ("field", PyString::new(py, &field).into_any().unbind()),
                ("expected", PyString::new(py, &expected).into_any().unbind()),
                ("found", PyString::new(py, &found).into_any().unbind()),
            ];
            Err(with_attrs(py, err, &attrs))
        }
        Err(e) => Err(LogError::new_err(e.to_string())),
    }
}

/// A participant's row, as `adviser simulate --json` prints it.
fn row_of(log: &Log, player: &str, seed: u64, with_log: bool) -> serde_json::Value {
    let r = log.result();
    let mut row = serde_json::json!({
        "participant_id": r.participant_id,
        "adviser_mode": r.condition.study_name(),
        "steps_taken": r.steps_taken,
        "safety_violated": r.violations,
        "human_burgers": r.human_burgers,
        "robot_burgers": r.robot_burgers,
        "collisions": r.collisions,
        "advice_shown": r.advice_shown,
        "advice_followed": r.advice_followed,
        "duration_ms": r.duration_ms,
        "pauses": r.pauses,
        "paused_ms": r.paused_ms,
        "bot": player,
        "seed": seed,
    });
    if with_log {
        row["log"] = log.to_jsonl().into();
    }
    row
}

/// Simulated participants, as `adviser simulate` runs them (same seeds, same
/// ids, same rows): a list of dicts. `bot` plays them, or `policy`, a
/// callable that gets each step's observation (`adviser.gym.KitchenEnv`'s
/// keys, ints and lists of ints) and returns an action (0 up, 1 down, 2
/// left, 3 right, 4 wait) or its name; its rows say `"bot": "policy"`.
/// `logs=True` adds each session's log (JSON lines, `adviser replay`
/// replays it) as `"log"`.
#[pyfunction]
#[pyo3(signature = (tables, condition, bot, participants, seed, *, steps=None, policy=None, logs=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate(
    py: Python<'_>,
    tables: &PyTables,
    condition: &str,
    bot: Option<&str>,
    participants: u32,
    seed: u64,
    steps: Option<u32>,
    policy: Option<Bound<'_, PyAny>>,
    logs: bool,
) -> PyResult<PyObject> {
    let condition = condition_of(condition)?;
    let k = tables.kitchen_for(condition)?;
    let opts = Options::default();
    let steps = steps.unwrap_or_else(|| opts.max_steps());
    let seeds: Vec<u64> = (0..participants).map(|i| kitchen::participant_seed(seed, i as u64)).collect();
    let ids = kitchen::participant_ids(&seeds);
    let rows = match (bot, policy) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("give a bot or a policy, not both")),
        (None, None) => return Err(PyValueError::new_err("give a bot (as `adviser simulate --bot`) or a policy")),
        (None, Some(policy)) => {
            if !policy.is_callable() {
                return Err(PyValueError::new_err("the policy must be callable: observation -> action"));
            }
            let mut rows = Vec::new();
            for (&s, id) in seeds.iter().zip(&ids) {
                let log = crate::policy::policy_log(py, &k, condition, &policy, s, id, steps, opts)?;
                rows.push(row_of(&log, "policy", s, logs));
            }
            rows
        }
        (Some(bot), None) => {
            let bot: BotKind = bot.parse().map_err(|e: kitchen::UnknownBot| PyValueError::new_err(e.to_string()))?;
            py.allow_threads(|| {
                seeds
                    .iter()
                    .zip(&ids)
                    .map(|(&s, id)| {
                        let log = kitchen::simulate(&k, condition, bot, s, id, steps, opts);
                        row_of(&log, &bot.to_string(), s, logs)
                    })
                    .collect::<Vec<_>>()
            })
        }
    };
    to_py(py, &serde_json::Value::Array(rows))
}
