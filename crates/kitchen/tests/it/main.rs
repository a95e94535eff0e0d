//! Integration tests of the kitchen crate: the guarantee with simulated
//! participants, replay and golden logs, and the study's rules.

mod bounded;
mod crowd;
mod crowd_next;
mod guarantee;
mod languages;
mod replay;
mod rules;
mod signals;

use std::sync::{Arc, OnceLock};

use kitchen::Kitchen;

fn source(name: &str) -> String {
    let path = format!("{}/../../assets/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).unwrap()
}

fn build(name: &str) -> Arc<Kitchen> {
    build_from(&source(name))
}

fn build_from(src: &str) -> Arc<Kitchen> {
    let scenario = layout::parse_scenario(src).unwrap();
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

/// The study kitchen where half the robot's moves and a fifth of its reaches
/// fail: NextMove advice must re-plan all the time.
pub fn very_slippery() -> Arc<Kitchen> {
    static K: OnceLock<Arc<Kitchen>> = OnceLock::new();
    K.get_or_init(|| {
        let src = source("burger-slippery")
            .replace("move = { moved = 0.9, stayed = 0.1 }", "move = { moved = 0.5, stayed = 0.5 }")
            .replace("interact = { done = 1.0 }", "interact = { done = 0.8, missed = 0.2 }");
        assert!(src.contains("moved = 0.5") && src.contains("missed = 0.2"));
        build_from(&src)
    })
    .clone()
}
