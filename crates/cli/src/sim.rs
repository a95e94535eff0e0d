//! `adviser simulate` (simulated participants) and `adviser replay` (check a
//! session log step by step).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use kitchen::{BotKind, Condition, Kitchen, Log, Options, SessionResult, ViolationRule, replay, simulate};
use serde::Serialize;
use synthesis::Tables;

use crate::Outcome;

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

/// A results row with the original study's column names first.
#[derive(Serialize)]
struct Row {
    participant_id: String,
    adviser_mode: String,
    steps_taken: u32,
    safety_violated: u32,
    human_burgers: u32,
    robot_burgers: u32,
    collisions: u32,
    advice_shown: u32,
    advice_followed: u32,
    duration_ms: f64,
    pauses: u32,
    paused_ms: f64,
    bot: String,
    seed: u64,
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

/// [`load_tables`] for a one-human kitchen.
fn load_kitchen(scenario: &Path, tables: Option<&Path>) -> Result<Result<Arc<Kitchen>, String>> {
    Ok(load_tables(scenario, tables)?.and_then(|t| Kitchen::new(t).map(Arc::new).map_err(|e| e.to_string())))
}

/// Runs `adviser simulate`.
pub fn run_simulate(args: &SimulateArgs) -> Result<Outcome> {
    let tables = match load_tables(&args.scenario, args.tables.as_deref())? {
        Ok(t) => t,
        Err(msg) => {
            eprintln!("{msg}");
            return Ok(Outcome::BadInput);
        }
    };
    let several = tables.humans.is_some();
    let kitchen = if several {
        None
    } else {
        if args.bot.len() > 1 || args.priority.is_some() || args.duty.is_some() {
            eprintln!("--bot with several names, --priority and --duty are for kitchens with several humans");
            return Ok(Outcome::BadInput);
        }
        match Kitchen::new(tables.clone()) {
            Ok(k) => Some(Arc::new(k)),
            Err(e) => {
                eprintln!("{e}");
                return Ok(Outcome::BadInput);
            }
        }
    };
    let mut opts = Options::default();
    if args.collision_only {
        opts.violation = ViolationRule::CollisionOnly;
    }
    opts.reset_on_violation = !args.no_reset;
    if let Some(d) = args.duration_s {
        if !(1..=86_400).contains(&d) {
            eprintln!("--duration-s must be from 1 to 86400 seconds");
            return Ok(Outcome::BadInput);
        }
        opts.duration_s = d;
    }
    if args.participants != 1 && (args.session_seed.is_some() || args.participant_id.is_some()) {
        eprintln!("--session-seed and --participant-id describe one participant: use them with --participants 1");
        return Ok(Outcome::BadInput);
    }
    if let Some(p) = &args.participant_id
        && (p.is_empty() || p.len() > 128 || p.chars().any(char::is_control))
    {
        eprintln!("--participant-id must be 1 to 128 characters without control characters");
        return Ok(Outcome::BadInput);
    }
    let steps = args.duration_steps.unwrap_or_else(|| opts.max_steps());
    if let Some(dir) = &args.logs {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let Some(kitchen) = kitchen else {
        return crate::crowd::run_simulate(args, tables, opts, steps);
    };
    let bot = args.bot[0];
    let mut rows = Vec::new();
    let seeds: Vec<u64> = (0..args.participants)
        .map(|i| args.session_seed.unwrap_or_else(|| kitchen::participant_seed(args.seed, i as u64)))
        .collect();
    let ids = kitchen::participant_ids(&seeds);
    for (seed, id) in seeds.into_iter().zip(ids) {
        let pid = args.participant_id.clone().unwrap_or(id);
        let mut log = simulate(&kitchen, args.condition, bot, seed, &pid, steps, opts);
        log.header.study_id = args.study_id.clone();
        log.header.session_id = args.session_id.clone();
        if let Some(dir) = &args.logs {
            let safe: String =
                pid.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
            let path = dir.join(format!("{safe}.jsonl"));
            std::fs::write(&path, log.to_jsonl()).with_context(|| format!("cannot write {}", path.display()))?;
        }
        let r: SessionResult = log.result();
        rows.push(Row {
            participant_id: r.participant_id,
            adviser_mode: r.condition.study_name().to_string(),
            steps_taken: r.steps_taken,
            safety_violated: r.violations,
            human_burgers: r.human_burgers,
            robot_burgers: r.robot_burgers,
            collisions: r.collisions,
            advice_shown: r.advice_shown,
            advice_followed: r.advice_followed,
            duration_ms: r.duration_ms,
            pauses: r.pauses,
            paused_ms: r.paused_ms,
            bot: bot.to_string(),
            seed,
        });
    }
    if let Some(path) = &args.csv {
        let mut w = csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
        for r in &rows {
            w.serialize(r)?;
        }
        w.flush()?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&serde_json::json!({ "participants": rows }))?);
    } else {
        println!(
            "{:>14} {:>15} {:>11} {:>15} {:>13} {:>13} {:>10}",
            "participant_id",
            "adviser_mode",
            "steps_taken",
            "safety_violated",
            "human_burgers",
            "robot_burgers",
            "collisions"
        );
        for r in &rows {
            println!(
                "{:>14} {:>15} {:>11} {:>15} {:>13} {:>13} {:>10}",
                r.participant_id,
                r.adviser_mode,
                r.steps_taken,
                r.safety_violated,
                r.human_burgers,
                r.robot_burgers,
                r.collisions
            );
        }
        let sum = |f: fn(&Row) -> u32| rows.iter().map(f).sum::<u32>();
        println!(
            "{} participants: {} violations, {} human and {} robot burgers",
            rows.len(),
            sum(|r| r.safety_violated),
            sum(|r| r.human_burgers),
            sum(|r| r.robot_burgers)
        );
    }
    Ok(Outcome::Ok)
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

/// Runs `adviser replay`.
pub fn run_replay(args: &ReplayArgs) -> Result<Outcome> {
    let file = args.log.display().to_string();
    let text = std::fs::read_to_string(&args.log).with_context(|| format!("cannot read log {file}"))?;
    let fail = |json: bool, msg: String| -> Result<Outcome> {
        if json {
            println!("{}", serde_json::json!({ "ok": false, "error": msg }));
        }
        eprintln!("{file}: {msg}");
        Ok(Outcome::BadInput)
    };
    if kitchen::CrowdLog::is_crowd_log(&text) {
        return crate::crowd::run_replay(args, &file, &text);
    }
    let log = match Log::from_jsonl(&text) {
        Ok(l) => l,
        Err(e) => return fail(args.json, e.to_string()),
    };
    let scenario = args.scenario.clone().unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/scenarios")
            .join(format!("{}.toml", log.header.scenario))
    });
    if args.tables.is_none() && !scenario.exists() {
        bail!("no tables given and no scenario {} to synthesize them from", scenario.display());
    }
    let kitchen = match load_kitchen(&scenario, args.tables.as_deref())? {
        Ok(k) => k,
        Err(msg) => return fail(args.json, msg),
    };
    match replay(&kitchen, &log) {
        Ok(report) => {
            if args.json {
                println!("{}", serde_json::to_string(&serde_json::json!({ "ok": true, "report": report }))?);
            } else {
                println!(
                    "{file}: {} steps replay identically (final state {}); participant {} in {}: {} violations, {} human and {} robot burgers",
                    report.steps,
                    report.final_hash,
                    report.result.participant_id,
                    report.result.condition,
                    report.result.violations,
                    report.result.human_burgers,
                    report.result.robot_burgers
                );
            }
            Ok(Outcome::Ok)
        }
        Err(e) => fail(args.json, e.to_string()),
    }
}
