//! Integration tests of the `adviser` binary, run as a subprocess.

mod analyze;
mod dfa;
mod postgres;
mod rooms;
mod serve;
mod simulate;
mod synth;
mod verify;

use std::process::{Command, Output};

/// Runs `adviser` with `args`.
pub fn adviser(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_adviser")).args(args).output().expect("adviser runs")
}

/// The study formula shipped in `assets/specs`.
pub fn study_spec() -> String {
    format!("{}/../../assets/specs/burger-study.ltlf", env!("CARGO_MANIFEST_DIR"))
}
