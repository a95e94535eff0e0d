//! The Python binding (`adviser._adviser`): LTLf to DFA, synthesis, kitchen
//! sessions, replay and simulation from the same Rust crates as the command
//! line, and the stepping core of the Gymnasium environments. No rule lives
//! here: every function converts arguments, calls a crate, converts back.

mod convert;
mod crowd;
mod crowd_env;
mod crowd_policy;
mod dfa;
mod env;
mod episodes;
mod errors;
mod policy;
mod session;
mod tables;

use pyo3::prelude::*;

use crate::crowd::{PyCrowdSession, replay_crowd, simulate_crowd};
use crate::dfa::PyDfa;
use crate::env::KitchenCore;
use crate::errors::{FormulaError, LogError, ReplayMismatch, ScenarioError, TablesError};
use crate::session::{PySession, replay, simulate};
use crate::tables::{PyTables, scenario_text, scenarios, synthesize};

/// The Rust core of `adviser`.
#[pymodule]
fn _adviser(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("FormulaError", py.get_type::<FormulaError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("TablesError", py.get_type::<TablesError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("ReplayMismatch", py.get_type::<ReplayMismatch>())?;
    m.add_class::<PyDfa>()?;
    m.add_class::<PyTables>()?;
    m.add_class::<PySession>()?;
    m.add_class::<PyCrowdSession>()?;
    m.add_class::<KitchenCore>()?;
    m.add_class::<crowd_env::CrowdCore>()?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_crowd, m)?)?;
    m.add_function(wrap_pyfunction!(replay_crowd, m)?)?;
    m.add_function(wrap_pyfunction!(episodes::log_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_text, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
