//! `adviser verify`: open a study database or a backup without changing it
//! and replay every stored log and room log against tables synthesized from
//! the scenarios, checking each session's stored results against its
//! replay. Reports the counts per study and the first session or room that
//! does not replay (exit 2), also for a file that is not a study database,
//! is truncated or was tampered with.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use kitchen::{Kitchen, Log};
use serde::Serialize;
use store::{Database, SessionRow, Snapshot, Store, StoreError};

use crate::outcome::Outcome;

/// Arguments of `adviser verify`.
#[derive(Args)]
pub struct VerifyArgs {
    /// The database: an SQLite file (a backup from `DATA/backups/`, a
    /// `study.sqlite` export, a live database) or a `postgres://` URL
    /// (a restored `pg_dump`, at this build's schema version).
    #[arg(value_name = "FILE|URL")]
    database: String,
    /// Where the scenario files are (the tables each log is replayed with
    /// are synthesized from them, as the server does).
    #[arg(long, value_name = "DIR", default_value = "assets/scenarios")]
    scenarios: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// What was checked in one study.
#[derive(Clone, Debug, Default, Serialize)]
struct StudyReport {
    sessions: u64,
    lines: u64,
    replayed: u64,
    rooms: u64,
    room_lines: u64,
    rooms_replayed: u64,
    declines: u64,
}

/// The whole report: per study, and the first problem found.
#[derive(Debug, Default, Serialize)]
struct Report {
    database: String,
    studies: BTreeMap<String, StudyReport>,
    /// The first session or room that does not replay, or whose stored results differ.
    first_problem: Option<String>,
    /// How many sessions and rooms did not replay.
    problems: u64,
}

/// The tables of each scenario, synthesized once: the versions the
/// database keeps (schema 9: the text each session's and room's tables
/// were synthesized from), keyed by their hash, else the scenario files,
/// keyed by scenario id.
struct Tables {
    dir: PathBuf,
    by_scenario: BTreeMap<String, Result<synthesis::Tables, String>>,
    /// The stored versions' texts by tables hash.
    stored: BTreeMap<String, (u32, String)>,
    by_hash: BTreeMap<String, Result<synthesis::Tables, String>>,
}

impl Tables {
    /// The tables of the stored version with `hash`, if the database keeps one.
    fn stored(&mut self, hash: &str) -> Option<Result<&synthesis::Tables, String>> {
        let (number, text) = self.stored.get(hash)?.clone();
        let r = self.by_hash.entry(hash.to_string()).or_insert_with(|| {
            let label = format!("stored scenario version {number}");
            let sc = layout::parse_scenario(&text).map_err(|e| e.render(&label, &text))?;
            let t = synthesis::synthesize(&sc, &synthesis::Options::default())
                .map(|o| o.tables)
                .map_err(|e| format!("{label}: {e}"))?;
            if t.content_hash != hash {
                return Err(format!("{label} was stored with tables {hash} but its text gives {}", t.content_hash));
            }
            Ok(t)
        });
        Some(r.as_ref().map_err(Clone::clone))
    }

    fn of(&mut self, scenario: &str) -> Result<&synthesis::Tables, String> {
        let dir = self.dir.clone();
        self.by_scenario
            .entry(scenario.to_string())
            .or_insert_with(|| {
                let path = dir.join(format!("{scenario}.toml"));
                let src = std::fs::read_to_string(&path)
                    .map_err(|e| format!("cannot read the scenario {}: {e}", path.display()))?;
                let sc = layout::parse_scenario(&src).map_err(|e| e.render(&path.display().to_string(), &src))?;
                synthesis::synthesize(&sc, &synthesis::Options::default())
                    .map(|o| o.tables)
                    .map_err(|e| format!("{scenario}: {e}"))
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// The kitchen for a log of `scenario` with `hash`, or why there is none.
    fn kitchen(&mut self, scenario: &str, hash: &str, humans: bool) -> Result<Arc<Kitchen>, String> {
        if let Some(t) = self.stored(hash) {
            let t = t?.clone();
            let k = if humans { Kitchen::with_humans(t) } else { Kitchen::new(t) };
            return k.map(Arc::new).map_err(|e| e.to_string());
        }
        let t = self.of(scenario)?;
        if t.content_hash != hash {
            return Err(format!(
                "stored with tables {hash}, but {scenario}'s tables are now {} (the scenario or the synthesis changed)",
                t.content_hash
            ));
        }
        let k = if humans { Kitchen::with_humans(t.clone()) } else { Kitchen::new(t.clone()) };
        k.map(Arc::new).map_err(|e| e.to_string())
    }
}

/// Replay one session's log and compare the stored results; `Err` says what is wrong.
fn check_session(tables: &mut Tables, row: &SessionRow, lines: &[String]) -> Result<bool, String> {
    if lines.len() as u32 != row.stored {
        return Err(format!("{} log lines stored, the row says {}", lines.len(), row.stored));
    }
    if lines.is_empty() {
        return Ok(false);
    }
    let log = Log::from_jsonl(&lines.join("\n")).map_err(|e| e.to_string())?;
    let h = &log.header;
    if h.tables_hash != row.tables_hash || h.seed != row.seed || h.condition != row.condition {
        return Err("the log's header is not the session's (tables, seed or condition)".into());
    }
    let kitchen = tables.kitchen(&row.scenario, &row.tables_hash, false)?;
    let (session, events) = kitchen::replay_session(&kitchen, &log).map_err(|e| e.to_string())?;
    let c = &session.state().counters;
    let p = &row.progress;
    let replayed =
        [c.steps, c.violations, c.collisions, c.human_burgers, c.robot_burgers, c.advice_shown, c.advice_followed];
    let stored =
        [p.steps, p.violations, p.collisions, p.human_burgers, p.robot_burgers, p.advice_shown, p.advice_followed];
    if replayed != stored {
        return Err(format!(
            "the stored results (steps, violations, collisions, human and robot burgers, advice shown and followed) \
             {stored:?} are not the replay's {replayed:?}"
        ));
    }
    if events.ended != row.ended {
        return Err(format!("the row says ended = {}, the log {}", row.ended, events.ended));
    }
    Ok(true)
}

fn check_room(tables: &mut Tables, lines: &[String]) -> Result<(), String> {
    let log = kitchen::CrowdLog::from_jsonl(&lines.join("\n")).map_err(|e| e.to_string())?;
    let k = tables.kitchen(&log.header.scenario, &log.header.tables_hash, true)?;
    let crowd = kitchen::Crowd::new(k).map(Arc::new).map_err(|e| e.to_string())?;
    kitchen::crowd::replay_crowd(&crowd, &log).map(|_| ()).map_err(|e| e.to_string())
}

/// Everything in `snap`, checked.
fn verify(snap: &Snapshot<'_>, tables: &mut Tables, report: &mut Report) -> Result<(), StoreError> {
    for v in snap.scenario_versions()? {
        tables.stored.insert(v.tables_hash, (v.number, v.scenario_toml));
    }
    for study in snap.studies()? {
        let mut r = StudyReport::default();
        let mut err = None;
        snap.for_each_session(&study, |row| {
            let lines = match snap.log_lines(row.id) {
                Ok(l) => l,
                Err(e) => {
                    err = Some(e);
                    return false;
                }
            };
            r.sessions += 1;
            r.lines += lines.len() as u64;
            match check_session(tables, &row, &lines) {
                Ok(true) => r.replayed += 1,
                Ok(false) => {}
                Err(why) => {
                    report.problems += 1;
                    report.first_problem.get_or_insert_with(|| {
                        format!("study {study}, session {} (participant {}): {why}", row.session, row.participant_id)
                    });
                }
            }
            true
        })?;
        if let Some(e) = err {
            return Err(e);
        }
        for room in snap.rooms(&study)? {
            let lines = snap.room_lines(room.id)?;
            r.rooms += 1;
            r.room_lines += lines.len() as u64;
            if lines.is_empty() {
                continue;
            }
            match check_room(tables, &lines) {
                Ok(()) => r.rooms_replayed += 1,
                Err(why) => {
                    report.problems += 1;
                    report.first_problem.get_or_insert_with(|| format!("study {study}, room {}: {why}", room.room));
                }
            }
        }
        r.declines = snap.declines(&study)?.len() as u64;
        report.studies.insert(study, r);
    }
    Ok(())
}

/// Runs `adviser verify`.
pub fn run_verify(args: &VerifyArgs) -> Result<Outcome> {
    let db = match Database::parse(&args.database) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            return Ok(Outcome::BadInput);
        }
    };
    let scratch = tempfile::tempdir().context("a temporary folder for the copy")?;
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")?;
    let describe = db.describe();
    let dir = args.scenarios.clone();
    let checked = rt.block_on(async {
        let store = Store::open_to_verify(&db, scratch.path()).await?;
        let out = store
            .snapshot(move |snap| {
                let mut tables =
                    Tables { dir, by_scenario: BTreeMap::new(), stored: BTreeMap::new(), by_hash: BTreeMap::new() };
                let mut report = Report::default();
                verify(snap, &mut tables, &mut report).map(|()| report)
            })
            .await;
        drop(store);
        out
    });
    let mut report = match checked {
        Ok(r) => r,
        Err(e) => {
            let msg = format!("{describe}: cannot be read as a study database: {e}");
            if args.json {
                println!("{}", serde_json::json!({ "ok": false, "database": describe, "error": msg }));
            }
            eprintln!("{msg}");
            return Ok(Outcome::BadInput);
        }
    };
    report.database = describe;
    let ok = report.problems == 0;
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        v["ok"] = ok.into();
        println!("{}", serde_json::to_string(&v)?);
    } else {
        for (study, r) in &report.studies {
            println!(
                "{study}: {} sessions ({} lines, {} logs replayed), {} rooms ({} lines, {} replayed), {} declined consents",
                r.sessions, r.lines, r.replayed, r.rooms, r.room_lines, r.rooms_replayed, r.declines
            );
        }
        match &report.first_problem {
            None => println!("{}: every stored log replays and matches its stored results", report.database),
            Some(p) => eprintln!("{}: {} that do not replay; the first: {p}", report.database, report.problems),
        }
    }
    Ok(if ok { Outcome::Ok } else { Outcome::BadInput })
}
