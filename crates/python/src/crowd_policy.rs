//! Python policies for several humans in the simulator: `simulate_crowd(...,
//! policies=[f, g])`. Each step every human's callable gets the observation
//! `adviser.pettingzoo`'s environment gives that human (a dict of ints and
//! lists of ints, the same keys and layout) and returns an input (an action
//! 0 up, 1 down, 2 left, 3 right, 4 wait, or its name). The session steps as
//! the environment's does and is logged as `adviser simulate` logs it, so
//! `adviser replay` replays it.

use std::sync::Arc;

use kitchen::crowd::{Crowd, CrowdLog, CrowdOptions, CrowdSession};
use kitchen::{Condition, LogEnd};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::crowd_env::{observe_all, step_inputs, width_of};
use crate::policy::input_of_answer;

/// Human `h`'s observation row (of [`observe_all`]'s `rows`) as a dict with
/// the PettingZoo environment's keys.
fn observation<'py>(py: Python<'py>, crowd: &Crowd, rows: &[i64], h: usize) -> PyResult<Bound<'py, PyDict>> {
    let (k, t, w) = (crowd.num_humans(), crowd.kitchen().layout().trays.len(), width_of(crowd));
    let row = &rows[h * w..(h + 1) * w];
    let o = 6 + 3 * (k - 1);
    let d = PyDict::new(py);
    d.set_item("human", row[0..2].to_vec())?;
    d.set_item("human_reach", row[2])?;
    d.set_item("robot", row[3..5].to_vec())?;
    d.set_item("robot_reach", row[5])?;
    d.set_item("others", row[6..o].chunks(3).map(<[i64]>::to_vec).collect::<Vec<_>>())?;
    d.set_item("human_inventory", row[o..o + t].to_vec())?;
    d.set_item("robot_inventory", row[o + t..o + 2 * t].to_vec())?;
    d.set_item("forbidden", row[o + 2 * t..o + 3 * t].to_vec())?;
    d.set_item("encouraged", row[o + 3 * t..o + 4 * t].to_vec())?;
    d.set_item("advised_move", row[o + 4 * t])?;
    Ok(d)
}

/// One session of `crowd` played by `policies` (one per human) for up to
/// `steps` steps, identified as `session_id` and `participant_ids`: its
/// log, with an end line.
#[allow(clippy::too_many_arguments)]
pub(crate) fn policies_log(
    py: Python<'_>,
    crowd: &Arc<Crowd>,
    condition: Condition,
    policies: &[Bound<'_, PyAny>],
    seed: u64,
    session_id: &str,
    participant_ids: &[String],
    steps: u32,
    options: CrowdOptions,
) -> PyResult<CrowdLog> {
    let k = crowd.num_humans();
    let mut session = CrowdSession::new(Arc::clone(crowd), condition, seed, options)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut log = CrowdLog::new(&session, seed, session_id, participant_ids);
    let mut rows = vec![0i64; k * width_of(crowd)];
    while log.steps.len() < steps as usize {
        observe_all(crowd, &session, &mut rows);
        let mut inputs = Vec::with_capacity(k);
        for (h, policy) in policies.iter().enumerate() {
            let answer = policy.call1((observation(py, crowd, &rows, h)?,))?;
            inputs.push(
                input_of_answer(&answer)
                    .map_err(|e| PyValueError::new_err(format!("human {h}'s policy: {}", e.value(py))))?,
            );
        }
        match step_inputs(&mut session, inputs) {
            Some(r) => log.steps.push(r),
            None => break,
        }
    }
    let n = log.steps.len() as u32;
    log.end = Some(LogEnd::new(n as f64 * options.base.step_ms as f64, n));
    Ok(log)
}
