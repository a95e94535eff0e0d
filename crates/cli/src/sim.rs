//! `adviser simulate` (simulated participants) and `adviser replay` (check a
//! session log step by step).

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use kitchen::{Kitchen, Log, Options, SessionResult, ViolationRule, replay, simulate};
use serde::Serialize;

use crate::outcome::Outcome;
use crate::sim_args::{ReplayArgs, SimulateArgs, load_tables, write_rows};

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
        match Kitchen::new(tables.clone()).and_then(|k| k.supports(args.condition).map(|()| k)) {
            Ok(k) => Some(Arc::new(k)),
            Err(e) => {
                eprintln!("{e}");
                return Ok(Outcome::BadInput);
            }
        }
    };
    let opts = match session_options(args) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}");
            return Ok(Outcome::BadInput);
        }
    };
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
    if !write_rows(args.csv.as_deref(), args.json, &rows)? {
        print_rows(&rows);
    }
    Ok(Outcome::Ok)
}

/// The session options of `adviser simulate`, or why the arguments are not possible.
fn session_options(args: &SimulateArgs) -> Result<Options, String> {
    let mut opts = Options::default();
    if args.collision_only {
        opts.violation = ViolationRule::CollisionOnly;
    }
    opts.reset_on_violation = !args.no_reset;
    opts.language = args.language.parse().map_err(|e: String| format!("--language: {e}"))?;
    if let Some(d) = args.duration_s {
        if !(1..=86_400).contains(&d) {
            return Err("--duration-s must be from 1 to 86400 seconds".into());
        }
        opts.duration_s = d;
    }
    if args.participants != 1 && (args.session_seed.is_some() || args.participant_id.is_some()) {
        return Err(
            "--session-seed and --participant-id describe one participant: use them with --participants 1".into()
        );
    }
    if let Some(p) = &args.participant_id
        && (p.is_empty() || p.len() > 128 || p.chars().any(char::is_control))
    {
        return Err("--participant-id must be 1 to 128 characters without control characters".into());
    }
    Ok(opts)
}

/// The simulated rows as a table on stdout, and their totals.
fn print_rows(rows: &[Row]) {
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
    for r in rows {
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
