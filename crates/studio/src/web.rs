//! The studio wasm's entry points for the page's JavaScript: each takes
//! and gives text (the JSON of [`crate::report::synthesize_report`] and
//! [`crate::check_formula`]); times come from the page's `performance.now()`.

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::wasm_bindgen;

/// The page's clock in milliseconds: `performance.now()` (fractions of a
/// millisecond), or `Date.now()` where there is no `performance`.
fn now_ms() -> f64 {
    let global = js_sys::global();
    let performance = js_sys::Reflect::get(&global, &"performance".into()).ok();
    performance
        .and_then(|p| {
            let now: js_sys::Function = js_sys::Reflect::get(&p, &"now".into()).ok()?.dyn_into().ok()?;
            now.call0(&p).ok()?.as_f64()
        })
        .unwrap_or_else(js_sys::Date::now)
}

/// Synthesize a scenario (TOML text) named `file` in messages: the report's JSON.
#[wasm_bindgen]
pub fn synthesize(src: &str, file: &str) -> String {
    let mut clock = now_ms;
    crate::report::synthesize_report(src, file, crate::report::MAX_STATES, &mut clock).to_string()
}

/// Check an LTLf formula on its own: the answer's JSON.
#[wasm_bindgen]
pub fn check_formula(src: &str) -> String {
    crate::report::check_formula(src).to_string()
}

/// A kitchen from the editor (JSON) as its scenario file and parts: the answer's JSON.
#[wasm_bindgen]
pub fn draft(json: &str) -> String {
    crate::report::draft_report(json).to_string()
}

/// An ingredient's picture (the game's), as SVG.
#[wasm_bindgen]
pub fn ingredient_icon(name: &str) -> String {
    crate::report::ingredient_icon(name)
}

/// The tables' advice previewed over a simulated session, per condition: the answer's JSON.
#[wasm_bindgen]
pub fn preview(tables_json: &str, bot: &str, seed: u32, steps: u32) -> String {
    crate::preview::preview(tables_json, bot, u64::from(seed), steps).to_string()
}

/// A play-test in the page (see [`crate::play::PlayTest`]): human 1 by the
/// keys, the other humans by simulated participants.
#[wasm_bindgen]
pub struct Play(crate::play::PlayTest);

#[wasm_bindgen]
impl Play {
    /// A play-test of the tables (JSON) in `condition`; the other humans
    /// played by `bot`. Throws the reason as a string when it cannot start.
    #[wasm_bindgen(constructor)]
    pub fn new(tables_json: &str, condition: &str, bot: &str, seed: u32) -> Result<Play, String> {
        crate::play::PlayTest::new(tables_json, condition, bot, u64::from(seed)).map(Play)
    }

    /// The kitchen's map: the answer's JSON.
    pub fn board(&self) -> String {
        self.0.board().to_string()
    }

    /// What the screen shows now: the answer's JSON.
    pub fn view(&self) -> String {
        self.0.view().to_string()
    }

    /// Human 1 presses `key` at `time_ms` since the start; whether a step happened.
    pub fn press(&mut self, key: &str, time_ms: f64) -> Result<bool, String> {
        self.0.press(key, time_ms)
    }

    /// Steps taken.
    pub fn steps(&self) -> u32 {
        self.0.steps()
    }

    /// The log so far (JSON lines, with its end line), for `adviser replay`.
    pub fn log(&self) -> String {
        self.0.log_jsonl()
    }
}
