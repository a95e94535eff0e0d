//! The Python binding (`adviser._adviser`): LTLf to DFA, synthesis, kitchen
//! sessions, replay and simulation from the same Rust crates as the command
//! line, and the stepping core of the Gymnasium environments. No rule lives
//! here: every function converts arguments, calls a crate, converts back.

use std::sync::Arc;

use kitchen::{BotKind, Condition, Kitchen, Log, LogEnd, Options, Session, StepOutcome};
use layout::{Dir, HumanInput, HumanMove, Target};
use numpy::{PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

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

/// A `serde_json::Value` as plain Python objects (dict, list, str, int, float, bool, None).
fn to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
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

fn ser<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<PyObject> {
    let value = serde_json::to_value(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    to_py(py, &value)
}

fn with_attrs(py: Python<'_>, err: PyErr, attrs: &[(&str, PyObject)]) -> PyErr {
    let value = err.value(py);
    for (k, v) in attrs {
        let _ = value.setattr(*k, v);
    }
    err
}

fn formula_error(py: Python<'_>, e: &ltlf::ParseError, src: &str) -> PyErr {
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

fn scenario_error(py: Python<'_>, e: &layout::ScenarioError, file: &str, src: &str) -> PyErr {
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

/// A minimal DFA of an LTLf formula.
#[pyclass(module = "adviser._adviser", name = "Dfa", frozen)]
struct PyDfa {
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

/// Synthesized advice tables.
#[pyclass(module = "adviser._adviser", name = "Tables", frozen)]
struct PyTables {
    tables: Arc<synthesis::Tables>,
    kitchen: Option<Arc<Kitchen>>,
    summary: serde_json::Value,
}

fn tables_of(
    tables: synthesis::Tables,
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
    if let Some(t) = timings {
        summary.insert("timings_ms".into(), serde_json::Value::Object(t));
    }
    let kitchen = match tables.kitchen {
        Some(_) => Some(Arc::new(Kitchen::new(tables.clone()).map_err(|e| TablesError::new_err(e.to_string()))?)),
        None => None,
    };
    Ok(PyTables { tables: Arc::new(tables), kitchen, summary: serde_json::Value::Object(summary) })
}

impl PyTables {
    fn kitchen(&self) -> PyResult<Arc<Kitchen>> {
        self.kitchen.clone().ok_or_else(|| {
            PyValueError::new_err(format!("scenario `{}` has no kitchen layout: no sessions", self.tables.scenario.id))
        })
    }
}

#[pymethods]
impl PyTables {
    /// Read tables JSON (as `to_json` or `adviser synth -o` wrote it); checks
    /// format, version and content hash. Raises `TablesError`.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyTables> {
        let t = synthesis::Tables::from_json(text).map_err(|e| TablesError::new_err(e.to_string()))?;
        tables_of(t, None)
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
const SHIPPED: [(&str, &str); 4] = [
    ("burger-study", include_str!("../../../assets/scenarios/burger-study.toml")),
    ("burger-slippery", include_str!("../../../assets/scenarios/burger-slippery.toml")),
    ("sandwich-3", include_str!("../../../assets/scenarios/sandwich-3.toml")),
    ("door-mdp", include_str!("../../../assets/scenarios/door-mdp.toml")),
];

/// The ids of the shipped scenarios.
#[pyfunction]
fn scenarios() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.0).collect()
}

/// The TOML text of a shipped scenario.
#[pyfunction]
fn scenario_text(name: &str) -> PyResult<&'static str> {
    SHIPPED.iter().find(|s| s.0 == name).map(|s| s.1).ok_or_else(|| {
        PyValueError::new_err(format!("no shipped scenario `{name}` (shipped: {})", scenarios().join(", ")))
    })
}

/// Synthesize tables from a scenario: a path (str or os.PathLike), a shipped
/// scenario's id, or the TOML text itself. Raises `ScenarioError`.
#[pyfunction]
fn synthesize(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<PyTables> {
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
    tables_of(out.tables, Some(timings))
}

fn condition_of(name: &str) -> PyResult<Condition> {
    name.parse::<Condition>().map_err(|e| PyValueError::new_err(e.to_string()))
}

fn input_of(name: &str) -> PyResult<HumanInput> {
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

/// One participant's session in a kitchen, stepped from Python.
#[pyclass(module = "adviser._adviser", name = "Session")]
struct PySession {
    session: Session,
    log: Log,
}

#[pymethods]
impl PySession {
    /// A session of `tables` under `condition` (`least-limiting`, `next-move`,
    /// `no-advice`, `text`) with generator `seed`. Options: `step_ms`,
    /// `fade_ms`, `duration_s`, `reset_on_violation`, `violation` (`study` or
    /// `collision-only`), `participant_id`.
    #[new]
    #[pyo3(signature = (tables, condition, seed, *, step_ms=None, fade_ms=None, duration_s=None, reset_on_violation=None, violation=None, participant_id=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        tables: &PyTables,
        condition: &str,
        seed: u64,
        step_ms: Option<u32>,
        fade_ms: Option<u32>,
        duration_s: Option<u32>,
        reset_on_violation: Option<bool>,
        violation: Option<&str>,
        participant_id: Option<&str>,
    ) -> PyResult<PySession> {
        let mut o = Options::default();
        o.step_ms = step_ms.unwrap_or(o.step_ms);
        o.fade_ms = fade_ms.unwrap_or(o.fade_ms);
        o.duration_s = duration_s.unwrap_or(o.duration_s);
        o.reset_on_violation = reset_on_violation.unwrap_or(o.reset_on_violation);
        o.violation = match violation.unwrap_or("study") {
            "study" => kitchen::ViolationRule::Study,
            "collision-only" => kitchen::ViolationRule::CollisionOnly,
            other => {
                return Err(PyValueError::new_err(format!("violation `{other}`: expected study or collision-only")));
            }
        };
        if o.step_ms == 0 {
            return Err(PyValueError::new_err("step_ms must be positive"));
        }
        let session = Session::new(tables.kitchen()?, condition_of(condition)?, seed, o);
        let log = Log::new(&session, seed, participant_id.unwrap_or("python"));
        Ok(PySession { session, log })
    }

    /// One step with the participant's input (`up`, `down`, `left`, `right`,
    /// `wait`; while the human reaches into something, any input is the
    /// automatic withdrawal). Returns the step record as a dict, or `None` if
    /// the move is not possible (nothing happens).
    fn step(&mut self, py: Python<'_>, input: &str) -> PyResult<PyObject> {
        let mut input = input_of(input)?;
        if self.session.state().human.reach.is_some() {
            input = HumanInput::None;
        }
        let t = self.log.steps.len() as f64 * self.session.options().step_ms as f64;
        match self.session.step_at(input, Some(t)) {
            StepOutcome::Stepped(r) => {
                let out = ser(py, &*r)?;
                self.log.steps.push(*r);
                Ok(out)
            }
            StepOutcome::Ignored => Ok(py.None()),
        }
    }

    /// What the participant sees now (the game's view) as a dict.
    fn view(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.session.view())
    }

    /// The session log so far as JSON lines (with an end line).
    fn log(&self) -> String {
        let mut log = self.log.clone();
        let n = log.steps.len() as u32;
        log.end = Some(LogEnd::new(n as f64 * self.session.options().step_ms as f64, n));
        log.to_jsonl()
    }

    /// The per-participant result of the session so far.
    fn result(&self, py: Python<'_>) -> PyResult<PyObject> {
        ser(py, &self.log.result())
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> u32 {
        self.session.state().counters.steps
    }
}

/// Replay a session log against `tables`; returns the result dict or raises
/// `ReplayMismatch` (a step differs) or `LogError`.
#[pyfunction]
fn replay(py: Python<'_>, log_text: &str, tables: &PyTables) -> PyResult<PyObject> {
    let log = Log::from_jsonl(log_text).map_err(|e| LogError::new_err(e.to_string()))?;
    let k = tables.kitchen()?;
    match py.allow_threads(|| kitchen::replay(&k, &log)) {
        Ok(_) => ser(py, &log.result()),
        Err(kitchen::LogError::Divergence { step, field, expected, found }) => {
            let err = ReplayMismatch::new_err(format!(
                "step {step}: `{field}` differs: the log says {expected}, the replay gives {found}"
            ));
            let attrs = [
                ("step", step.into_pyobject(py)?.into_any().unbind()),
                ("field", PyString::new(py, &field).into_any().unbind()),
                ("expected", PyString::new(py, &expected).into_any().unbind()),
                ("found", PyString::new(py, &found).into_any().unbind()),
            ];
            Err(with_attrs(py, err, &attrs))
        }
        Err(e) => Err(LogError::new_err(e.to_string())),
    }
}

/// Simulated participants, as `adviser simulate` runs them (same seeds, same
/// ids, same rows): a list of dicts.
#[pyfunction]
#[pyo3(signature = (tables, condition, bot, participants, seed, *, steps=None))]
fn simulate(
    py: Python<'_>,
    tables: &PyTables,
    condition: &str,
    bot: &str,
    participants: u32,
    seed: u64,
    steps: Option<u32>,
) -> PyResult<PyObject> {
    let k = tables.kitchen()?;
    let condition = condition_of(condition)?;
    let bot: BotKind = bot.parse().map_err(|e: kitchen::UnknownBot| PyValueError::new_err(e.to_string()))?;
    let opts = Options::default();
    let steps = steps.unwrap_or_else(|| opts.max_steps());
    let rows = py.allow_threads(|| {
        let seeds: Vec<u64> = (0..participants).map(|i| kitchen::participant_seed(seed, i as u64)).collect();
        let ids = kitchen::participant_ids(&seeds);
        seeds
            .iter()
            .zip(ids)
            .map(|(&s, id)| {
                let r = kitchen::simulate(&k, condition, bot, s, &id, steps, opts).result();
                serde_json::json!({
                    "participant_id": r.participant_id,
                    "adviser_mode": r.condition.name(),
                    "steps_taken": r.steps_taken,
                    "safety_violated": r.violations,
                    "human_burgers": r.human_burgers,
                    "robot_burgers": r.robot_burgers,
                    "collisions": r.collisions,
                    "advice_shown": r.advice_shown,
                    "advice_followed": r.advice_followed,
                    "duration_ms": r.duration_ms,
                    "pauses": r.pauses,
                    "paused_ms": r.paused_ms,
                    "bot": bot.to_string(),
                    "seed": s,
                })
            })
            .collect::<Vec<_>>()
    });
    to_py(py, &serde_json::Value::Array(rows))
}

/// The Gymnasium environments' core: one kitchen session per environment,
/// stepped without step records, observations written into NumPy arrays.
///
/// Observation layout (int64), per environment: human x, y, reach; robot x,
/// y, reach (reach: 0 none, 1 plate, 2 + t tray t); human inventory (one per
/// tray); robot inventory (one per tray); forbidden (one per human
/// proposition); encouraged (one per human proposition); the advised move
/// (0 up, 1 down, 2 left, 3 right, 4 wait, 5 none).
#[pyclass(module = "adviser._adviser", name = "KitchenCore")]
struct KitchenCore {
    kitchen: Arc<Kitchen>,
    condition: Condition,
    options: Options,
    envs: Vec<Session>,
    /// Steps since the last reset, per environment.
    elapsed: Vec<u32>,
    max_steps: u32,
    penalty: f64,
}

const ACTIONS: [HumanInput; 5] = [
    HumanInput::Key(Dir::Up),
    HumanInput::Key(Dir::Down),
    HumanInput::Key(Dir::Left),
    HumanInput::Key(Dir::Right),
    HumanInput::Wait,
];

fn reach_code(r: Option<Target>) -> i64 {
    match r {
        None => 0,
        Some(Target::Plate) => 1,
        Some(Target::Tray(t)) => 2 + t.0 as i64,
    }
}

fn move_code(m: Option<HumanMove>) -> i64 {
    match m {
        Some(HumanMove::Move(d) | HumanMove::Reach(d)) => match d {
            Dir::Up => 0,
            Dir::Down => 1,
            Dir::Left => 2,
            Dir::Right => 3,
        },
        Some(HumanMove::Wait) => 4,
        Some(HumanMove::Withdraw) | None => 5,
    }
}

impl KitchenCore {
    fn width(&self) -> usize {
        width(&self.kitchen)
    }
}

fn width(kitchen: &Kitchen) -> usize {
    6 + 2 * kitchen.layout().trays.len() + 2 * kitchen.tables().propositions.human.len() + 1
}

/// Write session `s`'s observation (the layout of [`KitchenCore`]) into `out`.
fn observe_into(kitchen: &Kitchen, s: &Session, out: &mut [i64]) {
    let st = s.state();
    let trays = kitchen.layout().trays.len();
    let h = kitchen.tables().propositions.human.len();
    let rp = kitchen.robot_pose(st.robot);
    out[0] = st.human.pos.x as i64;
    out[1] = st.human.pos.y as i64;
    out[2] = reach_code(st.human.reach);
    out[3] = rp.pos.x as i64;
    out[4] = rp.pos.y as i64;
    out[5] = reach_code(rp.reach);
    for t in 0..trays {
        out[6 + t] = i64::from(st.human_inventory.0 >> t & 1);
        out[6 + trays + t] = i64::from(st.robot_inventory.0 >> t & 1);
    }
    let m = s.advice_masks();
    let base = 6 + 2 * trays;
    for p in 0..h {
        out[base + p] = i64::from(m.forbidden >> p & 1);
        out[base + h + p] = i64::from(m.encouraged >> p & 1);
    }
    out[base + 2 * h] = move_code(m.next_move);
}

/// One step of a session with `action`: (reward, truncated).
fn step_env(s: &mut Session, elapsed: &mut u32, action: i64, max_steps: u32, penalty: f64) -> (f64, bool) {
    let input = if s.state().human.reach.is_some() { HumanInput::None } else { ACTIONS[action as usize] };
    // An impossible move (off the floor) is a wait.
    let r = s.step_fast(input).or_else(|| s.step_fast(HumanInput::Wait));
    *elapsed += 1;
    let reward = r.map_or(0.0, |r| f64::from(u8::from(r.human_burger)) - if r.violation { penalty } else { 0.0 });
    (reward, *elapsed >= max_steps)
}

#[pymethods]
impl KitchenCore {
    /// `num_envs` sessions of `tables` under `condition`, each episode
    /// `max_steps` long; a violation costs `violation_penalty`.
    #[new]
    #[pyo3(signature = (tables, condition, num_envs, max_steps, violation_penalty, reset_on_violation=true))]
    fn new(
        tables: &PyTables,
        condition: &str,
        num_envs: usize,
        max_steps: u32,
        violation_penalty: f64,
        reset_on_violation: bool,
    ) -> PyResult<KitchenCore> {
        if num_envs == 0 || max_steps == 0 {
            return Err(PyValueError::new_err("num_envs and max_steps must be positive"));
        }
        let kitchen = tables.kitchen()?;
        let condition = condition_of(condition)?;
        let options = Options { reset_on_violation, ..Options::default() };
        let envs = (0..num_envs).map(|i| Session::new(Arc::clone(&kitchen), condition, i as u64, options)).collect();
        Ok(KitchenCore {
            kitchen,
            condition,
            options,
            envs,
            elapsed: vec![0; num_envs],
            max_steps,
            penalty: violation_penalty,
        })
    }

    /// Length of one environment's observation vector.
    #[getter]
    fn observation_width(&self) -> usize {
        self.width()
    }

    /// (grid width, grid height, trays, human propositions).
    #[getter]
    fn dims(&self) -> (u32, u32, usize, usize) {
        let l = self.kitchen.layout();
        (l.width as u32, l.height as u32, l.trays.len(), self.kitchen.tables().propositions.human.len())
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Reset environment `i` with session seed `seed`; writes its observation into `obs`.
    fn reset(&mut self, i: usize, seed: u64, mut obs: PyReadwriteArray1<'_, i64>) -> PyResult<()> {
        if i >= self.envs.len() {
            return Err(PyValueError::new_err(format!("no environment {i}")));
        }
        self.envs[i] = Session::new(Arc::clone(&self.kitchen), self.condition, seed, self.options);
        self.elapsed[i] = 0;
        let out = obs.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if out.len() != self.width() {
            return Err(PyValueError::new_err(format!("obs has {} entries, expected {}", out.len(), self.width())));
        }
        observe_into(&self.kitchen, &self.envs[i], out);
        Ok(())
    }

    /// Step environment `i` with `action` (0 up, 1 down, 2 left, 3 right, 4
    /// wait); writes the observation; returns (reward, truncated).
    fn step(&mut self, i: usize, action: i64, mut obs: PyReadwriteArray1<'_, i64>) -> PyResult<(f64, bool)> {
        if i >= self.envs.len() || !(0..5).contains(&action) {
            return Err(PyValueError::new_err(format!("environment {i}, action {action}: out of range")));
        }
        let out = obs.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if out.len() != self.width() {
            return Err(PyValueError::new_err(format!("obs has {} entries, expected {}", out.len(), self.width())));
        }
        let r = step_env(&mut self.envs[i], &mut self.elapsed[i], action, self.max_steps, self.penalty);
        observe_into(&self.kitchen, &self.envs[i], out);
        Ok(r)
    }

    /// Step every environment at once (the GIL released; environments split
    /// over the machine's cores): `actions[i]` for environment `i`, whose
    /// observation row, reward and truncation go to `obs[i]`, `rewards[i]`,
    /// `truncated[i]`. An environment whose episode ended in the previous call
    /// (`done[i]`) is reset instead, with seed `seeds[i]` (Gymnasium's
    /// next-step autoreset); `done` is updated.
    #[allow(clippy::too_many_arguments)]
    fn step_all(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray1<'_, i64>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut done: PyReadwriteArray1<'_, bool>,
        mut obs: PyReadwriteArray2<'_, i64>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut truncated: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let w = self.width();
        let actions = actions.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let seeds = seeds.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let done = done.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let obs = obs.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let rewards = rewards.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let truncated = truncated.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if actions.len() != n
            || seeds.len() != n
            || done.len() != n
            || obs.len() != n * w
            || rewards.len() != n
            || truncated.len() != n
        {
            return Err(PyValueError::new_err(format!("arrays must have {n} rows (obs: {n} x {w})")));
        }
        if let Some(a) = actions.iter().find(|a| !(0..5).contains(*a)) {
            return Err(PyValueError::new_err(format!("action {a}: expected 0 to 4")));
        }
        let threads = std::thread::available_parallelism().map_or(1, |p| p.get()).min(n.div_ceil(256)).max(1);
        let chunk = n.div_ceil(threads);
        let kitchen = &*self.kitchen;
        let (condition, options, max_steps, penalty) = (self.condition, self.options, self.max_steps, self.penalty);
        let run = |envs: &mut [Session],
                   elapsed: &mut [u32],
                   acts: &[i64],
                   seeds: &[u64],
                   done: &mut [bool],
                   obs: &mut [i64],
                   rew: &mut [f64],
                   trunc: &mut [bool]| {
            for j in 0..envs.len() {
                if done[j] {
                    envs[j] = Session::new(Arc::clone(&self.kitchen), condition, seeds[j], options);
                    elapsed[j] = 0;
                    rew[j] = 0.0;
                    trunc[j] = false;
                    done[j] = false;
                } else {
                    let (r, t) = step_env(&mut envs[j], &mut elapsed[j], acts[j], max_steps, penalty);
                    rew[j] = r;
                    trunc[j] = t;
                    done[j] = t;
                }
                observe_into(kitchen, &envs[j], &mut obs[j * w..(j + 1) * w]);
            }
        };
        let envs = &mut self.envs;
        let elapsed = &mut self.elapsed;
        py.allow_threads(|| {
            std::thread::scope(|scope| {
                let parts = envs
                    .chunks_mut(chunk)
                    .zip(elapsed.chunks_mut(chunk))
                    .zip(actions.chunks(chunk))
                    .zip(seeds.chunks(chunk))
                    .zip(done.chunks_mut(chunk))
                    .zip(obs.chunks_mut(chunk * w))
                    .zip(rewards.chunks_mut(chunk))
                    .zip(truncated.chunks_mut(chunk));
                let mut handles = Vec::new();
                for (i, (((((((e, el), a), sd), dn), ob), rw), tr)) in parts.enumerate() {
                    if i + 1 == threads {
                        run(e, el, a, sd, dn, ob, rw, tr);
                    } else {
                        let run = &run;
                        handles.push(scope.spawn(move || run(e, el, a, sd, dn, ob, rw, tr)));
                    }
                }
                for h in handles {
                    let _ = h.join();
                }
            })
        });
        Ok(())
    }

    /// Write environment `i`'s observation into `obs` (without stepping).
    fn observe(&self, i: usize, mut obs: PyReadwriteArray1<'_, i64>) -> PyResult<()> {
        let out = obs.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if i >= self.envs.len() || out.len() != self.width() {
            return Err(PyValueError::new_err("environment or observation size out of range"));
        }
        observe_into(&self.kitchen, &self.envs[i], out);
        Ok(())
    }

    /// Environment `i` as text (the kitchen grid; `H` the human, `R` the robot).
    fn render(&self, i: usize) -> PyResult<String> {
        let s = self.envs.get(i).ok_or_else(|| PyValueError::new_err(format!("no environment {i}")))?;
        Ok(render_text(&self.kitchen, s))
    }
}

/// The kitchen as text, top row first: `#` wall, `.` floor, tray initials,
/// `p` plates, `H`/`R` the actors (lower-case while reaching), then the
/// counts and the advice.
fn render_text(kitchen: &Kitchen, s: &Session) -> String {
    let layout = kitchen.layout();
    let st = s.state();
    let rp = kitchen.robot_pose(st.robot);
    let mut out = String::new();
    for y in (0..layout.height).rev() {
        for x in 0..layout.width {
            let p = layout::Pos::new(x, y);
            let c = if st.human.pos == p {
                if st.human.reach.is_some() { 'h' } else { 'H' }
            } else if rp.pos == p {
                if rp.reach.is_some() { 'r' } else { 'R' }
            } else {
                match layout.cell(p) {
                    Some(layout::Cell::Tray(t)) => {
                        layout.trays[t.0 as usize].ingredient.chars().next().map_or('T', |c| c.to_ascii_uppercase())
                    }
                    Some(layout::Cell::Plate(_)) => 'p',
                    Some(layout::Cell::Floor(_)) => '.',
                    _ => '#',
                }
            };
            out.push(c);
        }
        out.push('\n');
    }
    let c = &st.counters;
    out.push_str(&format!(
        "step {} | burgers: human {}, robot {} | violations {}\n",
        c.steps, c.human_burgers, c.robot_burgers, c.violations
    ));
    let advice = match s.advice() {
        kitchen::Advice::None => "none".to_string(),
        kitchen::Advice::LeastLimiting { forbidden, encouraged } => {
            format!("don't: {:?}, help: {:?}", forbidden, encouraged)
        }
        kitchen::Advice::Text { sentence, .. } => sentence,
        kitchen::Advice::NextMove { human_move } => format!("next move: {human_move:?}"),
    };
    out.push_str(&format!("advice: {advice}\n"));
    out
}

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
    m.add_class::<KitchenCore>()?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_text, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
