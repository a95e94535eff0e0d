//! `adviser simulate` and `adviser replay` for kitchens with several humans:
//! one bot per human, per-human rows grouped by session, and the replay of
//! a crowd log.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use kitchen::crowd::{
    Crowd, CrowdLog, CrowdOptions, CrowdResult, Duty, Priority, replay_crowd, sessions_of, simulate_central,
    simulate_crowd, simulate_crowd_results,
};
use kitchen::{Condition, Kitchen, Options};
use serde::Serialize;
use synthesis::Tables;

use crate::outcome::Outcome;
use crate::sim_args::{ReplayArgs, SimulateArgs, load_tables, write_rows};

/// A row per human and session.
#[derive(Serialize)]
struct Row {
    session_id: String,
    human: u32,
    participant_id: String,
    adviser_mode: String,
    steps_taken: u32,
    safety_violated: u32,
    human_burgers: u32,
    robot_burgers: u32,
    collisions: u32,
    advice_shown: u32,
    advice_followed: u32,
    blocked: u32,
    resets: u32,
    bot: String,
    priority: String,
    duty: String,
    seed: u64,
}

/// `--priority` as the session rule, or `None` for the central baseline.
fn priority(s: Option<&str>) -> Result<Option<Priority>, String> {
    match s.unwrap_or("fixed") {
        "central" => Ok(None),
        other => other.parse().map(Some).map_err(|()| {
            format!("unknown --priority `{other}`; expected fixed, fixed:N, alternate, nearest or central")
        }),
    }
}

fn duty(s: Option<&str>) -> Result<Duty, String> {
    let name = s.unwrap_or("every");
    name.parse().map_err(|()| format!("unknown --duty `{name}`; expected every or nearest"))
}

fn crowd_of(tables: Tables) -> Result<Arc<Crowd>, String> {
    let k = Kitchen::with_humans(tables).map_err(|e| e.to_string())?;
    Crowd::new(Arc::new(k)).map(Arc::new).map_err(|e| e.to_string())
}

/// `adviser simulate` with several humans.
pub fn run_simulate(args: &SimulateArgs, tables: Tables, base: Options, steps: u32) -> Result<Outcome> {
    let (crowd, opts, prio) = match setup(args, tables, base) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return Ok(Outcome::BadInput);
        }
    };
    let k = crowd.num_humans();
    let seeds: Vec<u64> = (0..args.participants)
        .map(|i| args.session_seed.unwrap_or_else(|| kitchen::participant_seed(args.seed, i as u64)))
        .collect();
    let sessions = sessions_of(&seeds, k);
    let bot_names: Vec<String> = (0..k).map(|h| args.bot.get(h).unwrap_or(&args.bot[0]).to_string()).collect();
    let prio_name = args.priority.clone().unwrap_or_else(|| "fixed".into());
    let duty_name = match args.condition {
        // One helper, the nearest: what next moves ask.
        Condition::NextMove => "nearest".to_string(),
        _ => args.duty.clone().unwrap_or_else(|| "every".into()),
    };
    let mut rows = Vec::new();
    let mut logs: Vec<(String, Option<CrowdLog>)> = Vec::new();
    for one in &sessions {
        let (seed, sid, ids) = (one.seed, one.session_id.clone(), &one.participant_ids[..]);
        // Without logs to write, the session runs without step records.
        let results = match (prio, &args.logs) {
            (Some(_), None) => simulate_crowd_results(&crowd, args.condition, &args.bot, seed, &sid, ids, steps, opts),
            (Some(_), Some(_)) => simulate_crowd(&crowd, args.condition, &args.bot, seed, &sid, ids, steps, opts)
                .map(|log| (log.results(), Some(log)))
                .map(|(r, log)| {
                    logs.push((sid.clone(), log));
                    r
                }),
            (None, _) => simulate_central(&crowd, &args.bot, seed, &sid, ids, steps, opts).map(|log| {
                let r = log.results();
                logs.push((sid.clone(), Some(log)));
                r
            }),
        };
        let results = match results {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{e}");
                return Ok(Outcome::BadInput);
            }
        };
        if let Some(dir) = &args.logs {
            for (sid, log) in logs.drain(..) {
                if let Some(log) = log {
                    let path = dir.join(format!("{sid}.jsonl"));
                    std::fs::write(&path, log.to_jsonl())
                        .with_context(|| format!("cannot write {}", path.display()))?;
                }
            }
        }
        logs.clear();
        for r in results {
            rows.push(Row {
                session_id: r.session_id,
                human: r.human,
                participant_id: r.participant_id,
                adviser_mode: if prio.is_some() { r.condition.study_name().to_string() } else { "Central".into() },
                steps_taken: r.steps,
                safety_violated: r.violations,
                human_burgers: r.burgers,
                robot_burgers: r.robot_burgers,
                collisions: r.collisions,
                advice_shown: r.advice_shown,
                advice_followed: r.advice_followed,
                blocked: r.blocked,
                resets: r.resets,
                bot: bot_names[r.human as usize - 1].clone(),
                priority: prio_name.clone(),
                duty: duty_name.clone(),
                seed,
            });
        }
    }
    if !write_rows(args.csv.as_deref(), args.json, &rows)? {
        print_rows(&rows, args.participants as usize, k);
    }
    Ok(Outcome::Ok)
}

/// The crowd, its options and the priority rule (`None`: the central
/// baseline) of `adviser simulate` with several humans, or why the
/// arguments do not fit the tables.
fn setup(
    args: &SimulateArgs,
    tables: Tables,
    base: Options,
) -> Result<(Arc<Crowd>, CrowdOptions, Option<Priority>), String> {
    let prio = priority(args.priority.as_deref())?;
    let duty = duty(args.duty.as_deref())?;
    if args.session_seed.is_some() && args.participants != 1 {
        return Err("--session-seed describes one session: use it with --participants 1".into());
    }
    if args.participant_id.is_some() {
        return Err("--participant-id names one participant; sessions with several humans get one id per human".into());
    }
    if args.condition == Condition::NextMove && args.duty.is_some() {
        return Err(
            "--duty is for least-limiting and text advice: next moves ask one human to help, the nearest".into()
        );
    }
    let crowd = crowd_of(tables)?;
    let k = crowd.num_humans();
    if args.bot.len() != 1 && args.bot.len() != k {
        return Err(format!("--bot names {} bots for {k} humans: give one per human, or one for all", args.bot.len()));
    }
    let opts = CrowdOptions { base, priority: prio.unwrap_or(Priority::Fixed { order: 0 }), duty };
    crowd.check_options(&opts)?;
    Ok((crowd, opts, prio))
}

/// The simulated rows as a table on stdout, and their totals over `sessions` sessions of `k` humans.
fn print_rows(rows: &[Row], sessions: usize, k: usize) {
    println!(
        "{:>10} {:>5} {:>14} {:>15} {:>15} {:>13} {:>13} {:>10}",
        "session_id",
        "human",
        "participant_id",
        "adviser_mode",
        "safety_violated",
        "human_burgers",
        "robot_burgers",
        "collisions"
    );
    for r in rows {
        println!(
            "{:>10} {:>5} {:>14} {:>15} {:>15} {:>13} {:>13} {:>10}",
            r.session_id,
            r.human,
            r.participant_id,
            r.adviser_mode,
            r.safety_violated,
            r.human_burgers,
            r.robot_burgers,
            r.collisions
        );
    }
    let sum = |f: fn(&Row) -> u32| rows.iter().map(f).sum::<u32>();
    let robot: u32 = rows.iter().filter(|r| r.human == 1).map(|r| r.robot_burgers).sum();
    println!(
        "{sessions} sessions of {k} humans: {} violations, {} human and {robot} robot burgers",
        sum(|r| r.safety_violated),
        sum(|r| r.human_burgers),
    );
}

/// `adviser replay` of a log with several humans.
pub fn run_replay(args: &ReplayArgs, file: &str, text: &str) -> Result<Outcome> {
    let fail = |msg: String| -> Result<Outcome> {
        if args.json {
            println!("{}", serde_json::json!({ "ok": false, "error": msg }));
        }
        eprintln!("{file}: {msg}");
        Ok(Outcome::BadInput)
    };
    let log = match CrowdLog::from_jsonl(text) {
        Ok(l) => l,
        Err(e) => return fail(e.to_string()),
    };
    let scenario = args.scenario.clone().unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/scenarios")
            .join(format!("{}.toml", log.header.scenario))
    });
    if args.tables.is_none() && !scenario.exists() {
        bail!("no tables given and no scenario {} to synthesize them from", scenario.display());
    }
    let crowd = match load_tables(&scenario, args.tables.as_deref())?.and_then(crowd_of) {
        Ok(c) => c,
        Err(msg) => return fail(msg),
    };
    match replay_crowd(&crowd, &log) {
        Ok(results) => {
            let fin = log.steps.last().map_or("", |s| s.state_hash.as_str()).to_string();
            if args.json {
                println!(
                    "{}",
                    serde_json::to_string(&serde_json::json!({
                        "ok": true,
                        "report": { "steps": log.steps.len(), "final_hash": fin, "humans": results }
                    }))?
                );
            } else {
                let per: Vec<String> = results
                    .iter()
                    .map(|r: &CrowdResult| {
                        format!(
                            "human {} ({}): {} violations, {} burgers",
                            r.human, r.participant_id, r.violations, r.burgers
                        )
                    })
                    .collect();
                println!(
                    "{file}: {} steps of {} humans replay identically (final state {fin}); {}; {} robot burgers",
                    log.steps.len(),
                    results.len(),
                    per.join("; "),
                    results.first().map_or(0, |r| r.robot_burgers)
                );
            }
            Ok(Outcome::Ok)
        }
        Err(e) => fail(e.to_string()),
    }
}
