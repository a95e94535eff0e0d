//! Recorded sessions as episodes for offline RL (`adviser.datasets`): a
//! session log replayed step by step, the observation before every step in
//! the environments' layout (`adviser.gym` for one human, `adviser.pettingzoo`
//! per seat for several), the participant's input as the action, the
//! environments' reward, and what was advised and whether it was followed.

use std::sync::Arc;

use kitchen::crowd::{CrowdLog, CrowdOutcome, CrowdSession};
use kitchen::{Log, Session, StepOutcome};
use layout::{Dir, HumanInput};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::LogError;
use crate::tables::PyTables;

/// An input as the environments' action (a withdrawal, which any action
/// gives, is recorded as 4, wait).
fn action_of(input: &HumanInput) -> i64 {
    match input {
        HumanInput::Key(Dir::Up) => 0,
        HumanInput::Key(Dir::Down) => 1,
        HumanInput::Key(Dir::Left) => 2,
        HumanInput::Key(Dir::Right) => 3,
        _ => 4,
    }
}

/// One episode's arrays.
#[derive(Default)]
struct Episode {
    seat: usize,
    participant_id: String,
    obs: Vec<i64>,
    actions: Vec<i64>,
    rewards: Vec<f64>,
    shown: Vec<bool>,
    followed: Vec<bool>,
    violation: Vec<bool>,
    collision: Vec<bool>,
}

impl Episode {
    fn into_py_dict<'py>(self, py: Python<'py>, w: usize, session: (&str, u64, &str)) -> PyResult<Bound<'py, PyDict>> {
        let rows = self.obs.len() / w;
        let d = PyDict::new(py);
        d.set_item("session_id", session.0)?;
        d.set_item("seed", session.1)?;
        d.set_item("condition", session.2)?;
        d.set_item("seat", self.seat)?;
        d.set_item("participant_id", self.participant_id)?;
        let obs = Array2::from_shape_vec((rows, w), self.obs).expect("rows of the width");
        d.set_item("observations", obs.into_pyarray(py))?;
        d.set_item("actions", self.actions.into_pyarray(py))?;
        d.set_item("rewards", self.rewards.into_pyarray(py))?;
        d.set_item("advice_shown", self.shown.into_pyarray(py))?;
        d.set_item("followed", self.followed.into_pyarray(py))?;
        d.set_item("violation", self.violation.into_pyarray(py))?;
        d.set_item("collision", self.collision.into_pyarray(py))?;
        Ok(d)
    }
}

fn mismatch(step: usize, what: &str) -> PyErr {
    LogError::new_err(format!("step {step}: the log does not replay ({what} differs)"))
}

fn one_human<'py>(py: Python<'py>, tables: &PyTables, log: Log, penalty: f64) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let h = &log.header;
    let kitchen = tables.kitchen_for(h.condition)?;
    if h.tables_hash != kitchen.tables().content_hash {
        return Err(LogError::new_err(format!(
            "the log was recorded with tables {}, these are {}",
            h.tables_hash,
            kitchen.tables().content_hash
        )));
    }
    let w = crate::env::width(&kitchen);
    let mut s = Session::new(Arc::clone(&kitchen), h.condition, h.seed, h.options);
    let mut e = Episode { participant_id: h.participant_id.clone(), ..Episode::default() };
    let mut row = vec![0i64; w];
    let mut burgers = 0;
    for (i, rec) in log.steps.iter().enumerate() {
        crate::env::observe_into(&kitchen, &s, &mut row);
        e.obs.extend_from_slice(&row);
        let r = match s.step(rec.input) {
            StepOutcome::Stepped(r) => r,
            StepOutcome::Ignored => return Err(mismatch(i, "the input")),
        };
        if r.state_hash != rec.state_hash {
            return Err(mismatch(i, "`state_hash`"));
        }
        e.actions.push(action_of(&rec.input));
        e.rewards
            .push(f64::from(rec.human_burgers.saturating_sub(burgers)) - if rec.violation { penalty } else { 0.0 });
        burgers = rec.human_burgers;
        e.shown.push(rec.advice.is_shown());
        e.followed.push(rec.followed == Some(true));
        e.violation.push(rec.violation);
        e.collision.push(rec.collision);
    }
    crate::env::observe_into(&kitchen, &s, &mut row);
    e.obs.extend_from_slice(&row);
    let session = (h.session_id.as_deref().unwrap_or(""), h.seed, h.condition.name());
    Ok(vec![e.into_py_dict(py, w, session)?])
}

fn several<'py>(py: Python<'py>, tables: &PyTables, log: CrowdLog, penalty: f64) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let h = &log.header;
    let crowd = tables.crowd()?;
    if h.tables_hash != crowd.kitchen().tables().content_hash {
        return Err(LogError::new_err(format!(
            "the log was recorded with tables {}, these are {}",
            h.tables_hash,
            crowd.kitchen().tables().content_hash
        )));
    }
    let k = crowd.num_humans();
    let w = crate::crowd_env::width_of(&crowd);
    let mut s = CrowdSession::new(Arc::clone(&crowd), h.condition, h.seed, h.options)
        .map_err(|e| LogError::new_err(e.to_string()))?;
    let mut eps: Vec<Episode> = (0..k)
        .map(|seat| Episode {
            seat,
            participant_id: h.participant_ids.get(seat).cloned().unwrap_or_default(),
            ..Episode::default()
        })
        .collect();
    let mut rows = vec![0i64; k * w];
    let mut burgers = vec![0u32; k];
    for (i, rec) in log.steps.iter().enumerate() {
        crate::crowd_env::observe_all(&crowd, &s, &mut rows);
        let r = match s.step(&rec.inputs) {
            CrowdOutcome::Stepped(r) => r,
            CrowdOutcome::Ignored => return Err(mismatch(i, "the inputs")),
        };
        if r.state_hash != rec.state_hash {
            return Err(mismatch(i, "`state_hash`"));
        }
        for (seat, e) in eps.iter_mut().enumerate() {
            e.obs.extend_from_slice(&rows[seat * w..(seat + 1) * w]);
            e.actions.push(rec.inputs.get(seat).map_or(4, action_of));
            let got = rec.human_burgers.get(seat).copied().unwrap_or(0);
            let violated = rec.violations.get(seat).copied().unwrap_or(false);
            e.rewards.push(f64::from(got.saturating_sub(burgers[seat])) - if violated { penalty } else { 0.0 });
            burgers[seat] = got;
            e.shown.push(rec.advice.get(seat).is_some_and(kitchen::Advice::is_shown));
            e.followed.push(rec.followed.get(seat).copied().flatten() == Some(true));
            e.violation.push(violated);
            e.collision.push(rec.collisions.get(seat).copied().unwrap_or(false));
        }
    }
    crate::crowd_env::observe_all(&crowd, &s, &mut rows);
    let session = (h.session_id.as_str(), h.seed, h.condition.name());
    eps.into_iter()
        .enumerate()
        .map(|(seat, mut e)| {
            e.obs.extend_from_slice(&rows[seat * w..(seat + 1) * w]);
            e.into_py_dict(py, w, session)
        })
        .collect()
}

/// The episodes of a session log recorded with `tables`: one for a
/// participant's log, one per seat for a log of several humans (a room's).
/// Each a dict: `session_id`, `seed`, `condition`, `seat`,
/// `participant_id`, `observations` (steps + 1 rows of the environment's
/// flat layout), `actions`, `rewards` (+1 per burger the human delivered,
/// `-violation_penalty` per violation), and per step `advice_shown`,
/// `followed`, `violation`, `collision`. A log that does not replay is a
/// `LogError` naming the step.
#[pyfunction]
#[pyo3(signature = (tables, log_text, violation_penalty=1.0))]
pub(crate) fn log_episodes<'py>(
    py: Python<'py>,
    tables: &PyTables,
    log_text: &str,
    violation_penalty: f64,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    if CrowdLog::is_crowd_log(log_text) {
        let log = CrowdLog::from_jsonl(log_text).map_err(|e| LogError::new_err(e.to_string()))?;
        several(py, tables, log, violation_penalty)
    } else {
        let log = Log::from_jsonl(log_text).map_err(|e| LogError::new_err(e.to_string()))?;
        one_human(py, tables, log, violation_penalty)
    }
}
