//! `adviser`: the researcher-facing command line of the adviser workspace.
//!
//! Every subcommand that summarises takes `--json` and then prints exactly one
//! JSON object on stdout. Exit codes: 0 success, 2 bad input (a malformed
//! formula, or bad arguments), 1 any other failure.

mod analyze;
mod crowd;
mod dfa;
mod outcome;
mod reference;
mod serve;
mod sim;
mod sim_args;
mod synth;
mod verify;

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

use crate::outcome::Outcome;

/// Assume-guarantee task planning with a human in the loop.
#[derive(Parser)]
#[command(name = "adviser", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Translate an LTLf formula into its minimal complete DFA.
    Dfa(dfa::DfaArgs),
    /// Synthesize advice tables from a scenario file: the game, the weakest
    /// safety and a minimal fairness assumption, the robot strategy, the
    /// delivery and NextMove plans.
    Synth(synth::SynthArgs),
    /// Simulate participants playing a kitchen session; print their results.
    Simulate(sim_args::SimulateArgs),
    /// Re-simulate a session log and check every step.
    Replay(sim_args::ReplayArgs),
    /// The paper's statistics (Table I, ANOVAs, Tukey HSD, Poisson regression) from a per-participant CSV.
    Analyze(analyze::AnalyzeArgs),
    /// Run the study server: consent, instructions, the game, the
    /// questionnaire and the completion code; every step stored in SQLite or PostgreSQL.
    Serve(serve::ServeArgs),
    /// Simulated participants posting their sessions to a study server on this machine.
    Loadtest(serve::LoadtestArgs),
    /// Copy a study database to another (SQLite to PostgreSQL), checked by counts and hashes of every log.
    Migrate(serve::MigrateArgs),
    /// Check a study database or backup without changing it: replay every
    /// stored log and room log and compare the stored results (exit 2 on
    /// the first that does not replay, or a file that is no study database).
    Verify(verify::VerifyArgs),
    /// Write the book's generated reference pages into DIR (or `--check` them).
    #[command(hide = true)]
    Reference(reference::ReferenceArgs),
}

// `adviser dfa` alone. It runs once per formula, often on many formulas in
// a row, and building the parsers of every subcommand is a measurable part
// of its start, so `main` parses its arguments with this narrower parser.
// Help and errors read the same.
#[derive(Parser)]
#[command(
    name = "adviser dfa",
    bin_name = "adviser dfa",
    about = "Translate an LTLf formula into its minimal complete DFA"
)]
struct DfaOnly {
    #[command(flatten)]
    args: dfa::DfaArgs,
}

fn main() -> ExitCode {
    let dfa_only = std::env::args_os().nth(1).is_some_and(|a| a == "dfa");
    let command = if dfa_only {
        Command::Dfa(DfaOnly::parse_from(std::env::args_os().skip(1)).args)
    } else {
        Cli::parse().command
    };
    let result = match command {
        Command::Dfa(args) => dfa::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::Simulate(args) => sim::run_simulate(&args),
        Command::Replay(args) => sim::run_replay(&args),
        Command::Analyze(args) => analyze::run(&args),
        Command::Serve(args) => serve::run_serve(&args),
        Command::Loadtest(args) => serve::run_loadtest(&args),
        Command::Migrate(args) => serve::run_migrate(&args),
        Command::Verify(args) => verify::run_verify(&args),
        Command::Reference(args) => reference::run(&args, &Cli::command()),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::BadInput) => ExitCode::from(2),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
