//! Conversions between Rust values and Python objects: serde values as plain
//! Python objects, and condition and input names.

use kitchen::Condition;
use kitchen::crowd::{Duty, Priority};
use layout::{Dir, HumanInput};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

/// A `serde_json::Value` as plain Python objects (dict, list, str, int, float, bool, None).
pub(crate) fn to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
    Ok(match v {
        serde_json::Value::Null => py.None(),
        serde_json::Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        serde_json::Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any().unbind()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any().unbind()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind()
            }
        }
        serde_json::Value::String(s) => PyString::new(py, s).into_any().unbind(),
        serde_json::Value::Array(a) => {
            let items = a.iter().map(|x| to_py(py, x)).collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        serde_json::Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

pub(crate) fn ser<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<PyObject> {
    let value = serde_json::to_value(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    to_py(py, &value)
}

pub(crate) fn condition_of(name: &str) -> PyResult<Condition> {
    name.parse::<Condition>().map_err(|e| PyValueError::new_err(e.to_string()))
}

pub(crate) fn input_of(name: &str) -> PyResult<HumanInput> {
    Ok(match name {
        "up" => HumanInput::Key(Dir::Up),
        "down" => HumanInput::Key(Dir::Down),
        "left" => HumanInput::Key(Dir::Left),
        "right" => HumanInput::Key(Dir::Right),
        "wait" => HumanInput::Wait,
        other => {
            return Err(PyValueError::new_err(format!("input `{other}`: expected up, down, left, right or wait")));
        }
    })
}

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
