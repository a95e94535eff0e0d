//! `adviser loadtest --humans 2`: simulated rooms. Each room is one task
//! holding its participants' sockets: every participant creates a session
//! over HTTP, connects, is matched, says ready, and moves a think time
//! after each round it sees. The task knows when each seat's move went out,
//! so a round's latency is measured as people feel it: from the last
//! move sent to the round arriving. At the end every participant's stored
//! room must hold every round it was shown.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::json;

use crate::http::{Client, loopback_addr};
use crate::report::{Latency, LoadError};
use crate::socket::{RoomClient, RoomSender, cycle_move};

/// What to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// The server URL.
    pub url: String,
    /// Rooms at once.
    pub rooms: u32,
    /// Humans per room (the study's).
    pub humans: u32,
    /// Think time before each move (ms), the participants' pace.
    pub think_ms: u64,
    /// Stop after this long.
    pub max_seconds: u64,
}

/// What a run measured.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Report {
    /// Rooms started.
    pub rooms: u32,
    /// Participants.
    pub participants: u32,
    /// Rooms that reached their end.
    pub rooms_finished: u32,
    /// Rounds resolved (as the participants saw them).
    pub rounds: u64,
    /// Rounds shown to a participant that its room's stored log does not hold (must be 0).
    pub rounds_lost: u64,
    /// Refusals and failures.
    pub errors: u64,
    /// Refusals by code.
    pub refusals: std::collections::BTreeMap<String, u64>,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Rounds per second over all rooms.
    pub rounds_per_second: f64,
    /// Last move sent -> round arrived, over rounds where every seat moved.
    pub round_latency_ms: Latency,
    /// The run stopped at `max_seconds` before every room ended.
    pub timed_out: bool,
}

struct Seat {
    tx: RoomSender,
    session: String,
    seat: u32,
    round: u32,
    withdrawing: bool,
    pending: bool,
    ended: bool,
    seen: u32,
    due: Option<Instant>,
}

#[derive(Default)]
struct Tally {
    us: Vec<u32>,
    rounds: u64,
    errors: u64,
    finished: u32,
    sessions: Vec<(String, u32)>,
    codes: std::collections::BTreeMap<String, u64>,
}

async fn room(addr: std::net::SocketAddr, opts: &Options, run: &str, r: u32, deadline: Instant) -> Tally {
    let mut t = Tally::default();
    let (in_tx, mut inbox) = tokio::sync::mpsc::unbounded_channel();
    let Some(mut seats) = join(addr, opts, run, r, &in_tx, &mut t).await else { return t };
    drop(in_tx);
    let mut rounds = Rounds {
        sent: HashMap::new(),
        measured: std::collections::HashSet::new(),
        k: seats.len(),
        think: Duration::from_millis(opts.think_ms),
    };
    while !seats.iter().all(|s| s.ended) && Instant::now() < deadline {
        let now = Instant::now();
        for (i, s) in seats.iter_mut().enumerate() {
            if s.due.is_some_and(|d| now >= d) {
                s.due = None;
                if !s.withdrawing && !s.pending && !s.ended {
                    if s.tx.send_move(s.round, cycle_move(s.round, s.seat)).await.is_err() {
                        t.errors += 1;
                    }
                    s.pending = true;
                    rounds.sent.entry(s.round).or_insert_with(|| vec![None; rounds.k])[i] = Some(Instant::now());
                }
            }
        }
        let wake = seats.iter().filter_map(|s| s.due).min().unwrap_or(deadline).min(deadline);
        let (i, v, arrived) = tokio::select! {
            m = inbox.recv() => match m { Some(m) => m, None => break },
            _ = tokio::time::sleep_until(wake.into()) => continue,
        };
        rounds.on_message(&mut seats[i], i, &v, arrived, &mut t).await;
    }
    if seats.iter().all(|s| s.ended) {
        t.finished += 1;
    }
    t.rounds = seats.iter().map(|s| s.seen as u64).max().unwrap_or(0);
    for s in seats {
        t.sessions.push((s.session.clone(), s.seen));
        s.tx.close().await;
    }
    t
}

/// Open a session and a socket for each seat of room `r`, their messages
/// to `in_tx`; `None` (the error counted in `t`) if one cannot be had.
async fn join(
    addr: std::net::SocketAddr,
    opts: &Options,
    run: &str,
    r: u32,
    in_tx: &Inbox,
    t: &mut Tally,
) -> Option<Vec<Seat>> {
    let mut c = Client::new(addr);
    let mut seats = Vec::new();
    for h in 0..opts.humans {
        let pid = format!("rooms-{run}-{r}-{h}");
        let reply = match c.post("/api/sessions", &json!({ "participant_id": pid })).await {
            Ok(rep) if rep.status == 200 || rep.status == 201 => rep,
            other => {
                eprintln!(
                    "room {r}: a session was refused: {:?}",
                    other.map(|x| (x.status, String::from_utf8_lossy(&x.body).to_string()))
                );
                t.errors += 1;
                return None;
            }
        };
        let session = reply.json()["session"].as_str().unwrap_or_default().to_string();
        match RoomClient::connect(addr, &session).await {
            Ok(ws) => seats.push(Seat {
                tx: ws.split(h as usize, in_tx.clone()),
                session,
                seat: 0,
                round: 0,
                withdrawing: false,
                pending: false,
                ended: false,
                seen: 0,
                due: None,
            }),
            Err(e) => {
                eprintln!("room {r}: cannot connect: {e}");
                t.errors += 1;
                return None;
            }
        }
    }
    Some(seats)
}

/// Where every seat's socket messages arrive: (seat, message, when).
type Inbox = tokio::sync::mpsc::UnboundedSender<(usize, serde_json::Value, Instant)>;

/// A room's rounds while it runs: when each seat's move for a round went
/// out, and which rounds were measured.
struct Rounds {
    sent: HashMap<u32, Vec<Option<Instant>>>,
    measured: std::collections::HashSet<u32>,
    /// Seats.
    k: usize,
    think: Duration,
}

impl Rounds {
    /// Seat `i` (`s`) got message `v` at `arrived`.
    async fn on_message(&mut self, s: &mut Seat, i: usize, v: &serde_json::Value, arrived: Instant, t: &mut Tally) {
        match v["type"].as_str().unwrap_or("") {
            "matched" => {
                s.seat = v["seat"].as_u64().unwrap_or(0) as u32;
                if s.tx.send(&room_wire::ClientMsg::Ready).await.is_err() {
                    t.errors += 1;
                }
            }
            "state" => {
                s.round = v["round"].as_u64().unwrap_or(0) as u32;
                s.withdrawing = v["view"]["withdrawing"][s.seat as usize] == true;
                s.pending = v["seats"][s.seat as usize]["pending"] == true;
                if v["started"] == true {
                    s.due = Some(arrived + self.think);
                }
            }
            "round" => {
                let index = v["record"]["index"].as_u64().unwrap_or(0) as u32;
                s.round = index + 1;
                s.seen = s.round;
                s.withdrawing = v["view"]["withdrawing"][s.seat as usize] == true;
                s.pending = v["seats"][s.seat as usize]["pending"] == true;
                s.due = Some(arrived + self.think);
                // The first seat to see a round measures it, from the last move sent for it.
                let first = self.measured.insert(index);
                if let Some(times) = self.sent.remove(&index).filter(|_| first) {
                    let defaulted =
                        v["record"]["seats"].as_array().is_some_and(|a| a.iter().any(|x| x["defaulted"] == true));
                    // Seats withdrawing by themselves send nothing; the last move sent completed the round.
                    if !defaulted && times.iter().any(Option::is_some) {
                        let last = times.iter().flatten().max().copied().unwrap_or(arrived);
                        t.us.push(arrived.saturating_duration_since(last).as_micros().min(u32::MAX as u128) as u32);
                    }
                }
            }
            "error" => match v["code"].as_str() {
                Some("move_does_nothing") => {
                    // Into a wall: a person presses another key.
                    if s.tx.send_move(s.round, "wait").await.is_err() {
                        t.errors += 1;
                    }
                    self.sent.entry(s.round).or_insert_with(|| vec![None; self.k])[i] = Some(Instant::now());
                }
                Some("withdrawing") | Some("already_moved") | Some("room_ended") => {}
                other => {
                    t.errors += 1;
                    *t.codes.entry(other.unwrap_or("?").to_string()).or_default() += 1;
                }
            },
            "end" => s.ended = true,
            "closed" => {
                if !s.ended {
                    t.errors += 1;
                }
                s.ended = true;
            }
            _ => {}
        }
    }
}

/// Run rooms against a server whose study has several humans per room.
pub async fn run(opts: Options) -> Result<Report, LoadError> {
    let addr = loopback_addr(&opts.url)?;
    let mut c = Client::new(addr);
    let study = c.get("/api/study").await?;
    if study.status != 200 {
        return Err(LoadError::Server(format!("GET /api/study answered {}", study.status)));
    }
    let humans = study.json()["humans"].as_u64().unwrap_or(1) as u32;
    if humans != opts.humans {
        return Err(LoadError::Server(format!(
            "the server's study has {humans} human(s) per game, not --humans {}",
            opts.humans
        )));
    }
    let run = study::ids::random_hex(4);
    let start = Instant::now();
    let deadline = start + Duration::from_secs(opts.max_seconds);
    let tasks: Vec<_> = (0..opts.rooms)
        .map(|r| {
            let (opts, run) = (opts.clone(), run.clone());
            tokio::spawn(async move { room(addr, &opts, &run, r, deadline).await })
        })
        .collect();
    let mut all = Tally::default();
    for task in tasks {
        let t = task.await.map_err(|e| LoadError::Server(e.to_string()))?;
        all.us.extend(t.us);
        all.rounds += t.rounds;
        all.errors += t.errors;
        all.finished += t.finished;
        all.sessions.extend(t.sessions);
        for (k, v) in t.codes {
            *all.codes.entry(k).or_default() += v;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    // Every round a participant was shown must be stored.
    let mut lost = 0u64;
    for (session, seen) in &all.sessions {
        let stored = match c.get(&format!("/api/sessions/{session}")).await {
            Ok(r) if r.status == 200 => r.json()["room"]["rounds"].as_u64().unwrap_or(0) as u32,
            _ => 0,
        };
        lost += u64::from(seen.saturating_sub(stored));
    }
    Ok(Report {
        rooms: opts.rooms,
        participants: opts.rooms * opts.humans,
        rooms_finished: all.finished,
        rounds: all.rounds,
        rounds_lost: lost,
        errors: all.errors,
        refusals: all.codes,
        seconds,
        rounds_per_second: all.rounds as f64 / seconds.max(1e-9),
        round_latency_ms: Latency::of(all.us),
        timed_out: all.finished < opts.rooms,
    })
}
