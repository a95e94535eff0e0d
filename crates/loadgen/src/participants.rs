//! `adviser loadtest`: simulated participants that
//! each create a session, play it with a bot through `kitchen`, post the log
//! in K-line batches, answer the questionnaire and finish; then every
//! session is checked for lost lines. Loopback only, bounded in count and
//! time, and it stops by itself. Given several instances of one server (on
//! one database), participants are spread over them and a request that
//! fails is sent again to the next.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use kitchen::{BotKind, Condition, Kitchen};
use serde::Serialize;
use serde_json::json;

use crate::http::{Client, ClientError, Reply, loopback_addr};
use crate::report::{Latency, LoadError};

/// What to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Server URLs (`http://127.0.0.1:PORT`): instances on one database.
    pub urls: Vec<String>,
    /// Participants in all.
    pub participants: u32,
    /// Participants playing at once.
    pub concurrency: u32,
    /// Log lines per batch.
    pub batch: u32,
    /// Pause between a participant's batches (0: as fast as the server answers).
    pub interval_ms: u64,
    /// Stop after this long, finished or not.
    pub max_seconds: u64,
    /// How the simulated participants play.
    pub bot: BotKind,
    /// Answer the questionnaire and finish each session.
    pub finish: bool,
}

/// What a run measured.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Report {
    /// Participants started.
    pub participants: u32,
    /// Participants whose whole log was acknowledged (and who finished, with `finish`).
    pub completed: u32,
    /// Log lines sent (first attempts).
    pub lines_sent: u64,
    /// Log lines the server acknowledged.
    pub lines_acknowledged: u64,
    /// Acknowledged lines the server does not hold at the end (must be 0).
    pub lines_lost: u64,
    /// Requests that were refused or failed (retried where possible).
    pub errors: u64,
    /// Requests sent again after a failed connection or a 5xx answer.
    pub retries: u64,
    /// Log-batch requests.
    pub log_requests: u64,
    /// Wall time of the playing phase, seconds.
    pub seconds: f64,
    /// Acknowledged log lines per second.
    pub lines_per_second: f64,
    /// Log-batch requests per second.
    pub requests_per_second: f64,
    /// Latency of log-batch requests.
    pub log_latency_ms: Latency,
    /// Latency of every request (sessions, logs, questionnaire, finish).
    pub all_latency_ms: Latency,
    /// The run stopped at `max_seconds` before every participant was done.
    pub timed_out: bool,
}

#[derive(Default)]
struct Tally {
    log_us: Vec<u32>,
    all_us: Vec<u32>,
    sent: u64,
    acked: u64,
    errors: u64,
    retries: u64,
    completed: u32,
    sessions: Vec<(String, u32)>,
}

fn answers() -> serde_json::Value {
    json!({ "answers": study::questionnaire::example_answers(3, 2) })
}

/// Attempts of one request before the participant gives up.
const ATTEMPTS: u64 = 60;

/// Send a request, timed, again (to the next instance, after a pause) while
/// the connection fails or the server answers 5xx: every request of the
/// flow may be repeated (a session is resumed, a batch's stored lines are
/// acknowledged again, answers and finishing are idempotent).
async fn timed(
    c: &mut Client,
    t: &mut Tally,
    method: &str,
    path: &str,
    body: Vec<u8>,
    log: bool,
) -> Result<Reply, ClientError> {
    let mut attempt = 0;
    loop {
        let start = Instant::now();
        let r = c.request(method, path, (method != "GET").then(|| body.clone())).await;
        let us = start.elapsed().as_micros().min(u32::MAX as u128) as u32;
        if r.as_ref().map_or(true, |r| r.status >= 400) {
            t.errors += 1;
        }
        match r {
            Ok(reply) if reply.status < 500 => {
                t.all_us.push(us);
                if log {
                    t.log_us.push(us);
                }
                return Ok(reply);
            }
            other => {
                attempt += 1;
                t.retries += 1;
                if attempt >= ATTEMPTS {
                    return other;
                }
                tokio::time::sleep(Duration::from_millis((20 * attempt).min(500))).await;
            }
        }
    }
}

async fn participant(
    c: &mut Client,
    kitchen: &Arc<Kitchen>,
    opts: &Options,
    duration_s: u32,
    pid: String,
    deadline: Instant,
    t: &mut Tally,
) -> Result<(), ClientError> {
    let r =
        timed(c, t, "POST", "/api/sessions", json!({ "participant_id": pid }).to_string().into_bytes(), false).await?;
    if r.status >= 300 {
        return Ok(());
    }
    let v = r.json();
    let (Some(key), Some(seed), Some(cond)) = (
        v["session"].as_str().map(str::to_string),
        v["seed"].as_u64(),
        v["condition"].as_str().and_then(|c| c.parse::<Condition>().ok()),
    ) else {
        t.errors += 1;
        return Ok(());
    };
    // The bot plays as the server's participant would: a batch's steps, then the batch.
    let options = kitchen::Options { duration_s, ..kitchen::Options::default() };
    let mut session = kitchen::Session::new(Arc::clone(kitchen), cond, seed, options);
    let mut bot = kitchen::Bot::new(opts.bot, seed);
    let header = kitchen::Log::new(&session, seed, &pid).header;
    let quoted = |line: &str| serde_json::to_string(line).expect("JSON");
    // Each line as a JSON string, once; batches are concatenations.
    let mut lines: Vec<String> = vec![quoted(&serde_json::to_string(&header).expect("JSON"))];
    let (max_steps, mut steps, mut idle, mut done) = (options.max_steps(), 0u32, 0, false);
    let path = format!("/api/sessions/{key}/log");
    let mut from = 0usize;
    let mut jitter = seed ^ 0x5eed;
    while !(done && from >= lines.len()) && Instant::now() < deadline {
        while !done && lines.len() < from + opts.batch as usize {
            if steps >= max_steps || idle >= 16 {
                let end = kitchen::LogEnd::new(steps as f64 * options.step_ms as f64, steps);
                lines.push(quoted(&end.to_line()));
                done = true;
                break;
            }
            match session.step(bot.choose(&session)) {
                kitchen::StepOutcome::Stepped(r) => {
                    lines.push(quoted(&serde_json::to_string(&*r).expect("JSON")));
                    steps += 1;
                    idle = 0;
                }
                kitchen::StepOutcome::Ignored => idle += 1,
            }
        }
        let to = (from + opts.batch as usize).min(lines.len());
        let mut body = format!("{{\"from\":{from},\"lines\":[").into_bytes();
        for (i, l) in lines[from..to].iter().enumerate() {
            if i > 0 {
                body.push(b',');
            }
            body.extend_from_slice(l.as_bytes());
        }
        body.extend_from_slice(b"]}");
        t.sent += (to - from) as u64;
        match timed(c, t, "POST", &path, body, true).await {
            Ok(r) if r.status == 200 => {
                let stored = r.json()["stored"].as_u64().unwrap_or(0) as usize;
                t.acked += stored.saturating_sub(from) as u64;
                from = stored.max(from);
                if opts.interval_ms > 0 {
                    // Uniform in [0.5, 1.5] x the interval: people do not post in lockstep
                    // (a fixed pause would make every group commit's clients arrive together again).
                    let u = (kitchen::splitmix64(&mut jitter) >> 11) as f64 / (1u64 << 53) as f64;
                    tokio::time::sleep(Duration::from_micros((opts.interval_ms as f64 * 1000.0 * (0.5 + u)) as u64))
                        .await;
                }
            }
            Ok(r) if r.status == 409 && r.json()["stored"].is_u64() => {
                from = r.json()["stored"].as_u64().unwrap_or(0) as usize; // resume where the server is
            }
            Ok(_) => return Ok(()),  // refused: counted as an error, not retried
            Err(_) => return Ok(()), // no instance answered (timed retried)
        }
    }
    t.sessions.push((key.clone(), from as u32));
    if from < lines.len() {
        return Ok(());
    }
    if opts.finish {
        let q = timed(
            c,
            t,
            "POST",
            &format!("/api/sessions/{key}/questionnaire"),
            answers().to_string().into_bytes(),
            false,
        )
        .await?;
        let f = timed(c, t, "POST", &format!("/api/sessions/{key}/finish"), b"{}".to_vec(), false).await?;
        if q.status != 200 || f.status != 200 {
            return Ok(());
        }
    }
    t.completed += 1;
    Ok(())
}

/// Run the load. Participant ids are `load-RUN-N` with a random run id.
pub async fn run(opts: Options) -> Result<Report, LoadError> {
    let addrs = opts.urls.iter().map(|u| loopback_addr(u)).collect::<Result<Vec<_>, _>>()?;
    if addrs.is_empty() {
        return Err(LoadError::Server("no server URL".into()));
    }
    let mut c = Client::failover(addrs.clone(), 0);
    let study = c.get("/api/study").await?;
    if study.status != 200 {
        return Err(LoadError::Server(format!("GET /api/study answered {}", study.status)));
    }
    let sv = study.json();
    let scenario = sv["scenario"].as_str().unwrap_or("").to_string();
    let duration_s = sv["duration_s"].as_u64().unwrap_or(120) as u32;
    let tables = c.get(&format!("/tables/{scenario}.json")).await?;
    let text = String::from_utf8_lossy(&tables.body);
    let tables =
        tables::Tables::from_json(&text).map_err(|e| LoadError::Server(format!("the server's tables: {e}")))?;
    let kitchen = Arc::new(Kitchen::new(tables).map_err(|e| LoadError::Server(e.to_string()))?);
    let run_id = study::ids::random_hex(4);
    let next = Arc::new(AtomicU32::new(0));
    let start = Instant::now();
    let deadline = start + Duration::from_secs(opts.max_seconds);
    let mut tasks = Vec::new();
    let workers = opts.concurrency.min(opts.participants).max(1);
    for w in 0..workers {
        let (next, kitchen, opts, run_id, addrs) =
            (Arc::clone(&next), Arc::clone(&kitchen), opts.clone(), run_id.clone(), addrs.clone());
        tasks.push(tokio::spawn(async move {
            // Paced participants start spread over one interval, as people arrive.
            if opts.interval_ms > 0 {
                tokio::time::sleep(Duration::from_micros(opts.interval_ms * 1000 * w as u64 / workers as u64)).await;
            }
            let mut t = Tally::default();
            let mut c = Client::failover(addrs, w as usize);
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= opts.participants || Instant::now() >= deadline {
                    break;
                }
                let pid = format!("load-{run_id}-{i}");
                if participant(&mut c, &kitchen, &opts, duration_s, pid, deadline, &mut t).await.is_err() {
                    t.errors += 1;
                }
            }
            t
        }));
    }
    let mut all = Tally::default();
    for task in tasks {
        let t = task.await.map_err(|e| LoadError::Server(e.to_string()))?;
        all.log_us.extend(t.log_us);
        all.all_us.extend(t.all_us);
        all.sent += t.sent;
        all.acked += t.acked;
        all.errors += t.errors;
        all.retries += t.retries;
        all.completed += t.completed;
        all.sessions.extend(t.sessions);
    }
    let seconds = start.elapsed().as_secs_f64();
    // Every acknowledged line must be held.
    let mut lost = 0u64;
    let mut check = Tally::default();
    for (key, acked) in &all.sessions {
        let r = timed(&mut c, &mut check, "GET", &format!("/api/sessions/{key}"), Vec::new(), false).await?;
        let stored = r.json()["stored"].as_u64().unwrap_or(0) as u32;
        lost += acked.saturating_sub(stored) as u64;
    }
    let started = next.load(Ordering::Relaxed).min(opts.participants);
    Ok(Report {
        participants: started,
        completed: all.completed,
        lines_sent: all.sent,
        lines_acknowledged: all.acked,
        lines_lost: lost,
        errors: all.errors,
        retries: all.retries,
        log_requests: all.log_us.len() as u64,
        seconds,
        lines_per_second: all.acked as f64 / seconds,
        requests_per_second: all.log_us.len() as f64 / seconds,
        log_latency_ms: Latency::of(all.log_us),
        all_latency_ms: Latency::of(all.all_us),
        timed_out: all.completed < opts.participants && Instant::now() >= deadline,
    })
}
