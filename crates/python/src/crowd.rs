//! `adviser.CrowdSession`, `simulate_crowd` and `replay_crowd`: sessions of
//! several humans and one robot from Python (`kitchen::crowd`).

use kitchen::crowd::{
    CrowdLog, CrowdOptions, CrowdOutcome, CrowdSession, Priority, replay_crowd as replay_log, simulate_central,
    simulate_crowd as simulate_logged, simulate_crowd_results, simulated_sessions,
};
use kitchen::{BotKind, Condition, LogEnd, Options};
use layout::HumanInput;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{condition_of, duty_of, input_of, priority_of, ser, to_py};
use crate::errors::LogError;
use crate::tables::PyTables;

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
/// (same seeds, same ids, same rows): a list of dicts, one per human and
/// session. `bots` play them (one kind per human, or one for all), or
/// `policies`: Python callables (one per human, or one for all), each
/// getting its human's observation as `adviser.pettingzoo` gives it and
/// returning an action (0 up, 1 down, 2 left, 3 right, 4 wait) or its name;
/// their rows say `"bot": "policy"`. `logs=True` adds each session's log
/// (on each of its humans' rows).
#[pyfunction]
#[pyo3(signature = (tables, condition, bots, sessions, seed, *, steps=None, priority="nearest", duty=None, policies=None, logs=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_crowd(
    py: Python<'_>,
    tables: &PyTables,
    condition: &str,
    bots: Option<Vec<String>>,
    sessions: u32,
    seed: u64,
    steps: Option<u32>,
    priority: &str,
    duty: Option<&str>,
    policies: Option<Vec<Bound<'_, PyAny>>>,
    logs: bool,
) -> PyResult<PyObject> {
    let crowd = tables.crowd()?;
    let k = crowd.num_humans();
    let condition = condition_of(condition)?;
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
    let row = |r: &kitchen::crowd::CrowdResult, bot: String, seed: u64, log: Option<&String>| {
        let mut v = serde_json::json!({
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
            "bot": bot,
            "priority": priority,
            "duty": duty_name,
            "seed": seed,
        });
        if let Some(l) = log {
            v["log"] = l.clone().into();
        }
        v
    };
    let rows = match (bots, policies) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("give bots or policies, not both")),
        (None, None) => return Err(PyValueError::new_err("give bots (as `adviser simulate --bot`) or policies")),
        (None, Some(policies)) => {
            if prio.is_none() {
                return Err(PyValueError::new_err("priority `central` plays bots only: give bots"));
            }
            let mut rows = Vec::new();
            for (r, seed, text) in policy_results(py, &crowd, condition, &policies, sessions, seed, steps, opts, logs)?
            {
                rows.push(row(&r, "policy".into(), seed, text.as_ref()));
            }
            rows
        }
        (Some(bots), None) => {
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
            let run = || -> Result<Vec<serde_json::Value>, String> {
                let mut rows = Vec::new();
                for s in simulated_sessions(seed, sessions, k) {
                    let (ids, sid) = (&s.participant_ids, &s.session_id);
                    let (results, text) = match (prio, logs) {
                        (Some(_), false) => {
                            (simulate_crowd_results(&crowd, condition, &kinds, s.seed, sid, ids, steps, opts), None)
                        }
                        (Some(_), true) => {
                            let log = simulate_logged(&crowd, condition, &kinds, s.seed, sid, ids, steps, opts)
                                .map_err(|e| e.to_string())?;
                            (Ok(log.results()), Some(log.to_jsonl()))
                        }
                        (None, _) => {
                            let log = simulate_central(&crowd, &kinds, s.seed, sid, ids, steps, opts)
                                .map_err(|e| e.to_string())?;
                            (Ok(log.results()), logs.then(|| log.to_jsonl()))
                        }
                    };
                    for r in results.map_err(|e| e.to_string())? {
                        let bot = kinds.get(r.human as usize - 1).unwrap_or(&kinds[0]).to_string();
                        rows.push(row(&r, bot, s.seed, text.as_ref()));
                    }
                }
                Ok(rows)
            };
            py.allow_threads(run).map_err(PyValueError::new_err)?
        }
    };
    to_py(py, &serde_json::Value::Array(rows))
}

/// Sessions played by Python `policies` (one per human, or one for all):
/// each human's result with its session's seed and (if `logs`) its log.
#[allow(clippy::too_many_arguments)]
fn policy_results(
    py: Python<'_>,
    crowd: &std::sync::Arc<kitchen::crowd::Crowd>,
    condition: Condition,
    policies: &[Bound<'_, PyAny>],
    sessions: u32,
    seed: u64,
    steps: u32,
    opts: CrowdOptions,
    logs: bool,
) -> PyResult<Vec<(kitchen::crowd::CrowdResult, u64, Option<String>)>> {
    let k = crowd.num_humans();
    if policies.len() != 1 && policies.len() != k {
        return Err(PyValueError::new_err(format!(
            "{} policies for {k} humans: one per human, or one for all",
            policies.len()
        )));
    }
    if let Some(i) = policies.iter().position(|p| !p.is_callable()) {
        return Err(PyValueError::new_err(format!("policy {i} is not callable: observation -> action")));
    }
    let each: Vec<Bound<'_, PyAny>> = (0..k).map(|h| policies[h.min(policies.len() - 1)].clone()).collect();
    let mut out = Vec::new();
    for s in simulated_sessions(seed, sessions, k) {
        let log = crate::crowd_policy::policies_log(
            py,
            crowd,
            condition,
            &each,
            s.seed,
            &s.session_id,
            &s.participant_ids,
            steps,
            opts,
        )?;
        let text = logs.then(|| log.to_jsonl());
        out.extend(log.results().into_iter().map(|r| (r, s.seed, text.clone())));
    }
    Ok(out)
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
