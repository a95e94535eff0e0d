//! Integration tests of the `adviser` binary, run as a subprocess.

mod analyze;
mod book;
mod dfa;
mod postgres;
mod rooms;
mod serve;
mod simulate;
mod synth;
mod verify;

use std::process::{Command, Output};

/// Held by the tests that run a loaded server (50 participants or rooms
/// killed with -9, a load test to verify): one at a time, so that their
/// timeouts measure the server, not each other on two cores.
pub fn heavy() -> std::sync::MutexGuard<'static, ()> {
    static HEAVY: std::sync::Mutex<()> = std::sync::Mutex::new(());
    HEAVY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `adviser` with `args`.
pub fn adviser(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_adviser")).args(args).output().expect("adviser runs")
}

/// The study formula shipped in `assets/specs`.
pub fn study_spec() -> String {
    format!("{}/../../assets/specs/burger-study.ltlf", env!("CARGO_MANIFEST_DIR"))
}
