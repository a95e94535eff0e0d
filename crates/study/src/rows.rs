//! The records the store reads and writes (no SQL here: `store` owns that),
//! and what a stored row says about itself: its status and its times.

use kitchen::Condition;

/// Durability of a commit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// `synchronous=FULL`: an acknowledged record survives power loss.
    Full,
    /// `synchronous=NORMAL`: survives a crash of the process, not of the machine (baseline only).
    Normal,
}

/// One session as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionRow {
    /// Row id (internal).
    pub id: i64,
    /// Session key (hex).
    pub session: String,
    /// Study id.
    pub study: String,
    /// Participant id.
    pub participant_id: String,
    /// Platform `STUDY_ID`.
    pub platform_study_id: Option<String>,
    /// Platform `SESSION_ID`.
    pub platform_session_id: Option<String>,
    /// Condition.
    pub condition: Condition,
    /// Seed.
    pub seed: u64,
    /// Scenario id.
    pub scenario: String,
    /// Tables hash.
    pub tables_hash: String,
    /// Session length (s).
    pub duration_s: u32,
    /// The browser's user agent at creation.
    pub user_agent: String,
    /// Created (Unix ms).
    pub created_ms: i64,
    /// Last activity (Unix ms).
    pub last_seen_ms: i64,
    /// Log lines held.
    pub stored: u32,
    /// The end line is stored.
    pub ended: bool,
    /// Result counters derived by replay.
    pub progress: Progress,
    /// Validated answers (JSON object), if saved.
    pub answers: Option<String>,
    /// When the answers were saved.
    pub answers_ms: Option<i64>,
    /// When the participant finished.
    pub finished_ms: Option<i64>,
    /// The completion code given out.
    pub completion_code: Option<String>,
    /// Started from a pilot link: kept out of balance, counts and the cap.
    pub pilot: bool,
    /// When the log header was stored (the game started).
    pub started_ms: Option<i64>,
    /// When the end line was stored (the game finished).
    pub ended_ms: Option<i64>,
    /// How the session ended when it did not simply finish: failed the
    /// check, timed out (both unfinished), or partner lost (finished).
    pub outcome: Option<crate::outcome::Outcome>,
    /// When `outcome` was recorded.
    pub outcome_ms: Option<i64>,
    /// The comprehension check, if the study has one and it was tried.
    pub check: Option<CheckRecord>,
    /// The sound check (the `sound` condition's, schema 10), if it was tried.
    pub sound: Option<SoundCheck>,
    /// The language the participant was shown (schema 7; English for
    /// sessions stored before it).
    pub language: kitchen::words::Language,
}

/// A participant who declined consent (no session is made for them).
#[derive(Clone, Debug, PartialEq)]
pub struct DeclineRow {
    /// Row id (internal; 0 for a new one).
    pub id: i64,
    /// Study id.
    pub study: String,
    /// Participant id.
    pub participant_id: String,
    /// Platform `STUDY_ID`.
    pub platform_study_id: Option<String>,
    /// Platform `SESSION_ID`.
    pub platform_session_id: Option<String>,
    /// The browser's user agent.
    pub user_agent: String,
    /// When (Unix ms).
    pub created_ms: i64,
    /// From a pilot link.
    pub pilot: bool,
    /// The code given out (the study file's `[outcomes.declined]`), if any.
    pub completion_code: Option<String>,
}

/// A session's comprehension check as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckRecord {
    /// Tries made.
    pub tries: u32,
    /// Passed (`Some(true)`), failed with no tries left (`Some(false)`), or
    /// still trying (`None`).
    pub passed: Option<bool>,
    /// Questions answered right at the first try.
    pub first_right: u32,
    /// The last try's answers (JSON object: question id to option index).
    pub answers: String,
}

/// A session's sound check as stored: the `sound` condition's participant
/// hears a few tones and says how many.
#[derive(Clone, Debug, PartialEq)]
pub struct SoundCheck {
    /// Tries made.
    pub tries: u32,
    /// Heard (`Some(true)`: the right count), could not hear with no tries
    /// left (`Some(false)`: the session ends as `cannot-take-part`), or
    /// still trying (`None`).
    pub heard: Option<bool>,
    /// Every try, in order (JSON array of `{"tones", "answer", "audio"}`:
    /// the tones played, the count answered, 0 for "I heard nothing", and
    /// the page's audio state or why it could not start).
    pub tries_json: String,
}

/// What replaying the stored log gives (the per-participant result).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Steps.
    pub steps: u32,
    /// Violations.
    pub violations: u32,
    /// Collisions.
    pub collisions: u32,
    /// Human burgers.
    pub human_burgers: u32,
    /// Robot burgers.
    pub robot_burgers: u32,
    /// Steps with advice shown.
    pub advice_shown: u32,
    /// Steps with advice followed.
    pub advice_followed: u32,
    /// Session length from the end line.
    pub duration_ms: Option<f64>,
    /// Pauses of the game clock.
    pub pauses: u32,
    /// Time paused (ms).
    pub paused_ms: f64,
}

impl Progress {
    /// From a session's counters and the log's pauses.
    pub fn of(c: &kitchen::Counters, duration_ms: Option<f64>, events: &kitchen::EventCheck) -> Progress {
        Progress {
            pauses: events.pauses,
            paused_ms: events.paused_ms,
            steps: c.steps,
            violations: c.violations,
            collisions: c.collisions,
            human_burgers: c.human_burgers,
            robot_burgers: c.robot_burgers,
            advice_shown: c.advice_shown,
            advice_followed: c.advice_followed,
            duration_ms,
        }
    }
}

/// A session to create (assignment happens in the writer, so it is serialised).
#[derive(Clone, Debug)]
pub struct NewSession {
    /// Fresh key.
    pub session: String,
    /// Study id.
    pub study: String,
    /// Participant id.
    pub participant_id: String,
    /// Platform `STUDY_ID`.
    pub platform_study_id: Option<String>,
    /// Platform `SESSION_ID`.
    pub platform_session_id: Option<String>,
    /// The conditions to balance over (the study's).
    pub conditions: Vec<Condition>,
    /// A forced condition (must be one of `conditions`).
    pub forced: Option<Condition>,
    /// Fresh seed.
    pub seed: u64,
    /// Random bits to break ties between equally filled conditions.
    pub tie_break: u64,
    /// Scenario id.
    pub scenario: String,
    /// Tables hash.
    pub tables_hash: String,
    /// Session length.
    pub duration_s: u32,
    /// User agent.
    pub user_agent: String,
    /// Now (Unix ms).
    pub now_ms: i64,
    /// Sessions idle since before this and unfinished are abandoned.
    pub abandoned_before_ms: i64,
    /// The study's cap.
    pub max_participants: Option<u32>,
    /// Sessions created before this that posted no step do not count.
    pub unstarted_before_ms: i64,
    /// A pilot session (from a signed pilot link): it does not count, and
    /// the cap does not apply to it.
    pub pilot: bool,
    /// The participant's language (one of the study's).
    pub language: kitchen::words::Language,
}

/// The outcome of a session request.
#[derive(Clone, Debug, PartialEq)]
pub enum Created {
    /// A new session.
    New(SessionRow),
    /// The participant's unfinished session, resumed.
    Resumed(SessionRow),
    /// The participant has finished a session already.
    AlreadyParticipated,
    /// The study has its participants.
    Full,
}

impl NewSession {
    /// The condition a new session gets from the active sessions per
    /// condition (`counts`: condition name, sessions), or `None` when the
    /// study is full. Both backends call this inside the transaction that
    /// inserts the session, so the counts are the database's, not one
    /// instance's.
    pub fn assign(&self, counts: &[(String, u32)]) -> Option<Condition> {
        let mut per: Vec<(Condition, u32)> = self.conditions.iter().map(|&c| (c, 0)).collect();
        let mut active = 0u32;
        for (c, k) in counts {
            active += k;
            if let Some(e) = per.iter_mut().find(|e| e.0.name() == c) {
                e.1 = *k;
            }
        }
        if !self.pilot && self.max_participants.is_some_and(|m| active >= m) {
            return None;
        }
        Some(balanced(&per, self.forced, self.tie_break))
    }
}

/// The forced condition, else one of the least filled (`per`: condition,
/// count, in the study's order), the tie broken by `tie_break`.
fn balanced(per: &[(Condition, u32)], forced: Option<Condition>, tie_break: u64) -> Condition {
    match forced {
        Some(c) => c,
        None => {
            let least = per.iter().map(|e| e.1).min().unwrap_or(0);
            let tied: Vec<Condition> = per.iter().filter(|e| e.1 == least).map(|e| e.0).collect();
            tied[(tie_break % tied.len() as u64) as usize]
        }
    }
}

/// One room of a study with several humans, as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct RoomRow {
    /// Row id (internal).
    pub id: i64,
    /// Room key (hex), also the log's session id.
    pub room: String,
    /// Study id.
    pub study: String,
    /// The room's condition (every seat's).
    pub condition: Condition,
    /// Seed of the room's session.
    pub seed: u64,
    /// Seats.
    pub humans: u32,
    /// A pilot room (every participant came from a pilot link).
    pub pilot: bool,
    /// Matched (Unix ms).
    pub created_ms: i64,
    /// The log header stored: the room's clock runs.
    pub started_ms: Option<i64>,
    /// The end line stored.
    pub ended_ms: Option<i64>,
    /// Log lines held.
    pub stored: u32,
    /// Its seats, in order.
    pub seats: Vec<SeatRow>,
    /// Why the room could not go on (its stored log did not replay).
    pub failed: Option<String>,
    /// The tables of the scenario version it plays (`None`: stored before
    /// schema 9, when a study had one version: its study file's).
    pub tables_hash: Option<String>,
}

impl RoomRow {
    /// Seats simulated from the start (no participant came in time).
    pub fn simulated(&self) -> u32 {
        self.seats.iter().filter(|s| s.session.is_none()).count() as u32
    }

    /// `waiting` (matched, clock not started), `playing`, `finished`, or
    /// `failed` (its stored log did not replay).
    pub fn status(&self) -> &'static str {
        if self.failed.is_some() {
            return "failed";
        }
        match (self.started_ms, self.ended_ms) {
            (_, Some(_)) => "finished",
            (Some(_), None) => "playing",
            (None, None) => "waiting",
        }
    }
}

/// One seat of a room.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeatRow {
    /// 0-based (human `seat + 1` of the log).
    pub seat: u32,
    /// The participant's session key; `None`: simulated from the start.
    pub session: Option<String>,
    /// The participant id (a simulated seat's is made up, `sim-...`).
    pub participant_id: String,
}

/// A room to create: its condition is decided in the writer, balanced over
/// the study's rooms.
#[derive(Clone, Debug)]
pub struct NewRoom {
    /// Fresh key.
    pub room: String,
    /// Study id.
    pub study: String,
    /// The conditions to balance over.
    pub conditions: Vec<Condition>,
    /// A forced condition (pilot links).
    pub forced: Option<Condition>,
    /// Random bits to break ties.
    pub tie_break: u64,
    /// Fresh seed.
    pub seed: u64,
    /// The seats, in order.
    pub seats: Vec<SeatRow>,
    /// A pilot room: not counted for balance.
    pub pilot: bool,
    /// Now (Unix ms).
    pub now_ms: i64,
    /// The tables of the scenario version it plays (the current one).
    pub tables_hash: String,
}

impl NewRoom {
    /// The room's condition from the non-pilot rooms per condition.
    pub fn assign(&self, counts: &[(String, u32)]) -> Condition {
        let per: Vec<(Condition, u32)> = self
            .conditions
            .iter()
            .map(|&c| (c, counts.iter().find(|(n, _)| n == c.name()).map_or(0, |e| e.1)))
            .collect();
        balanced(&per, self.forced, self.tie_break)
    }
}

/// What creating a room did.
#[derive(Clone, Debug, PartialEq)]
pub enum RoomCreated {
    /// The room, with its condition.
    New(RoomRow),
    /// This session has a seat already (in another room), or is gone: nothing was written.
    Refused(String),
}

/// Rounds to append to a room's log, after the room has run them.
#[derive(Clone, Debug)]
pub struct RoomAppend {
    /// Room row id.
    pub rid: i64,
    /// Line number of `lines[0]`.
    pub from: u32,
    /// The lines, verbatim.
    pub lines: Vec<String>,
    /// The last line is the end line.
    pub ended: bool,
    /// Each participant seat's session key and results after these lines.
    pub seats: Vec<(String, Progress)>,
    /// Now (Unix ms).
    pub now_ms: i64,
    /// The instance that runs the room, on a shared database: the append
    /// holds only while the room's lease names it (a runner whose lease
    /// another instance took stores nothing more). `None`: one instance.
    pub runner: Option<String>,
}

/// A participant waiting in a study's lobby, as every instance on a shared
/// database sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LobbyEntry {
    /// The session key.
    pub session: String,
    /// The participant's id.
    pub participant_id: String,
    /// A pilot (matched only with pilots of the same forced condition).
    pub pilot: bool,
    /// The pilot link's condition.
    pub forced: Option<Condition>,
    /// When it first arrived in the lobby (Unix ms; kept across reconnects).
    pub since_ms: i64,
}

/// What taking a room's lease found.
#[derive(Clone, Debug, PartialEq)]
pub enum Claim {
    /// This instance runs the room now (its lease is this instance's until renewed).
    Claimed(RoomRow),
    /// Another instance holds a lease that has not run out.
    Held {
        /// That instance.
        runner: String,
    },
    /// The room has ended or failed, or is unknown.
    Closed,
}

/// What an append did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Appended {
    /// The lines are committed.
    Stored,
    /// The session is gone (withdrawn meanwhile).
    Gone,
    /// The session holds `stored` lines, not the batch's `from`: another
    /// request (on this or another instance) appended first. Nothing was
    /// written; the caller reloads and checks again.
    Moved {
        /// Lines the database holds.
        stored: u32,
    },
}

/// Log lines to append after the server has checked them.
#[derive(Clone, Debug)]
pub struct Append {
    /// Session row id.
    pub sid: i64,
    /// Its key: the row must still be this session's (SQLite reuses the
    /// row id of a deleted last row).
    pub session: String,
    /// Line number of `lines[0]`.
    pub from: u32,
    /// The lines, verbatim.
    pub lines: Vec<String>,
    /// Replay results after the last of them.
    pub progress: Progress,
    /// The last line is the end line.
    pub ended: bool,
    /// Now (Unix ms).
    pub now_ms: i64,
}

/// Counts per condition.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ConditionCounts {
    /// Sessions created.
    pub started: u32,
    /// Sessions finished.
    pub finished: u32,
    /// Unfinished and idle past the study's limit.
    pub abandoned: u32,
    /// Pilot sessions (not in the counts above).
    pub pilot: u32,
    /// Failed the comprehension check.
    pub failed_check: u32,
    /// Could not hear the sound check.
    pub cannot_take_part: u32,
    /// Timed out.
    pub timed_out: u32,
    /// Finished with a partner lost (also in `finished`).
    pub partner_lost: u32,
}

/// One stored log line with its session's identity.
#[derive(Clone, Copy, Debug)]
pub struct LineRef<'a> {
    /// Session key.
    pub session: &'a str,
    /// Participant id.
    pub participant_id: &'a str,
    /// Condition name.
    pub condition: &'a str,
    /// Line number (0: header).
    pub n: u32,
    /// The line.
    pub text: &'a str,
    /// The session is a pilot session.
    pub pilot: bool,
}

/// When a session reached each stage of the flow, for the funnel.
#[derive(Clone, Debug, PartialEq)]
pub struct StageTimes {
    /// Its condition.
    pub condition: Condition,
    /// Consented (the session was created).
    pub created_ms: i64,
    /// The game started (its header stored), when recorded.
    pub started_ms: Option<i64>,
    /// The game finished (its end line stored), when recorded.
    pub ended_ms: Option<i64>,
    /// The questionnaire was answered.
    pub answers_ms: Option<i64>,
    /// The completion code was given.
    pub finished_ms: Option<i64>,
    /// Any log line is stored (also for sessions from before times were recorded).
    pub started: bool,
    /// The end line is stored.
    pub ended: bool,
    /// Answers are stored.
    pub answered: bool,
    /// How it ended, when not simply finished.
    pub outcome: Option<crate::outcome::Outcome>,
    /// The comprehension check passed (`Some(true)`), failed, or not taken.
    pub check_passed: Option<bool>,
}

/// Where a session stands, for people (the researcher's list and the
/// exports' `status` column).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SessionStatus {
    /// Finished with a completion code.
    Finished,
    /// Unfinished and idle past the study's limit.
    Abandoned,
    /// The log is complete: the questionnaire is next.
    Questionnaire,
    /// Lines stored (or its room's clock started), the log not complete.
    Playing,
    /// Consented, no log yet.
    Consented,
    /// Used up the comprehension check's tries.
    FailedCheck,
    /// Could not hear the sound check.
    CannotTakePart,
    /// Past the study's time limit before finishing.
    TimedOut,
    /// Finished, but a partner left the room and a bot took the seat.
    PartnerLost,
    /// The room's stored log did not replay: the game could not go on.
    RoomFailed,
}

impl SessionStatus {
    /// Every status, in the order the researcher's page lists them.
    pub const ALL: [SessionStatus; 10] = [
        SessionStatus::Consented,
        SessionStatus::Playing,
        SessionStatus::Questionnaire,
        SessionStatus::Finished,
        SessionStatus::PartnerLost,
        SessionStatus::FailedCheck,
        SessionStatus::CannotTakePart,
        SessionStatus::TimedOut,
        SessionStatus::RoomFailed,
        SessionStatus::Abandoned,
    ];

    /// Its name (`finished`, ...), as exported.
    pub fn name(self) -> &'static str {
        match self {
            SessionStatus::Finished => "finished",
            SessionStatus::Abandoned => "abandoned",
            SessionStatus::Questionnaire => "questionnaire",
            SessionStatus::Playing => "playing",
            SessionStatus::Consented => "consented",
            SessionStatus::FailedCheck => "failed-check",
            SessionStatus::CannotTakePart => "cannot-take-part",
            SessionStatus::TimedOut => "timed-out",
            SessionStatus::PartnerLost => "partner-lost",
            SessionStatus::RoomFailed => "room-failed",
        }
    }
}

impl std::str::FromStr for SessionStatus {
    type Err = String;

    fn from_str(s: &str) -> Result<SessionStatus, String> {
        SessionStatus::ALL.into_iter().find(|st| st.name() == s).ok_or_else(|| format!("unknown status `{s}`"))
    }
}

/// Which sessions a page of the researcher's list shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SessionFilter {
    /// Only this condition.
    pub condition: Option<Condition>,
    /// Only sessions of this status.
    pub status: Option<SessionStatus>,
    /// Only pilot sessions (`true`) or only others (`false`).
    pub pilot: Option<bool>,
    /// Unfinished sessions idle since before this are abandoned.
    pub abandoned_before_ms: i64,
    /// Rows to skip.
    pub offset: u32,
    /// Rows to show.
    pub limit: u32,
}

impl SessionRow {
    /// The session's state for people: `finished`, `questionnaire` (log
    /// complete), `playing`, `abandoned` or `consented` (no log yet);
    /// unfinished sessions idle since before `abandoned_before_ms` are
    /// abandoned.
    pub fn status(&self, abandoned_before_ms: i64) -> &'static str {
        self.session_status(abandoned_before_ms).name()
    }

    /// [`SessionRow::status`] as the type (the store's SQL filters by the
    /// same rule: `store`'s `status_clause`).
    pub fn session_status(&self, abandoned_before_ms: i64) -> SessionStatus {
        use crate::outcome::Outcome;
        match self.outcome {
            Some(Outcome::FailedCheck) => return SessionStatus::FailedCheck,
            Some(Outcome::CannotTakePart) => return SessionStatus::CannotTakePart,
            Some(Outcome::TimedOut) => return SessionStatus::TimedOut,
            Some(Outcome::PartnerLost) => return SessionStatus::PartnerLost,
            Some(Outcome::RoomFailed) => return SessionStatus::RoomFailed,
            Some(Outcome::Finished | Outcome::Declined) | None => {}
        }
        if self.finished_ms.is_some() {
            SessionStatus::Finished
        } else if self.last_seen_ms < abandoned_before_ms {
            SessionStatus::Abandoned
        } else if self.ended {
            SessionStatus::Questionnaire
        } else if self.stored > 0 || self.started_ms.is_some() {
            // A room's participant holds no lines of its own: its room's clock started.
            SessionStatus::Playing
        } else {
            SessionStatus::Consented
        }
    }

    /// When the session was created, ISO 8601 UTC.
    pub fn created_iso8601(&self) -> String {
        iso8601(self.created_ms)
    }

    /// When the session finished, ISO 8601 UTC; empty while it has not.
    pub fn finished_iso8601(&self) -> String {
        self.finished_ms.map(iso8601).unwrap_or_default()
    }
}

/// ISO 8601 UTC (`2026-12-16T13:50:18.123Z`) of Unix milliseconds.
pub fn iso8601(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z", rem / 3600, rem % 3600 / 60, rem % 60, ms.rem_euclid(1000))
}

/// Where a version of a study's scenario came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VersionOrigin {
    /// The study file's scenario, recorded when a server started with it.
    StudyFile,
    /// Published from the studio.
    Studio,
}

impl VersionOrigin {
    /// The stored name (`study-file`, `studio`).
    pub fn name(self) -> &'static str {
        match self {
            VersionOrigin::StudyFile => "study-file",
            VersionOrigin::Studio => "studio",
        }
    }

    /// The origin of a stored name.
    pub fn parse(s: &str) -> Option<VersionOrigin> {
        [VersionOrigin::StudyFile, VersionOrigin::Studio].into_iter().find(|o| o.name() == s)
    }
}

/// One version of a study's scenario (schema 9), kept by its tables' hash:
/// the text it was synthesized from, so a session of any version can be
/// replayed and continued by a later server.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioVersion {
    /// Study id.
    pub study: String,
    /// The tables' content hash (what sessions store as `tables_hash`).
    pub tables_hash: String,
    /// 1, 2, ...: the order the study's versions were first recorded in
    /// (given by the store; ignored when recording).
    pub number: u32,
    /// The scenario's id (its file's `id`).
    pub scenario: String,
    /// The scenario file's text.
    pub scenario_toml: String,
    /// Where it came from.
    pub origin: VersionOrigin,
    /// When it was first recorded (Unix ms).
    pub recorded_ms: i64,
    /// When it last became the version new sessions get (Unix ms): the
    /// newest of a study's is its current version.
    pub current_ms: i64,
}
