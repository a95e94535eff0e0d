//! `adviser analyze`: the paper's statistics from a per-participant CSV.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::outcome::Outcome;

/// Arguments of `adviser analyze`.
#[derive(Args)]
pub struct AnalyzeArgs {
    /// Per-participant CSV (`adviser simulate --csv`, the server's export, or
    /// the original study's `processed_data.csv`).
    csv: PathBuf,
    /// Print every number as one JSON object instead of the Markdown report.
    #[arg(long)]
    json: bool,
    /// Write the Markdown report to FILE (and print nothing else).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write plots (SVG and PNG: Likert items, violations, burgers) into DIR.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Exclude participants with at most N steps (the paper: 5).
    #[arg(long, value_name = "N", default_value_t = 5.0)]
    min_steps: f64,
    /// Keep pilot sessions (rows whose `pilot` column is true); by default they are skipped.
    #[arg(long)]
    include_pilot: bool,
    /// The study's questionnaire file (the server exports it as
    /// `questionnaire.toml`): its semantic-differential and Likert items are
    /// analysed and plotted, each with its own points and pole words. By
    /// default, the paper's eleven items and composites.
    #[arg(long, value_name = "FILE")]
    questionnaire: Option<PathBuf>,
}

/// The rating items of a questionnaire file, or why it cannot be read
/// (rendered at its `FILE:LINE:COL`).
fn scales_of(path: &std::path::Path) -> Result<std::result::Result<Vec<analysis::Scale>, String>> {
    let file = path.display().to_string();
    let src = std::fs::read_to_string(path).with_context(|| format!("cannot read {file}"))?;
    let q = match study::questionnaire::parse_questionnaire(&src) {
        Ok(q) => q,
        Err(e) => return Ok(Err(e.render(&file, &src))),
    };
    Ok(Ok(server::dashboard::rating_scales(&q).unwrap_or_else(analysis::Scale::paper)))
}

/// Runs `adviser analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<Outcome> {
    let file = args.csv.display().to_string();
    let scales = match &args.questionnaire {
        None => None,
        Some(q) => match scales_of(q)? {
            Ok(s) => Some(s),
            Err(rendered) => {
                eprintln!("{rendered}");
                return Ok(Outcome::BadInput);
            }
        },
    };
    let f = std::fs::File::open(&args.csv).with_context(|| format!("cannot read {file}"))?;
    let data = match analysis::read_csv(
        f,
        &analysis::Options { min_steps: args.min_steps, include_pilot: args.include_pilot, scales },
    ) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{file}: {e}");
            return Ok(Outcome::BadInput);
        }
    };
    if data.pilot_skipped > 0 {
        eprintln!("{file}: skipped {} pilot session(s) (--include-pilot keeps them)", data.pilot_skipped);
    }
    let a = match analysis::analyze(&data) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{file}: {e}");
            return Ok(Outcome::BadInput);
        }
    };
    if let Some(dir) = &args.plots {
        let files = analysis::plot::write_plots(&data, dir)?;
        for f in files {
            eprintln!("wrote {f}");
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&a)?);
    }
    let md = analysis::markdown(&a);
    match &args.out {
        Some(path) => std::fs::write(path, md).with_context(|| format!("cannot write {}", path.display()))?,
        None if !args.json => print!("{md}"),
        None => {}
    }
    Ok(Outcome::Ok)
}
