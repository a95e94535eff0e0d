//! Integration tests of the kitchen crate: the guarantee with simulated
//! participants, replay and golden logs, and the study's rules.

mod guarantee;
mod replay;
mod rules;

use std::sync::{Arc, OnceLock};

use kitchen::Kitchen;

fn build(name: &str) -> Arc<Kitchen> {
    let path = format!("{}/../../assets/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(path).unwrap();
    let scenario = layout::parse_scenario(&src).unwrap();
    let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
    Arc::new(Kitchen::new(tables).unwrap())
}

/// The study kitchen, synthesized once per test binary.
pub fn study() -> Arc<Kitchen> {
    static K: OnceLock<Arc<Kitchen>> = OnceLock::new();
    K.get_or_init(|| build("burger-study")).clone()
}

/// The slippery study kitchen (robot moves fail with probability 0.1).
pub fn slippery() -> Arc<Kitchen> {
    static K: OnceLock<Arc<Kitchen>> = OnceLock::new();
    K.get_or_init(|| build("burger-slippery")).clone()
}

/// The three-ingredient kitchen.
pub fn sandwich() -> Arc<Kitchen> {
    static K: OnceLock<Arc<Kitchen>> = OnceLock::new();
    K.get_or_init(|| build("sandwich-3")).clone()
}
