//! The arguments of `adviser simulate` and `adviser replay`, and reading the
//! tables they run on (one human's or several humans'), shared by `sim.rs`
//! and `crowd.rs`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use kitchen::{BotKind, Condition};
use synthesis::Tables;

/// Arguments of `adviser simulate`.
#[derive(Args)]
pub struct SimulateArgs {
    /// The scenario file (TOML).
    #[arg(long, value_name = "FILE")]
    pub(crate) scenario: PathBuf,
    /// Tables from `adviser synth` (default: synthesize from the scenario).
    #[arg(long, value_name = "FILE")]
    pub(crate) tables: Option<PathBuf>,
    /// least-limiting, next-move, no-advice or text.
    #[arg(long)]
    pub(crate) condition: Condition,
    /// compliant, nextmove-follower, ignorer, random, or compliance=P; with
    /// several humans one per human, comma-separated (one name plays them all).
    #[arg(long, value_delimiter = ',', required = true)]
    pub(crate) bot: Vec<BotKind>,
    /// With several humans: the split order per step: fixed (human 1
    /// first), fixed:N (the tables' N-th sound order), alternate (rotating
    /// with the task rounds), nearest (whoever is nearest to a contested
    /// tray), or central (the unsplit joint assumption and one controller
    /// of all humans: the baseline of the split).
    #[arg(long, value_name = "RULE")]
    pub(crate) priority: Option<String>,
    /// With several humans: who is asked to help: every capable human, or the nearest.
    #[arg(long, value_name = "RULE")]
    pub(crate) duty: Option<String>,
    /// Number of simulated participants.
    #[arg(long, default_value_t = 1)]
    pub(crate) participants: u32,
    /// Seed of the whole run (each participant's seed is derived from it).
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// The one participant's session seed, exactly (as a study server
    /// assigned it; needs --participants 1). Default: derived from --seed.
    #[arg(long, value_name = "S")]
    pub(crate) session_seed: Option<u64>,
    /// The one participant's id (needs --participants 1). Default: a random 6-digit id.
    #[arg(long, value_name = "P")]
    pub(crate) participant_id: Option<String>,
    /// The crowdsourcing study id (`STUDY_ID`) to record in the log header.
    #[arg(long, value_name = "ID")]
    pub(crate) study_id: Option<String>,
    /// The crowdsourcing session id (`SESSION_ID`) to record in the log header.
    #[arg(long, value_name = "ID")]
    pub(crate) session_id: Option<String>,
    /// Session length in seconds (default: the study's 120).
    #[arg(long, value_name = "S")]
    pub(crate) duration_s: Option<u32>,
    /// Steps per session (default: the session length at 400 ms per step, 300 for 120 s).
    #[arg(long, value_name = "M")]
    pub(crate) duration_steps: Option<u32>,
    /// Count only collisions as violations (default: the study's rule).
    #[arg(long)]
    pub(crate) collision_only: bool,
    /// Do not reset after a violation.
    #[arg(long)]
    pub(crate) no_reset: bool,
    /// The language of the `text` condition's sentences (`en`, `de`; a
    /// study's session options carry it).
    #[arg(long, value_name = "CODE", default_value = "en")]
    pub(crate) language: String,
    /// Print `{"participants": [rows]}` on stdout.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write one log per participant (`<participant_id>.jsonl`) into DIR.
    #[arg(long, value_name = "DIR")]
    pub(crate) logs: Option<PathBuf>,
    /// Write the rows as CSV (the original study's column names, then ours).
    #[arg(long, value_name = "FILE")]
    pub(crate) csv: Option<PathBuf>,
}

/// Arguments of `adviser replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// A session log (JSON lines; one human's or several humans').
    pub(crate) log: PathBuf,
    /// The tables it was recorded with (default: synthesize
    /// `assets/scenarios/<scenario>.toml` of the log's header).
    #[arg(long, value_name = "FILE")]
    pub(crate) tables: Option<PathBuf>,
    /// Scenario to synthesize the tables from, instead of the default path.
    #[arg(long, value_name = "FILE")]
    pub(crate) scenario: Option<PathBuf>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Read tables, or synthesize them from a scenario; checks that they belong together.
pub(crate) fn load_tables(scenario: &Path, tables: Option<&Path>) -> Result<Result<Tables, String>> {
    let file = scenario.display().to_string();
    let src = std::fs::read_to_string(scenario).with_context(|| format!("cannot read scenario {file}"))?;
    let sc = match layout::parse_scenario(&src) {
        Ok(s) => s,
        Err(e) => return Ok(Err(e.render(&file, &src))),
    };
    let t = match tables {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read tables {}", p.display()))?;
            let t = match Tables::from_json(&text) {
                Ok(t) => t,
                Err(e) => return Ok(Err(format!("{}: {e}", p.display()))),
            };
            if t.scenario.id != sc.id || t.kitchen.as_ref().map(|k| &k.layout) != sc.layout() {
                return Ok(Err(format!("{} were synthesized for another scenario ({})", p.display(), t.scenario.id)));
            }
            t
        }
        None => match synthesis::synthesize(&sc, &synthesis::Options::default()) {
            Ok(out) => out.tables,
            Err(e) => return Ok(Err(format!("{file}: {e}"))),
        },
    };
    Ok(Ok(t))
}

/// Write `rows` as CSV to `csv` if asked, and print them as
/// `{"participants": [rows]}` if `json`; whether they were printed.
pub(crate) fn write_rows<T: serde::Serialize>(csv: Option<&Path>, json: bool, rows: &[T]) -> Result<bool> {
    if let Some(path) = csv {
        let mut w = csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
        for r in rows {
            w.serialize(r)?;
        }
        w.flush()?;
    }
    if json {
        println!("{}", serde_json::to_string(&serde_json::json!({ "participants": rows }))?);
    }
    Ok(json)
}
