//! `adviser.Tables` and synthesis: the shipped scenarios, `synthesize`, and
//! the tables' queries.

use std::sync::Arc;

use kitchen::Kitchen;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::convert::to_py;
use crate::errors::{TablesError, scenario_error};

/// Synthesized advice tables.
#[pyclass(module = "adviser._adviser", name = "Tables", frozen)]
pub(crate) struct PyTables {
    tables: Arc<synthesis::Tables>,
    kitchen: Option<Arc<Kitchen>>,
    /// With several humans (then `kitchen` is `None`).
    crowd: Option<Arc<kitchen::Crowd>>,
    summary: serde_json::Value,
}

pub(crate) fn tables_of(
    tables: synthesis::Tables,
    run: Option<serde_json::Map<String, serde_json::Value>>,
    timings: Option<serde_json::Map<String, serde_json::Value>>,
) -> PyResult<PyTables> {
    let mut summary = serde_json::Map::new();
    summary.insert("scenario".into(), serde_json::Value::String(tables.scenario.id.clone()));
    if let serde_json::Value::Object(m) =
        serde_json::to_value(&tables.summary).map_err(|e| PyValueError::new_err(e.to_string()))?
    {
        summary.extend(m);
    }
    summary.insert("content_hash".into(), serde_json::Value::String(tables.content_hash.clone()));
    summary.extend(run.unwrap_or_default());
    if let Some(t) = timings {
        summary.insert("timings_ms".into(), serde_json::Value::Object(t));
    }
    if let Some(h) = &tables.humans {
        summary.insert("humans".into(), h.report_json());
    }
    let err = |e: kitchen::KitchenError| TablesError::new_err(e.to_string());
    let (kitchen, crowd) = match (&tables.kitchen, &tables.humans) {
        (Some(_), None) => (Some(Arc::new(Kitchen::new(tables.clone()).map_err(err)?)), None),
        (Some(_), Some(_)) => {
            let k = Arc::new(Kitchen::with_humans(tables.clone()).map_err(err)?);
            (None, Some(Arc::new(kitchen::Crowd::new(k).map_err(err)?)))
        }
        (None, _) => (None, None),
    };
    Ok(PyTables { tables: Arc::new(tables), kitchen, crowd, summary: serde_json::Value::Object(summary) })
}

impl PyTables {
    pub(crate) fn kitchen(&self) -> PyResult<Arc<Kitchen>> {
        self.kitchen.clone().ok_or_else(|| match &self.crowd {
            Some(c) => PyValueError::new_err(format!(
                "scenario `{}` is a kitchen for {} humans: use CrowdSession or simulate_crowd",
                self.tables.scenario.id,
                c.num_humans()
            )),
            None => PyValueError::new_err(format!(
                "scenario `{}` has no kitchen layout: no sessions",
                self.tables.scenario.id
            )),
        })
    }

    /// [`PyTables::kitchen`] for sessions under `condition`, refused when the
    /// tables do not hold its advice (next-move without a NextMove plan).
    pub(crate) fn kitchen_for(&self, condition: kitchen::Condition) -> PyResult<Arc<Kitchen>> {
        let k = self.kitchen()?;
        k.supports(condition).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(k)
    }

    /// The index for sessions of several humans (one human's kitchen: indexed now).
    pub(crate) fn crowd(&self) -> PyResult<Arc<kitchen::Crowd>> {
        if let Some(c) = &self.crowd {
            return Ok(c.clone());
        }
        let k = Kitchen::with_humans((*self.tables).clone()).map_err(|e| PyValueError::new_err(e.to_string()))?;
        kitchen::Crowd::new(Arc::new(k)).map(Arc::new).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

#[pymethods]
impl PyTables {
    /// Read tables JSON (as `to_json` or `adviser synth -o` wrote it); checks
    /// format, version and content hash. Raises `TablesError`.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyTables> {
        let t = synthesis::Tables::from_json(text).map_err(|e| TablesError::new_err(e.to_string()))?;
        tables_of(t, None, None)
    }

    /// The dict `adviser synth --json` prints (with `timings_ms` when synthesized here).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.summary)
    }

    /// `fnv1a64:<hex>` of the tables.
    #[getter]
    fn content_hash(&self) -> String {
        self.tables.content_hash.clone()
    }

    /// The scenario id.
    #[getter]
    fn scenario(&self) -> String {
        self.tables.scenario.id.clone()
    }

    /// Number of humans in the kitchen (1 without one).
    #[getter]
    fn humans(&self) -> usize {
        self.tables.kitchen.as_ref().map_or(1, |k| k.layout.num_humans())
    }

    /// The human's propositions (bit `i` of advice masks is `human_propositions[i]`).
    #[getter]
    fn human_propositions(&self) -> Vec<String> {
        self.tables.propositions.human.clone()
    }

    /// The tables as compact JSON (byte-identical to `adviser synth -o`).
    fn to_json(&self) -> String {
        self.tables.to_json()
    }

    /// The robot's strategy in `(robot_state, dfa_state)`: `{"action", "name",
    /// "guarantee"}`, or `None` if that state is not in the game.
    fn strategy(&self, py: Python<'_>, robot_state: u32, dfa_state: u32) -> PyResult<PyObject> {
        let t = &self.tables;
        let Ok(i) = t.strategy.binary_search_by_key(&(robot_state, dfa_state), |e| (e.robot, e.dfa)) else {
            return Ok(py.None());
        };
        let e = &t.strategy[i];
        let name = t.robot.states[e.robot as usize].actions[e.action as usize].name.clone();
        let v = serde_json::json!({"action": e.action, "name": name, "guarantee": e.guarantee});
        to_py(py, &v)
    }

    /// The advice when the robot takes its strategy's action in `(robot_state,
    /// dfa_state)`: `{"action", "forbidden", "encouraged"}`, the covers as
    /// lists of `{"pos": [...], "neg": [...]}`; `None` when nothing is advised.
    fn advice(&self, py: Python<'_>, robot_state: u32, dfa_state: u32) -> PyResult<PyObject> {
        let t = &self.tables;
        let Ok(i) = t.strategy.binary_search_by_key(&(robot_state, dfa_state), |e| (e.robot, e.dfa)) else {
            return Ok(py.None());
        };
        let action = t.strategy[i].action;
        let Ok(j) = t.advice.binary_search_by_key(&(robot_state, action, dfa_state), |a| (a.robot, a.action, a.dfa))
        else {
            return Ok(py.None());
        };
        let a = &t.advice[j];
        let v = serde_json::json!({"action": action, "forbidden": a.forbidden, "encouraged": a.encouraged});
        to_py(py, &v)
    }

    fn __repr__(&self) -> String {
        format!("Tables(scenario={:?}, content_hash={:?})", self.tables.scenario.id, self.tables.content_hash)
    }
}

/// The shipped scenarios, by id, as TOML text.
const SHIPPED: [(&str, &str); 5] = [
    ("burger-study", include_str!("../../../assets/scenarios/burger-study.toml")),
    ("burger-duo", include_str!("../../../assets/scenarios/burger-duo.toml")),
    ("burger-slippery", include_str!("../../../assets/scenarios/burger-slippery.toml")),
    ("sandwich-3", include_str!("../../../assets/scenarios/sandwich-3.toml")),
    ("door-mdp", include_str!("../../../assets/scenarios/door-mdp.toml")),
];

/// The ids of the shipped scenarios.
#[pyfunction]
pub(crate) fn scenarios() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.0).collect()
}

/// The TOML text of a shipped scenario.
#[pyfunction]
pub(crate) fn scenario_text(name: &str) -> PyResult<&'static str> {
    SHIPPED.iter().find(|s| s.0 == name).map(|s| s.1).ok_or_else(|| {
        PyValueError::new_err(format!("no shipped scenario `{name}` (shipped: {})", scenarios().join(", ")))
    })
}

/// Synthesize tables from a scenario: a path (str or os.PathLike), a shipped
/// scenario's id, or the TOML text itself. Raises `ScenarioError`.
#[pyfunction]
pub(crate) fn synthesize(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<PyTables> {
    let (file, src) = if scenario.is_instance_of::<PyString>() {
        let text: String = scenario.extract()?;
        if let Some((id, toml)) = SHIPPED.iter().find(|s| s.0 == text) {
            (format!("{id}.toml"), toml.to_string())
        } else if !text.contains('\n') && !text.contains('=') {
            let src = std::fs::read_to_string(&text)
                .map_err(|e| PyValueError::new_err(format!("cannot read scenario {text}: {e}")))?;
            (text, src)
        } else {
            ("<scenario>".to_string(), text)
        }
    } else {
        let path: std::path::PathBuf = scenario.extract()?;
        let src = std::fs::read_to_string(&path)
            .map_err(|e| PyValueError::new_err(format!("cannot read scenario {}: {e}", path.display())))?;
        (path.display().to_string(), src)
    };
    let started = std::time::Instant::now();
    let parsed = layout::parse_scenario(&src).map_err(|e| scenario_error(py, &e, &file, &src))?;
    let mut marks: Vec<(&'static str, f64)> = Vec::new();
    let result = py.allow_threads(|| {
        let mut last = started;
        synthesis::synthesize_timed(&parsed, &synthesis::Options::default(), &mut |phase| {
            let now = std::time::Instant::now();
            marks.push((phase, (now - last).as_secs_f64() * 1e3));
            last = now;
        })
    });
    let total = started.elapsed().as_secs_f64() * 1e3;
    let out = result.map_err(|e| {
        let err = match &e {
            synthesis::SynthError::Formula { error, offset } => layout::ScenarioError::at(
                offset + error.span.start..offset + error.span.end.max(error.span.start + 1),
                format!("in the formula: {}", error.kind),
            ),
            other => match other.offset() {
                Some(at) => layout::ScenarioError::at(at..at + 1, other.to_string()),
                None => layout::ScenarioError::whole(other.to_string()),
            },
        };
        scenario_error(py, &err, &file, &src)
    })?;
    let mut timings = serde_json::Map::new();
    for phase in synthesis::PHASES {
        let ms: f64 = marks.iter().filter(|m| m.0 == phase).map(|m| m.1).sum();
        timings.insert(phase.to_string(), serde_json::json!(ms));
    }
    timings.insert("total".to_string(), serde_json::json!(total));
    // What the run did, as `adviser synth --json` reports it.
    let mut run = serde_json::Map::new();
    run.insert("valuation_classes".into(), serde_json::json!(out.game.groups.len()));
    run.insert("valuation_cubes".into(), serde_json::json!(out.game.class_cubes));
    run.insert("fairness_checks".into(), serde_json::json!(out.fairness.checks));
    tables_of(out.tables, Some(run), Some(timings))
}
