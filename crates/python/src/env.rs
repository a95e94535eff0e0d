//! `KitchenCore`: the stepping core of the Gymnasium environments (flat
//! integer observations, batched steps with the GIL released).

use std::sync::Arc;

use kitchen::{Condition, Kitchen, Options, Session};
use layout::{Dir, HumanInput, HumanMove, Target};
use numpy::{PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::condition_of;
use crate::tables::PyTables;

/// The Gymnasium environments' core: one kitchen session per environment,
/// stepped without step records, observations written into NumPy arrays.
///
/// Observation layout (int64), per environment: human x, y, reach; robot x,
/// y, reach (reach: 0 none, 1 plate, 2 + t tray t); human inventory (one per
/// tray); robot inventory (one per tray); forbidden (one per human
/// proposition); encouraged (one per human proposition); the advised move
/// (0 up, 1 down, 2 left, 3 right, 4 wait, 5 none).
#[pyclass(module = "adviser._adviser", name = "KitchenCore")]
pub(crate) struct KitchenCore {
    kitchen: Arc<Kitchen>,
    condition: Condition,
    options: Options,
    envs: Vec<Session>,
    /// Steps since the last reset, per environment.
    elapsed: Vec<u32>,
    max_steps: u32,
    penalty: f64,
}

pub(crate) const ACTIONS: [HumanInput; 5] = [
    HumanInput::Key(Dir::Up),
    HumanInput::Key(Dir::Down),
    HumanInput::Key(Dir::Left),
    HumanInput::Key(Dir::Right),
    HumanInput::Wait,
];

pub(crate) fn reach_code(r: Option<Target>) -> i64 {
    match r {
        None => 0,
        Some(Target::Plate) => 1,
        Some(Target::Tray(t)) => 2 + t.0 as i64,
    }
}

pub(crate) fn move_code(m: Option<HumanMove>) -> i64 {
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

pub(crate) fn width(kitchen: &Kitchen) -> usize {
    6 + 2 * kitchen.layout().trays.len() + 2 * kitchen.tables().propositions.human.len() + 1
}

/// Write session `s`'s observation (the layout of [`KitchenCore`]) into `out`.
pub(crate) fn observe_into(kitchen: &Kitchen, s: &Session, out: &mut [i64]) {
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
        let condition = condition_of(condition)?;
        let kitchen = tables.kitchen_for(condition)?;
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
/// A cell without an actor as text: `#` wall, `.` floor, the tray's
/// ingredient's initial, `p` a plate.
pub(crate) fn cell_char(layout: &layout::Layout, p: layout::Pos) -> char {
    match layout.cell(p) {
        Some(layout::Cell::Tray(t)) => {
            layout.trays[t.0 as usize].ingredient.chars().next().map_or('T', |c| c.to_ascii_uppercase())
        }
        Some(layout::Cell::Plate(_)) => 'p',
        Some(layout::Cell::Floor(_)) => '.',
        _ => '#',
    }
}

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
                cell_char(layout, p)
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
        kitchen::Advice::Light { forbidden, encouraged } => {
            format!("glows: {:?}, pulses: {:?}", forbidden, encouraged)
        }
        kitchen::Advice::Sound { warn, call } => format!("buzz: {:?}, call: {:?}", warn, call),
        kitchen::Advice::NextMove { human_move } => format!("next move: {human_move:?}"),
    };
    out.push_str(&format!("advice: {advice}\n"));
    out
}
