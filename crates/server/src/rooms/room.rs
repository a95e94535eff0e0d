//! One room: a task that owns the room's `CrowdSession` and runs its
//! rounds. A round resolves when every seat has a move, or
//! `round_deadline_ms` after its first move from a participant; a seat
//! without a move waits (`defaulted`). Each resolved round is committed to
//! the store before it is broadcast. A seat whose participant has been gone
//! for `reconnect_grace_s` is played by the robot's model of a compliant
//! human until the participant returns (from the next round on). The room
//! ends at its duration for everyone.

use std::sync::Arc;
use std::time::Duration;

use kitchen::crowd::{Controller, CrowdBot, CrowdLog, CrowdOutcome, CrowdRecord, CrowdSession, CrowdView, SeatRound};
use kitchen::{Condition, LogEnd};
use layout::{HumanId, HumanInput};
use tokio::sync::mpsc;
use tokio::time::Instant;

use room_wire::{Refusal, SeatState, ServerMsg, input_name, parse_input};
use study::ids::now_ms;
use study::rows::{Appended, Progress, RoomAppend, RoomRow};

use super::ctx::RoomCtx;

/// Where a connection's frames go.
pub type Outbox = mpsc::UnboundedSender<Arc<str>>;

/// Who runs a room.
pub(crate) enum Runner {
    /// This instance: its task.
    Here(mpsc::UnboundedSender<RoomMsg>),
    /// Another instance (its id) holds the room's lease.
    There(String),
}

/// What a room's task is told.
pub enum RoomMsg {
    /// A connection for `seat` (a reload replaces the seat's older one).
    Join {
        /// The seat.
        seat: u32,
        /// The connection's id.
        conn: u64,
        /// Its outbox.
        tx: Outbox,
    },
    /// A connection closed.
    Leave {
        /// The seat.
        seat: u32,
        /// The connection's id (an older one's close does not count).
        conn: u64,
    },
    /// The seat is ready to start.
    Ready {
        /// The seat.
        seat: u32,
    },
    /// A move.
    Move {
        /// The connection's seat.
        seat: u32,
        /// The connection (refusals go to it).
        conn: u64,
        /// The round it is for.
        round: u32,
        /// The input's name.
        input: String,
        /// The seat the client named, if any.
        claimed: Option<u32>,
    },
    /// Stop now (another instance holds the room's lease): nothing more is stored or sent.
    Stop,
}

struct Seat {
    conn: Option<(u64, Outbox)>,
    /// Gone since (no connection); `None` while connected.
    gone_since: Option<Instant>,
    controller: Controller,
    /// The controller for the round in progress (a returning participant takes over from the next).
    round_controller: Controller,
    simulated: bool,
    ready: bool,
    disconnects: u32,
    bot: CrowdBot,
    pending: Option<HumanInput>,
    /// The pending move came from the participant (not the bot, not the automatic withdrawal).
    moved: bool,
}

/// A room in progress.
pub struct Room {
    ctx: Arc<RoomCtx>,
    row: RoomRow,
    session: CrowdSession,
    seats: Vec<Seat>,
    /// Lines stored (header, rounds).
    stored: u32,
    /// Unix ms of the clock's start, once started.
    started_ms: Option<i64>,
    /// When the task took the room (the start timeout counts from here).
    opened: Instant,
    /// The current round's first move from a participant.
    first_move: Option<Instant>,
    /// When the current round opened.
    round_opened: Instant,
    last: Option<CrowdRecord>,
    view: CrowdView,
    done: bool,
}

/// Why a stored room cannot be resumed.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The stored log does not replay.
    #[error("room {room}: the stored log does not replay: {why}")]
    Log {
        /// Room key.
        room: String,
        /// Why.
        why: String,
    },
}

/// The per-human index of the tables `row` plays: its scenario version's,
/// rebuilt from the store if need be (the study file's for a room stored
/// before versions were kept).
pub async fn crowd_for(ctx: &RoomCtx, row: &RoomRow) -> Result<Arc<kitchen::Crowd>, ResumeError> {
    let err = |why: String| ResumeError::Log { room: row.room.clone(), why };
    let version = match &row.tables_hash {
        None => Some(ctx.versions.from_file()),
        Some(h) => ctx.versions.find(&ctx.store, h).await.map_err(|e| err(format!("{e:?}")))?,
    };
    version.and_then(|v| v.served.crowd.clone()).ok_or_else(|| {
        err(format!("its scenario version (tables {}) is not stored", row.tables_hash.as_deref().unwrap_or("?")))
    })
}

fn bot_seed(room_seed: u64, seat: usize) -> u64 {
    kitchen::participant_seed(room_seed ^ 0x5eed_b075, seat as u64 + 1)
}

impl Room {
    /// A room from its stored row and log (a new room holds no lines):
    /// every stored round is stepped again and must give the stored record,
    /// and the bots' choices are made again where they played.
    /// `crowd` is the per-human index of the room's scenario version ([`crowd_for`]).
    pub fn resume(
        ctx: Arc<RoomCtx>,
        crowd: Arc<kitchen::Crowd>,
        row: RoomRow,
        lines: &[String],
    ) -> Result<Room, ResumeError> {
        let err = |why: String| ResumeError::Log { room: row.room.clone(), why };
        let mut session =
            CrowdSession::new(crowd, row.condition, row.seed, ctx.options).map_err(|e| err(e.to_string()))?;
        let now = Instant::now();
        let mut seats: Vec<Seat> = row
            .seats
            .iter()
            .enumerate()
            .map(|(h, s)| Seat {
                conn: None,
                gone_since: Some(now),
                controller: if s.session.is_none() { Controller::Bot } else { Controller::Human },
                round_controller: if s.session.is_none() { Controller::Bot } else { Controller::Human },
                simulated: s.session.is_none(),
                ready: s.session.is_none(),
                disconnects: 0,
                bot: CrowdBot::new(ctx.rules.partner, h, bot_seed(row.seed, h)),
                pending: None,
                moved: false,
            })
            .collect();
        let mut last = None;
        if !lines.is_empty() {
            let log = CrowdLog::from_jsonl(&lines.join("\n")).map_err(|e| err(e.to_string()))?;
            if log.header.seed != row.seed || log.header.condition != row.condition {
                return Err(err("the header's seed or condition is not the room's".into()));
            }
            for logged in &log.steps {
                for (h, seat) in seats.iter_mut().enumerate() {
                    let info = logged.seats.get(h).copied();
                    if info.is_some_and(|i| i.controller == Controller::Bot) && !session.view().withdrawing[h] {
                        let chose = seat.bot.choose(&session);
                        if logged.inputs.get(h) != Some(&chose) && !info.is_some_and(|i| i.defaulted) {
                            return Err(err(format!(
                                "round {}: seat {} was the bot's, which chooses {:?}, not {:?}",
                                logged.index,
                                h + 1,
                                chose,
                                logged.inputs.get(h)
                            )));
                        }
                    }
                    if let Some(i) = info {
                        seat.disconnects = i.disconnects;
                        seat.controller = i.controller;
                        seat.round_controller = i.controller;
                    }
                }
                let CrowdOutcome::Stepped(rec) = session.step_at(&logged.inputs, logged.time_ms) else {
                    return Err(err(format!("round {}: the inputs are ignored", logged.index)));
                };
                if rec.state_hash != logged.state_hash {
                    return Err(err(format!("round {}: the state differs from the stored one", logged.index)));
                }
                last = Some(logged.clone());
            }
            if log.end.is_some() {
                return Err(err("the room has ended".into()));
            }
        }
        for s in seats.iter_mut().filter(|s| !s.simulated) {
            // Everyone has to come back after a restart; the seat waits its grace first.
            s.ready = !lines.is_empty();
        }
        let view = session.view();
        Ok(Room {
            ctx,
            stored: lines.len() as u32,
            started_ms: row.started_ms.filter(|_| !lines.is_empty()),
            row,
            session,
            seats,
            opened: now,
            first_move: None,
            round_opened: now,
            last,
            view,
            done: false,
        })
    }

    fn rounds(&self) -> u32 {
        self.stored.saturating_sub(1)
    }

    fn duration_ms(&self) -> i64 {
        self.ctx.options.base.duration_s as i64 * 1000
    }

    fn remaining_ms(&self) -> u64 {
        match self.started_ms {
            Some(t) => (self.duration_ms() - (now_ms() - t)).max(0) as u64,
            None => self.duration_ms() as u64,
        }
    }

    fn seat_states(&self) -> Vec<SeatState> {
        self.seats
            .iter()
            .map(|s| SeatState {
                controller: s.controller,
                connected: s.conn.is_some(),
                simulated: s.simulated,
                pending: s.pending.is_some(),
            })
            .collect()
    }

    fn send(&self, seat: usize, text: Arc<str>) {
        if let Some((_, tx)) = &self.seats[seat].conn {
            let _ = tx.send(text);
        }
    }

    fn broadcast(&self, text: String) {
        let text: Arc<str> = text.into();
        for h in 0..self.seats.len() {
            self.send(h, Arc::clone(&text));
        }
    }

    fn state_for(&self, seat: u32) -> String {
        ServerMsg::State {
            room: self.row.room.clone(),
            seat,
            condition: self.row.condition.name().to_string(),
            round: self.rounds(),
            started: self.started_ms.is_some(),
            remaining_ms: self.remaining_ms(),
            view: self.view.clone(),
            seats: self.seat_states(),
            last: self.last.clone().map(Box::new),
        }
        .text()
    }

    fn refuse(&self, seat: u32, conn: u64, code: Refusal) {
        if let Some((c, tx)) = &self.seats[seat as usize].conn
            && *c == conn
        {
            let _ = tx.send(ServerMsg::refusal(code).into());
        }
    }

    /// The next time something is due: the start, a grace running out, the round's deadline, the end.
    fn next_wake(&self) -> Instant {
        if self.complete() {
            return Instant::now();
        }
        let mut t = Instant::now() + Duration::from_secs(3600);
        let grace = Duration::from_secs(self.ctx.rules.reconnect_grace_s as u64);
        for s in &self.seats {
            if let (Some(g), Controller::Human) = (s.gone_since, s.controller) {
                t = t.min(g + grace);
            }
        }
        match self.started_ms {
            None => t = t.min(self.opened + Duration::from_secs(self.ctx.rules.start_timeout_s as u64)),
            Some(_) => {
                t = t.min(Instant::now() + Duration::from_millis(self.remaining_ms()));
                let deadline = Duration::from_millis(self.ctx.rules.round_deadline_ms as u64);
                if let Some(f) = self.first_move {
                    t = t.min(f + deadline);
                } else if !self.any_human_controlled() {
                    t = t.min(self.round_opened + deadline);
                }
            }
        }
        t
    }

    /// Every seat has its move and a participant plays one of them (its
    /// move came, or it withdraws by itself): resolve now. Bots alone are
    /// paced by the deadline.
    fn complete(&self) -> bool {
        self.started_ms.is_some()
            && self.seats.iter().all(|s| s.pending.is_some())
            && (self.seats.iter().any(|s| s.moved) || self.any_human_controlled())
    }

    fn any_human_controlled(&self) -> bool {
        self.seats.iter().any(|s| s.round_controller == Controller::Human)
    }

    /// Run until the room ends.
    pub async fn run(mut self, mut rx: mpsc::UnboundedReceiver<RoomMsg>) {
        if self.started_ms.is_some() {
            self.open_round();
        }
        let mut stop = self.ctx.stopping.clone();
        while !self.done {
            let wake = self.next_wake();
            tokio::select! {
                m = rx.recv() => match m {
                    Some(m) => self.handle(m).await,
                    None => break,
                },
                _ = tokio::time::sleep_until(wake) => self.tick().await,
                _ = async { stop.wait_for(|s| *s).await.is_ok() } => break,
            }
        }
    }

    async fn handle(&mut self, m: RoomMsg) {
        match m {
            RoomMsg::Stop => self.done = true,
            RoomMsg::Join { seat, conn, tx } => {
                let s = &mut self.seats[seat as usize];
                s.conn = Some((conn, tx));
                s.gone_since = None;
                if s.controller == Controller::Bot && !s.simulated {
                    s.controller = Controller::Human;
                }
                let matched = ServerMsg::Matched {
                    room: self.row.room.clone(),
                    seat,
                    condition: self.row.condition.name().to_string(),
                    humans: self.row.humans,
                    simulated: self.seats.iter().map(|s| s.simulated).collect(),
                    tables: Some(format!(
                        "tables/{}.json",
                        crate::versions::file_key(&self.session.crowd().kitchen().tables().content_hash)
                    )),
                }
                .text();
                self.send(seat as usize, matched.into());
                let text: Arc<str> = self.state_for(seat).into();
                self.send(seat as usize, text);
                self.broadcast(ServerMsg::Seats { seats: self.seat_states() }.text());
            }
            RoomMsg::Leave { seat, conn } => {
                let s = &mut self.seats[seat as usize];
                if s.conn.as_ref().is_some_and(|(c, _)| *c == conn) {
                    s.conn = None;
                    s.gone_since = Some(Instant::now());
                    s.disconnects += 1;
                    self.broadcast(ServerMsg::Seats { seats: self.seat_states() }.text());
                }
            }
            RoomMsg::Ready { seat } => {
                self.seats[seat as usize].ready = true;
                if self.started_ms.is_none() && self.seats.iter().all(|s| s.ready) {
                    self.start().await;
                }
            }
            RoomMsg::Move { seat, conn, round, input, claimed } => {
                let code = self.take_move(seat, round, &input, claimed);
                match code {
                    Err(code) => self.refuse(seat, conn, code),
                    Ok(input) => {
                        self.broadcast(ServerMsg::Pending { seat, round, input: input_name(input).to_string() }.text());
                        if self.complete() {
                            self.resolve().await;
                        }
                    }
                }
            }
        }
    }

    fn take_move(&mut self, seat: u32, round: u32, input: &str, claimed: Option<u32>) -> Result<HumanInput, Refusal> {
        if claimed.is_some_and(|c| c != seat) {
            return Err(Refusal::WrongSeat);
        }
        if self.done || self.remaining_ms() == 0 && self.started_ms.is_some() {
            return Err(Refusal::RoomEnded);
        }
        if self.started_ms.is_none() {
            return Err(Refusal::NotStarted);
        }
        if round != self.rounds() {
            return Err(Refusal::StaleRound);
        }
        let input = parse_input(input).ok_or(Refusal::Malformed)?;
        let h = seat as usize;
        if self.view.withdrawing[h] {
            return Err(Refusal::Withdrawing);
        }
        if self.seats[h].pending.is_some() {
            return Err(Refusal::AlreadyMoved);
        }
        let layout = self.session.crowd().kitchen().layout();
        if layout.human_step_of(HumanId(seat), self.view.humans[h], input).is_none() {
            return Err(Refusal::MoveDoesNothing);
        }
        let s = &mut self.seats[h];
        s.pending = Some(input);
        s.moved = true;
        self.first_move.get_or_insert_with(Instant::now);
        Ok(input)
    }

    async fn tick(&mut self) {
        let now = Instant::now();
        let grace = Duration::from_secs(self.ctx.rules.reconnect_grace_s as u64);
        let mut changed = false;
        for h in 0..self.seats.len() {
            let s = &mut self.seats[h];
            if s.controller == Controller::Human && s.gone_since.is_some_and(|g| g + grace <= now) {
                s.controller = Controller::Bot;
                s.ready = true;
                changed = true;
                // Mid-round, the bot takes this round too if the seat has no move.
                if self.started_ms.is_some() && s.pending.is_none() {
                    s.round_controller = Controller::Bot;
                    self.bot_move(h);
                }
            }
        }
        if changed {
            self.broadcast(ServerMsg::Seats { seats: self.seat_states() }.text());
        }
        match self.started_ms {
            None => {
                let all_ready = self.seats.iter().all(|s| s.ready);
                if all_ready || now >= self.opened + Duration::from_secs(self.ctx.rules.start_timeout_s as u64) {
                    self.start().await;
                }
            }
            Some(_) if self.remaining_ms() == 0 => self.finish().await,
            Some(_) => {
                let deadline = Duration::from_millis(self.ctx.rules.round_deadline_ms as u64);
                let due = match self.first_move {
                    Some(f) => f + deadline <= now,
                    None => !self.any_human_controlled() && self.round_opened + deadline <= now,
                };
                if due || self.complete() {
                    self.resolve().await;
                }
            }
        }
    }

    /// The bot's move for seat `h` in the current round.
    fn bot_move(&mut self, h: usize) {
        let input = if self.view.withdrawing[h] {
            SeatRound::default_input(true)
        } else {
            self.seats[h].bot.choose(&self.session)
        };
        self.seats[h].pending = Some(input);
    }

    /// A new round: each seat's controller for it, the bots' moves and the automatic withdrawals.
    fn open_round(&mut self) {
        self.first_move = None;
        self.round_opened = Instant::now();
        for h in 0..self.seats.len() {
            let s = &mut self.seats[h];
            s.pending = None;
            s.moved = false;
            s.round_controller = s.controller;
            if s.round_controller == Controller::Bot {
                self.bot_move(h);
            } else if self.view.withdrawing[h] {
                self.seats[h].pending = Some(SeatRound::default_input(true));
            }
        }
    }

    /// Commit `lines`; retried while the database is away. `false`: the
    /// room cannot go on here (another writer moved it, or it is gone).
    async fn commit(&mut self, lines: Vec<String>, ended: bool) -> bool {
        let duration_ms = ended.then(|| self.duration_ms() as f64);
        let seats: Vec<(String, Progress)> = self
            .row
            .seats
            .iter()
            .enumerate()
            .filter_map(|(h, s)| {
                let c = &self.session.state().counters[h];
                let st = self.session.state();
                s.session.clone().map(|k| {
                    (
                        k,
                        Progress {
                            steps: st.steps,
                            violations: c.violations,
                            collisions: c.collisions,
                            human_burgers: c.burgers,
                            robot_burgers: st.robot_burgers,
                            advice_shown: c.advice_shown,
                            advice_followed: c.advice_followed,
                            duration_ms,
                            pauses: 0,
                            paused_ms: 0.0,
                        },
                    )
                })
            })
            .collect();
        let n = lines.len() as u32;
        let mut backoff = Duration::from_millis(50);
        loop {
            let a = RoomAppend {
                rid: self.row.id,
                from: self.stored,
                lines: lines.clone(),
                ended,
                seats: seats.clone(),
                now_ms: now_ms(),
                runner: self.ctx.instance.clone(),
            };
            match self.ctx.store.append_room(a).await {
                Ok(Appended::Stored) => {
                    self.stored += n;
                    return true;
                }
                Ok(other) => {
                    tracing::error!(room = %self.row.room, "the stored log moved ({other:?}); the room stops here");
                    return false;
                }
                Err(e) => {
                    tracing::warn!(room = %self.row.room, "cannot store a round ({e}); trying again");
                    tokio::time::sleep(backoff).await;
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                }
            }
        }
    }

    async fn start(&mut self) {
        let ids: Vec<String> = self.row.seats.iter().map(|s| s.participant_id.clone()).collect();
        let log = CrowdLog::new(&self.session, self.row.seed, &self.row.room, &ids);
        let header = log.to_jsonl().lines().next().expect("a header").to_string();
        if !self.commit(vec![header], false).await {
            self.done = true;
            return;
        }
        self.started_ms = Some(now_ms());
        self.open_round();
        for h in 0..self.seats.len() {
            let text: Arc<str> = self.state_for(h as u32).into();
            self.send(h, text);
        }
    }

    async fn resolve(&mut self) {
        let k = self.seats.len();
        let mut inputs = Vec::with_capacity(k);
        let mut info = Vec::with_capacity(k);
        for (h, s) in self.seats.iter().enumerate() {
            let defaulted = s.pending.is_none();
            inputs.push(s.pending.unwrap_or(SeatRound::default_input(self.view.withdrawing[h])));
            info.push(SeatRound { controller: s.round_controller, defaulted, disconnects: s.disconnects });
        }
        let time_ms = self.started_ms.map(|t| (now_ms() - t).max(0) as f64);
        let mut rec = match self.session.step_at(&inputs, time_ms) {
            CrowdOutcome::Stepped(r) => *r,
            CrowdOutcome::Ignored => {
                // Every move was checked when it came, so this is a bug; the round waits.
                tracing::error!(room = %self.row.room, "round {} was ignored by the kitchen", self.rounds());
                self.open_round();
                return;
            }
        };
        rec.seats = info;
        let line = serde_json::to_string(&rec).expect("records serialise");
        if !self.commit(vec![line], false).await {
            self.done = true;
            return;
        }
        self.view = self.session.view();
        self.last = Some(rec);
        self.open_round();
        let text = ServerMsg::Round {
            record: Box::new(self.last.clone().expect("just set")),
            view: self.view.clone(),
            remaining_ms: self.remaining_ms(),
            seats: self.seat_states(),
        }
        .text();
        self.broadcast(text);
    }

    async fn finish(&mut self) {
        let end = LogEnd::new(self.duration_ms() as f64, self.session.state().steps).to_line();
        if self.commit(vec![end], true).await {
            self.broadcast(
                ServerMsg::End { room: self.row.room.clone(), rounds: self.rounds().saturating_sub(1) }.text(),
            );
        }
        self.done = true;
    }

    /// The room's row id.
    pub fn rid(&self) -> i64 {
        self.row.id
    }

    /// The room's condition.
    pub fn condition(&self) -> Condition {
        self.row.condition
    }
}
