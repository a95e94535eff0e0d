//! `cargo xtask web` builds the browser game into `target/web/`;
//! `cargo xtask serve` builds it (when missing or stale) and runs the study
//! server (`adviser serve`) on 127.0.0.1;
//! `cargo xtask loadtest` measures the server with `synchronous=FULL` and the
//! `NORMAL` baseline in one run (with `--postgres URL`: SQLite against
//! PostgreSQL with one and with two instances);
//! `cargo xtask study-data` regenerates the example analysis in `study-data/example/`.

mod loadtest;
mod serve;
mod study_data;
mod wasm_opt;
mod web;

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

/// The project's build tasks.
#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "Build tasks: the browser game, the study server, the load test, the example study data"
)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Build the browser game into target/web/.
    Web,
    /// Build the game (when missing or stale), then run `adviser serve` on 127.0.0.1.
    Serve {
        /// `[PORT] [adviser serve options]`: a first argument that is a port
        /// binds 127.0.0.1:PORT; the rest is passed on to `adviser serve`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, value_name = "ARGS")]
        rest: Vec<String>,
    },
    /// Measure the study server with synchronous=full and =normal, or (`--postgres URL` first)
    /// SQLite against PostgreSQL with one and two instances.
    Loadtest {
        /// Options passed on to `adviser loadtest` (the goal's shape without any).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        rest: Vec<String>,
    },
    /// Regenerate the example analysis in study-data/example/.
    StudyData,
}

pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("workspace root")
}

pub(crate) fn run(cmd: &mut Command) -> Result<()> {
    let status = cmd.status().with_context(|| format!("cannot run {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

pub(crate) fn adviser(root: &Path) -> Result<PathBuf> {
    run(Command::new(env!("CARGO")).args(["build", "--release", "-p", "adviser-cli", "--locked"]).current_dir(root))?;
    Ok(root.join("target/release/adviser"))
}

pub(crate) fn walk(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() { out.extend(walk(&p)?) } else { out.push(p) }
    }
    out.sort();
    Ok(out)
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::Web => web::web().map(|_| ()),
        Task::Serve { rest } => serve::serve(&rest),
        Task::Loadtest { rest } => loadtest::loadtest(&rest),
        Task::StudyData => study_data::study_data(),
    }
}
