//! `cargo xtask web` builds the browser game into `target/web/`;
//! `cargo xtask serve` builds it (when missing or stale) and runs the study
//! server (`adviser serve`) on 127.0.0.1;
//! `cargo xtask loadtest` measures the server with `synchronous=FULL` and the
//! `NORMAL` baseline in one run (with `--postgres URL`: SQLite against
//! PostgreSQL with one and with two instances);
//! `cargo xtask study-data` regenerates the example analysis in `study-data/example/`;
//! `cargo xtask docs` builds the book into `target/book/` (its reference pages
//! regenerated, its links checked).

mod cmd;
mod docs;
mod links;
mod loadtest;
mod serve;
mod study_data;
mod wasm_opt;
mod web;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// The project's build tasks.
#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "Build tasks: the browser game, the study server, the load test, the example study data, the book"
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
    /// Build the book into target/book/: reference pages regenerated, links checked.
    Docs,
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::Web => web::web().map(|_| ()),
        Task::Serve { rest } => serve::serve(&rest),
        Task::Loadtest { rest } => loadtest::loadtest(&rest),
        Task::StudyData => study_data::study_data(),
        Task::Docs => docs::docs().map(|_| ()),
    }
}
