//! Python policies in the simulator: a callable plays the human. Each step
//! it gets the observation `adviser.gym.KitchenEnv` would give (a dict of
//! ints and lists of ints, the same keys and layout) and returns an input
//! (an action 0 up, 1 down, 2 left, 3 right, 4 wait, or its name). The
//! session steps as the environment's does (a reach withdraws by itself on
//! the next step; a move off the floor is a wait) and is logged as
//! `adviser simulate` logs it, so `adviser replay` replays it.

use std::sync::Arc;

use kitchen::{Condition, Kitchen, Log, LogEnd, Options, Session, StepOutcome};
use layout::{Dir, HumanInput};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::{observe_into, width};

/// The observation of `s` as a dict with `adviser.gym.KitchenEnv`'s keys.
pub(crate) fn observation<'py>(py: Python<'py>, kitchen: &Kitchen, s: &Session) -> PyResult<Bound<'py, PyDict>> {
    let mut flat = vec![0i64; width(kitchen)];
    observe_into(kitchen, s, &mut flat);
    let t = kitchen.layout().trays.len();
    let h = kitchen.tables().propositions.human.len();
    let b = 6 + 2 * t;
    let d = PyDict::new(py);
    d.set_item("human", flat[0..2].to_vec())?;
    d.set_item("human_reach", flat[2])?;
    d.set_item("robot", flat[3..5].to_vec())?;
    d.set_item("robot_reach", flat[5])?;
    d.set_item("human_inventory", flat[6..6 + t].to_vec())?;
    d.set_item("robot_inventory", flat[6 + t..b].to_vec())?;
    d.set_item("forbidden", flat[b..b + h].to_vec())?;
    d.set_item("encouraged", flat[b + h..b + 2 * h].to_vec())?;
    d.set_item("advised_move", flat[b + 2 * h])?;
    Ok(d)
}

/// A policy's answer as an input: an action number or its name.
pub(crate) fn input_of_answer(v: &Bound<'_, PyAny>) -> PyResult<HumanInput> {
    const NAMES: [&str; 5] = ["up", "down", "left", "right", "wait"];
    let index = if let Ok(i) = v.extract::<i64>() {
        (0..5).contains(&i).then_some(i as usize)
    } else if let Ok(s) = v.extract::<String>() {
        NAMES.iter().position(|n| *n == s)
    } else {
        None
    };
    match index {
        Some(0) => Ok(HumanInput::Key(Dir::Up)),
        Some(1) => Ok(HumanInput::Key(Dir::Down)),
        Some(2) => Ok(HumanInput::Key(Dir::Left)),
        Some(3) => Ok(HumanInput::Key(Dir::Right)),
        Some(_) => Ok(HumanInput::Wait),
        None => Err(PyValueError::new_err(format!(
            "the policy returned {}: expected an action 0 to 4 or one of {}",
            v.repr().map_or_else(|_| "?".to_string(), |r| r.to_string()),
            NAMES.join(", ")
        ))),
    }
}

/// One participant played by `policy` for up to `steps` steps: its log, with an end line.
#[allow(clippy::too_many_arguments)]
pub(crate) fn policy_log(
    py: Python<'_>,
    kitchen: &Arc<Kitchen>,
    condition: Condition,
    policy: &Bound<'_, PyAny>,
    seed: u64,
    participant_id: &str,
    steps: u32,
    options: Options,
) -> PyResult<Log> {
    let mut session = Session::new(Arc::clone(kitchen), condition, seed, options);
    let mut log = Log::new(&session, seed, participant_id);
    while log.steps.len() < steps as usize {
        let obs = observation(py, kitchen, &session)?;
        let chosen = input_of_answer(&policy.call1((obs,))?)?;
        // While the human reaches, any action is the withdrawal (as in the environment).
        let input = if session.state().human.reach.is_some() { HumanInput::None } else { chosen };
        let record = match session.step(input) {
            StepOutcome::Stepped(r) => r,
            // A move off the floor is a wait.
            StepOutcome::Ignored => match session.step(HumanInput::Wait) {
                StepOutcome::Stepped(r) => r,
                StepOutcome::Ignored => break,
            },
        };
        log.steps.push(*record);
    }
    let n = log.steps.len() as u32;
    log.end = Some(LogEnd::new(n as f64 * options.step_ms as f64, n));
    Ok(log)
}
