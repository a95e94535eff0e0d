//! `adviser.CrowdSession`, `simulate_crowd` and `replay_crowd`: sessions of
//! several humans and one robot from Python (`kitchen::crowd`).

use kitchen::crowd::{
    CrowdLog, CrowdOptions, CrowdOutcome, CrowdSession, Duty, Priority, replay_crowd as replay_log, simulate_central,
    simulate_crowd_results, simulated_sessions,
};
use kitchen::{BotKind, Condition, LogEnd, Options};
use layout::HumanInput;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{condition_of, input_of, ser, to_py};
use crate::errors::LogError;
use crate::tables::PyTables;

/// `priority` as the session rule (`None`: the central baseline).
pub(crate) fn priority_of(name: &str) -> PyResult<Option<Priority>> {
    match name {
        "central" => Ok(None),
        other => other.parse().map(Some).map_err(|()| {
            PyValueError::new_err(format!("priority `{other}`: expected fixed, fixed:N, alternate, nearest or central"))
        }),
    }
}

pub(crate) fn duty_of(name: Option<&str>, condition: Condition) -> PyResult<Duty> {
    match (name, condition) {
        (Some(_), Condition::NextMove) => Err(PyValueError::new_err(
            "duty is for least-limiting and text advice: next moves ask one human to help, the nearest",
        )),
        (None, _) => Ok(Duty::Every),
        (Some(name), _) => {
            name.parse().map_err(|()| PyValueError::new_err(format!("duty `{name}`: expected every or nearest")))
        }
    }
}

/// A session of several humans in a kitchen, stepped from Python.
#[pyclass(module = "adviser._adviser", name = "CrowdSession")]
pub(crate) struct PyCrowdSession {
    session: CrowdSession,
    log: CrowdLog,
}

#[pymethods]
impl PyCrowdSession {
    /// A session of `tables` (any number of humans) under `condition`
    /// (`least-limiting`, `no-advice`, `text`) with generator `seed`;
    /// `priority` (`nearest`, `alternate`, `fixed`, `fixed:N`) picks the
    /// split order per step, `duty` (`every`, `nearest`; not with next moves,
    /// which ask the nearest) who is asked to help.
    #[new]
    #[pyo3(signature = (tables, condition, seed, *, priority="nearest", duty=None, participant_ids=None))]
    fn new(
        tables: &PyTables,
        condition: &str,
        seed: u64,
        priority: &str,
        duty: Option<&str>,
        participant_ids: Option<Vec<String>>,
    ) -> PyResult<PyCrowdSession> {
        let crowd = tables.crowd()?;
        let Some(priority) = priority_of(priority)? else {
            return Err(PyValueError::new_err("priority `central` is a simulation baseline: use simulate_crowd"));
        };
        let opts = CrowdOptions { base: Options::default(), priority, duty: duty_of(duty, condition_of(condition)?)? };
        let k = crowd.num_humans();
        let ids = participant_ids.unwrap_or_else(|| (1..=k).map(|h| format!("python-{h}")).collect());
        if ids.len() != k {
            return Err(PyValueError::new_err(format!("{} participant ids for {k} humans", ids.len())));
        }
        let session = CrowdSession::new(crowd, condition_of(condition)?, seed, opts)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let log = CrowdLog::new(&session, seed, "python", &ids);
        Ok(PyCrowdSession { session, log })
    }

    /// One lockstep step with every human's input (`up`, `down`, `left`,
    /// `right`, `wait`; a human who reaches into something withdraws,
    /// whatever its input). The step record as a dict, or `None` when some
    /// human's input is not possible (nothing happens).
    fn step(&mut self, py: Python<'_>, inputs: Vec<String>) -> PyResult<PyObject> {
        let k = self.session.crowd().num_humans();
        if inputs.len() != k {
            return Err(PyValueError::new_err(format!("{} inputs for {k} humans", inputs.len())));
        }
        let mut ins = Vec::with_capacity(k);
        for (h, i) in inputs.iter().enumerate() {
            let input = input_of(i)?;
            ins.push(if self.session.state().humans[h].reach.is_some() { HumanInput::None } else { input });
        }
        let t = self.log.steps.len() as f64 * self.session.options().base.step_ms as f64;
        match self.session.step_at(&ins, Some(t)) {
            CrowdOutcome::Stepped(r) => {
                let out = ser(py, &*r)?;
                self.log.steps.push(*r);
                Ok(out)
            }
            CrowdOutcome::Ignored => Ok(py.None()),
        }
    }

    /// What the players see now, as a dict (poses, inventories, advice per human, ...).
    fn view(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.session.view())
    }

    /// The session log so far as JSON lines (with an end line); `replay_crowd` checks it.
    fn log(&self) -> String {
        let mut log = self.log.clone();
        let n = log.steps.len() as u32;
        log.end = Some(LogEnd::new(n as f64 * self.session.options().base.step_ms as f64, n));
        log.to_jsonl()
    }

    /// Per human results of the session so far: a list of dicts.
    fn results(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.log.results())
    }

    /// Number of humans.
    #[getter]
    fn humans(&self) -> usize {
        self.session.crowd().num_humans()
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> u32 {
        self.session.state().steps
    }
}

/// Simulated sessions of several humans, as `adviser simulate` runs them
/// (same seeds, same ids, same rows): a list of dicts, one per human and session.
#[pyfunction]
#[pyo3(signature = (tables, condition, bots, sessions, seed, *, steps=None, priority="nearest", duty=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_crowd(
    py: Python<'_>,
    tables: &PyTables,
    condition: &str,
    bots: Vec<String>,
    sessions: u32,
    seed: u64,
    steps: Option<u32>,
    priority: &str,
    duty: Option<&str>,
) -> PyResult<PyObject> {
    let crowd = tables.crowd()?;
    let k = crowd.num_humans();
    let condition = condition_of(condition)?;
    let kinds: Vec<BotKind> = bots
        .iter()
        .map(|b| b.parse().map_err(|e: kitchen::UnknownBot| PyValueError::new_err(e.to_string())))
        .collect::<PyResult<_>>()?;
    if kinds.len() != 1 && kinds.len() != k {
        return Err(PyValueError::new_err(format!(
            "{} bots for {k} humans: one per human, or one for all",
            kinds.len()
        )));
    }
    let prio = priority_of(priority)?;
    let opts = CrowdOptions {
        base: Options::default(),
        priority: prio.unwrap_or(Priority::Fixed { order: 0 }),
        duty: duty_of(duty, condition)?,
    };
    crowd.check_options(&opts).map_err(PyValueError::new_err)?;
    let steps = steps.unwrap_or_else(|| opts.base.max_steps());
    // As `adviser simulate` names it: next moves ask the nearest.
    let duty_name = match condition {
        Condition::NextMove => "nearest",
        _ => duty.unwrap_or("every"),
    };
    let rows = py.allow_threads(|| -> Result<Vec<serde_json::Value>, String> {
        let mut rows = Vec::new();
        for s in simulated_sessions(seed, sessions, k) {
            let results = match prio {
                Some(_) => simulate_crowd_results(
                    &crowd,
                    condition,
                    &kinds,
                    s.seed,
                    &s.session_id,
                    &s.participant_ids,
                    steps,
                    opts,
                ),
                None => simulate_central(&crowd, &kinds, s.seed, &s.session_id, &s.participant_ids, steps, opts)
                    .map(|l| l.results()),
            }
            .map_err(|e| e.to_string())?;
            for r in results {
                rows.push(serde_json::json!({
                    "session_id": r.session_id,
                    "human": r.human,
                    "participant_id": r.participant_id,
                    "adviser_mode": if prio.is_some() { r.condition.study_name() } else { "Central" },
                    "steps_taken": r.steps,
                    "safety_violated": r.violations,
                    "human_burgers": r.burgers,
                    "robot_burgers": r.robot_burgers,
                    "collisions": r.collisions,
                    "advice_shown": r.advice_shown,
                    "advice_followed": r.advice_followed,
                    "blocked": r.blocked,
                    "resets": r.resets,
                    "bot": kinds.get(r.human as usize - 1).unwrap_or(&kinds[0]).to_string(),
                    "priority": priority,
                    "duty": duty_name,
                    "seed": s.seed,
                }));
            }
        }
        Ok(rows)
    });
    let rows = rows.map_err(PyValueError::new_err)?;
    to_py(py, &serde_json::Value::Array(rows))
}

/// Replay a log of several humans against `tables`; the per-human results,
/// or `LogError` naming the first step and field that differ.
#[pyfunction]
pub(crate) fn replay_crowd(py: Python<'_>, log_text: &str, tables: &PyTables) -> PyResult<PyObject> {
    let log = CrowdLog::from_jsonl(log_text).map_err(|e| LogError::new_err(e.to_string()))?;
    let crowd = tables.crowd()?;
    let results = py.allow_threads(|| replay_log(&crowd, &log)).map_err(|e| LogError::new_err(e.to_string()))?;
    ser(py, &results)
}
