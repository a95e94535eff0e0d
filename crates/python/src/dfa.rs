//! `adviser.Dfa`: the minimal DFA of an LTLf formula.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::errors::formula_error;

/// A minimal DFA of an LTLf formula.
#[pyclass(module = "adviser._adviser", name = "Dfa", frozen)]
pub(crate) struct PyDfa {
    dfa: ltlf::Dfa,
}

#[pymethods]
impl PyDfa {
    /// Parse `text` as LTLf and build its minimal DFA. Raises `FormulaError`.
    #[staticmethod]
    fn from_formula(py: Python<'_>, text: &str) -> PyResult<PyDfa> {
        let f = ltlf::parse(text).map_err(|e| formula_error(py, &e, text))?;
        let dfa =
            py.allow_threads(|| ltlf::DfaBuilder::new().build(&f)).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyDfa { dfa })
    }

    /// Number of states (0..states).
    #[getter]
    fn states(&self) -> usize {
        self.dfa.num_states()
    }

    /// The initial state.
    #[getter]
    fn initial(&self) -> u32 {
        self.dfa.initial().0
    }

    /// The accepting states, sorted.
    #[getter]
    fn accepting(&self) -> Vec<u32> {
        self.dfa.accepting_states().iter().map(|s| s.0).collect()
    }

    /// The propositions; bit `i` of a letter is `propositions[i]`.
    #[getter]
    fn propositions(&self) -> Vec<String> {
        self.dfa.propositions().to_vec()
    }

    /// The successor of `state` on `valuation`: a set (or any iterable) of the
    /// true proposition names, or a bitmask over `propositions`.
    fn step(&self, state: u32, valuation: &Bound<'_, PyAny>) -> PyResult<u32> {
        if state as usize >= self.dfa.num_states() {
            return Err(PyValueError::new_err(format!("state {state} is not a state (0..{})", self.dfa.num_states())));
        }
        let letter = if let Ok(bits) = valuation.extract::<u64>() {
            let n = self.dfa.propositions().len();
            if n < 64 && bits >> n != 0 {
                return Err(PyValueError::new_err(format!("bitmask {bits:#b} has bits beyond the {n} propositions")));
            }
            bits
        } else if valuation.is_instance_of::<PyString>() {
            return Err(PyTypeError::new_err("valuation: a set of proposition names or a bitmask, not a string"));
        } else {
            let mut bits = 0u64;
            for name in valuation.try_iter()? {
                let name: String = name?.extract()?;
                let p = self.dfa.prop_id(&name).ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "`{name}` is not a proposition of this DFA ({})",
                        self.dfa.propositions().join(", ")
                    ))
                })?;
                bits |= 1 << p.0;
            }
            bits
        };
        Ok(self.dfa.step(ltlf::StateId(state), letter).0)
    }

    /// Graphviz DOT.
    fn to_dot(&self) -> String {
        self.dfa.to_dot()
    }

    /// JSON, as `adviser dfa --json-out` writes it.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.dfa.to_json()).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!("Dfa(states={}, propositions={:?})", self.dfa.num_states(), self.dfa.propositions())
    }
}
