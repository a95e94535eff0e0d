//! The exceptions the module raises, and the errors of the crates turned
//! into them with their attributes (position, caret, field).

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

create_exception!(
    _adviser,
    FormulaError,
    PyValueError,
    "An LTLf formula that does not parse: `line`, `column` (1-based), `message`, and `caret` (the line with a caret under the fault)."
);
create_exception!(
    _adviser,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be used: `file`, `line`, `column` (1-based; 0 when the error is about the whole scenario) and `message`."
);
create_exception!(
    _adviser,
    TablesError,
    PyValueError,
    "Tables that cannot be read: not tables JSON, another format version, or a content hash that does not match."
);
create_exception!(
    _adviser,
    LogError,
    PyValueError,
    "A session log that cannot be read or does not belong to the tables."
);
create_exception!(
    _adviser,
    ReplayMismatch,
    PyException,
    "A replayed step differs from the log: `step`, `field`, `expected` (the log's value) and `found` (the replay's)."
);

pub(crate) fn with_attrs(py: Python<'_>, err: PyErr, attrs: &[(&str, PyObject)]) -> PyErr {
    let value = err.value(py);
    for (k, v) in attrs {
        let _ = value.setattr(*k, v);
    }
    err
}

pub(crate) fn formula_error(py: Python<'_>, e: &ltlf::ParseError, src: &str) -> PyErr {
    let (line, column) = e.line_column(src);
    let caret = e.render(src);
    let err = FormulaError::new_err(caret.clone());
    let attrs = [
        ("line", line.into_pyobject(py).map(|x| x.into_any().unbind()).unwrap_or_else(|_| py.None())),
        ("column", column.into_pyobject(py).map(|x| x.into_any().unbind()).unwrap_or_else(|_| py.None())),
        ("message", PyString::new(py, &e.kind.to_string()).into_any().unbind()),
        ("caret", PyString::new(py, &caret).into_any().unbind()),
    ];
    with_attrs(py, err, &attrs)
}

pub(crate) fn scenario_error(py: Python<'_>, e: &layout::ScenarioError, file: &str, src: &str) -> PyErr {
    let (line, column) = if e.span.is_some() { e.line_column(src) } else { (0, 0) };
    let err = ScenarioError::new_err(e.render(file, src));
    let attrs = [
        ("file", PyString::new(py, file).into_any().unbind()),
        ("line", line.into_pyobject(py).map(|x| x.into_any().unbind()).unwrap_or_else(|_| py.None())),
        ("column", column.into_pyobject(py).map(|x| x.into_any().unbind()).unwrap_or_else(|_| py.None())),
        ("message", PyString::new(py, &e.message).into_any().unbind()),
    ];
    with_attrs(py, err, &attrs)
}
