//! The running game's state: which screen is up, the session or the seat
//! it plays, its log, and how a frame's input steps it (the loop in
//! `main.rs` reads the keys, steps the app, then draws what it holds).

use std::sync::Arc;

use kitchen::{Condition, Kitchen, Log, LogEnd, Options, Session, StepOutcome, StepRecord, View};
use layout::HumanInput;

use crate::params::Params;
use crate::{duo, remote, web};

/// Which screen is up.
#[derive(Clone, Debug, PartialEq)]
pub enum Screen {
    /// Something is wrong (bad URL parameter, missing tables).
    Error(String),
    /// Instructions, legend and the Start button.
    Start,
    /// The game.
    Playing,
    /// Participant id and what to do next (pilot), or "saving" (study).
    End,
}

/// What the study page hands the game (`window.adviserStudy`): the session
/// the server assigned, and the log lines held so far when it resumes.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct StudyConfig {
    /// Condition.
    pub condition: kitchen::Condition,
    /// Seed.
    pub seed: u64,
    /// Participant id.
    pub participant_id: String,
    /// Platform `STUDY_ID`.
    #[serde(default)]
    pub study_id: Option<String>,
    /// Platform `SESSION_ID`.
    #[serde(default)]
    pub session_id: Option<String>,
    /// Session length (s).
    pub duration_s: u32,
    /// Scenario id.
    pub scenario: String,
    /// The log so far (header first), to continue after a reload.
    #[serde(default)]
    pub resume: Vec<String>,
    /// A seat in a room of the study server (several humans): the server
    /// runs the kitchen, the page carries its messages.
    #[serde(default)]
    pub room: Option<remote::RoomSeat>,
    /// The session's language (its log's; English when not given).
    #[serde(default)]
    pub language: kitchen::words::Language,
    /// The game's words in that language (the language file's `[game]`).
    #[serde(default)]
    pub text: serde_json::Map<String, serde_json::Value>,
}

impl Screen {
    /// The screen's name for the page hook.
    pub fn name(&self) -> &'static str {
        match self {
            Screen::Error(_) => "error",
            Screen::Start => "start",
            Screen::Playing => "playing",
            Screen::End => "end",
        }
    }
}

/// The running game.
pub struct App {
    /// Current screen.
    pub screen: Screen,
    /// URL parameters.
    pub params: Option<Params>,
    /// The session, once started.
    pub session: Option<Session>,
    /// The log so far.
    pub log: Option<Log>,
    log_text: String,
    /// Participant id shown at the end.
    pub participant_id: String,
    /// When the session started (ms).
    started: f64,
    /// When the current step animation ends (ms).
    anim_end: f64,
    /// When the current fade ends (ms).
    fade_end: f64,
    /// The view before the last step (for the animation).
    pub prev: Option<View>,
    /// The current view.
    pub view: Option<View>,
    /// Time now (ms).
    pub now: f64,
    /// Lines of an earlier run of this session (study mode, after a reload).
    pub resume: Vec<String>,
    /// The page runs a server-assigned session.
    pub study: bool,
    /// Log lines so far (header, steps, pauses, resumes, end).
    lines: u32,
    /// While paused: when it began (wall clock, ms) and why.
    pub paused: Option<(f64, kitchen::PauseReason)>,
    /// When the page loaded (ms).
    page_loaded: f64,
    /// Several players on one screen (pilot mode).
    pub duo: Option<duo::Duo>,
    /// This participant's seat in a room of the study server.
    pub remote: Option<remote::Remote>,
    /// The words the screens draw.
    pub words: crate::text::Words,
}

/// What the tables loaded into: one human's kitchen, several humans'
/// kitchen for a seat in a room (the server runs its session), or several
/// humans indexed for a session on this screen.
#[derive(Clone)]
pub enum Loaded {
    One(Arc<Kitchen>),
    Seat(Arc<Kitchen>),
    Many(Arc<kitchen::Crowd>),
}

impl Loaded {
    pub fn kitchen(&self) -> &Arc<Kitchen> {
        match self {
            Loaded::One(k) | Loaded::Seat(k) => k,
            Loaded::Many(c) => c.kitchen(),
        }
    }
}

/// Whether this build plays a seat in a room of several humans (the `seat`
/// feature; the page's `seat_bg.wasm`, and the crowd build's too).
pub const SEATS: bool = cfg!(feature = "seat");

/// Whether this build plays several humans on one screen (the `crowd`
/// feature, which has seats as well: the page's `crowd_bg.wasm`, for
/// pilots). Where a build lacks one of the two, every path to it is cut (here
/// and in `main.rs`), so the one-human wasm a study's participant loads
/// holds none of their code and a seat's none of the session it leaves to
/// the server.
pub const CROWD: bool = cfg!(feature = "crowd");
const _: () = assert!(SEATS || !CROWD, "the crowd build has seats (its feature turns on `seat`)");

/// What the one-human build says to a session of several humans (the page
/// loads another build for them, so only a wrong page gets here).
pub const ONE_HUMAN: &str = "This page's game plays one human; a seat in a room needs its seat build (seat_bg.wasm), \
several humans on one screen its crowd build (crowd_bg.wasm).";

/// What the seat build says to several humans on one screen.
pub const NO_SCREEN: &str = "This page's game plays one human or a seat in a room; several humans on one screen need its crowd build (crowd_bg.wasm).";

/// The tables as the page asked for them: `humans` must be their kitchen's;
/// `seat`: the page holds a seat in a room.
pub fn load(tables: tables::Tables, humans: u32, condition: Condition, seat: bool) -> Result<Loaded, String> {
    load_in(tables, humans, condition, seat, (SEATS, CROWD))
}

/// [`load`] in a build with or without seats and sessions of several humans
/// on one screen (`(seats, crowd)`); inlined, so a build holds no code past
/// its refusals.
#[inline(always)]
fn load_in(
    tables: tables::Tables,
    humans: u32,
    condition: Condition,
    seat: bool,
    (seats, crowd): (bool, bool),
) -> Result<Loaded, String> {
    let k = tables.kitchen.as_ref().map_or(1, |k| k.layout.num_humans()) as u32;
    if k != humans {
        return Err(format!(
            "scenario `{}` is a kitchen for {k} human{}, but the link asks for humans={humans}",
            tables.scenario.id,
            if k == 1 { "" } else { "s" }
        ));
    }
    if humans == 1 {
        let k = Kitchen::new(tables).map_err(|e| e.to_string())?;
        k.supports(condition).map_err(|e| e.to_string())?;
        return Ok(Loaded::One(Arc::new(k)));
    }
    if !seats {
        return Err(ONE_HUMAN.to_string());
    }
    if !seat && !crowd {
        return Err(NO_SCREEN.to_string());
    }
    let k = Kitchen::with_humans(tables).map_err(|e| e.to_string())?;
    k.supports(condition).map_err(|e| e.to_string())?;
    if seat {
        return Ok(Loaded::Seat(Arc::new(k)));
    }
    kitchen::Crowd::new(Arc::new(k)).map(|c| Loaded::Many(Arc::new(c))).map_err(|e| e.to_string())
}

/// One splitmix64 output for `x` (a seed derived from another).
fn mix(x: u64) -> u64 {
    let mut state = x;
    kitchen::splitmix64(&mut state)
}

impl App {
    /// The app before anything is loaded, on the start screen.
    pub fn new(now: f64) -> App {
        App {
            screen: Screen::Start,
            params: None,
            session: None,
            log: None,
            log_text: String::new(),
            participant_id: String::new(),
            started: 0.0,
            anim_end: 0.0,
            fade_end: 0.0,
            prev: None,
            view: None,
            now,
            resume: Vec::new(),
            study: false,
            lines: 0,
            paused: None,
            page_loaded: now,
            duo: None,
            remote: None,
            words: crate::text::Words::default(),
        }
    }

    fn options(&self) -> Options {
        let mut o = Options::default();
        if let Some(p) = &self.params {
            o.duration_s = p.duration_s;
            o.language = p.language;
        }
        o
    }

    /// Seconds left in the session (the clock stands still while paused).
    pub fn remaining_s(&self) -> f64 {
        let total = self.options().duration_s as f64;
        let now = self.paused.map_or(self.now, |(since, _)| since);
        match self.screen {
            Screen::Playing => (total - (now - self.started) / 1000.0).max(0.0),
            Screen::End => 0.0,
            _ => total,
        }
    }

    /// Fraction of the step animation done (1 when idle).
    pub fn anim_t(&self) -> f32 {
        let step = self.options().step_ms as f64;
        (1.0 - ((self.anim_end - self.now) / step).clamp(0.0, 1.0)) as f32
    }

    /// Fade-to-black strength (0 = none).
    pub fn fade(&self) -> f32 {
        let fade = self.options().fade_ms as f64;
        (((self.fade_end - self.now) / fade).clamp(0.0, 1.0)) as f32
    }

    pub fn start(&mut self, kitchen: Arc<Kitchen>) {
        let Some(p) = self.params.clone() else { return };
        let seed = p.seed.unwrap_or_else(|| {
            let n: u64 = web::storage_get("adviser-sessions").and_then(|s| s.parse().ok()).unwrap_or(0);
            web::storage_set("adviser-sessions", &(n + 1).to_string());
            mix(self.now.to_bits() ^ mix(n))
        });
        self.participant_id =
            p.participant_id.clone().unwrap_or_else(|| format!("{:06}", 100_000 + mix(seed) % 900_000));
        let mut session = Session::new(kitchen, p.condition, seed, self.options());
        let mut log = Log::new(&session, seed, &self.participant_id);
        log.header.study_id = p.study_id.clone();
        log.header.session_id = p.session_id.clone();
        let mut elapsed = 0.0;
        if self.resume.is_empty() {
            self.log_text = String::new();
            self.lines = 0;
            let header = log.to_jsonl();
            self.emit(header.trim_end());
        } else {
            // Continue the session the server (or this browser) holds: re-run its steps.
            match self.continue_from(&mut session, &mut log) {
                Ok(t) => elapsed = t,
                Err(e) => {
                    self.screen = Screen::Error(format!("The saved game cannot be continued: {e}"));
                    return;
                }
            }
        }
        self.view = Some(session.view());
        self.prev = self.view.clone();
        self.session = Some(session);
        self.log = Some(log);
        self.started = self.now - elapsed;
        self.screen = Screen::Playing;
        // A session reloaded while paused resumes now (the pause counts from the reload).
        if let Some(p) = self.log.as_ref().and_then(|l| l.pauses.last()).filter(|p| p.paused_ms.is_none()) {
            self.paused = Some((self.page_loaded, p.reason));
            self.resume_clock();
        }
    }

    /// Start several players' session.
    pub fn start_duo(&mut self, crowd: Arc<kitchen::Crowd>) {
        let Some(p) = self.params.clone() else { return };
        let seed = p.seed.unwrap_or_else(|| {
            let n: u64 = web::storage_get("adviser-sessions").and_then(|s| s.parse().ok()).unwrap_or(0);
            web::storage_set("adviser-sessions", &(n + 1).to_string());
            mix(self.now.to_bits() ^ mix(n))
        });
        let k = crowd.num_humans();
        let base = p.participant_id.clone().unwrap_or_else(|| format!("{:06}", 100_000 + mix(seed) % 900_000));
        let ids: Vec<String> = (1..=k).map(|h| format!("{base}-{h}")).collect();
        self.participant_id = base.clone();
        let opts = kitchen::CrowdOptions { base: self.options(), priority: p.priority, duty: p.duty };
        match duo::Duo::new(crowd, p.condition, seed, opts, &base, &ids) {
            Ok(d) => {
                self.log_text = String::new();
                self.lines = 0;
                let header = d.log.to_jsonl();
                self.emit(header.trim_end());
                self.duo = Some(d);
                self.started = self.now;
                self.screen = Screen::Playing;
            }
            Err(e) => self.screen = Screen::Error(e),
        }
    }

    /// One frame of the players' game: time, then at most one step.
    pub fn update_duo(&mut self, keys: [Option<HumanInput>; 2]) {
        if self.screen != Screen::Playing {
            return;
        }
        if self.remaining_s() <= 0.0 {
            let Some(d) = &mut self.duo else { return };
            let n = d.log.steps.len() as u32;
            let end = LogEnd::new(((self.now - self.started) * 1000.0).round() / 1000.0, n);
            d.log.end = Some(end.clone());
            self.emit(&end.to_line());
            self.screen = Screen::End;
            return;
        }
        if self.now < self.anim_end || self.now < self.fade_end {
            return; // keys during the animation or the fade are ignored
        }
        let t = ((self.now - self.started) * 1000.0).round() / 1000.0;
        let Some(d) = &mut self.duo else { return };
        if let Some(r) = d.update(keys, t) {
            let line = serde_json::to_string(&r).expect("record serialises");
            self.emit(&line);
            if r.reset {
                self.fade_end = self.now + self.options().fade_ms as f64;
                self.anim_end = self.now;
            } else {
                self.anim_end = self.now + self.options().step_ms as f64;
            }
        }
    }

    /// One frame of a seat in a room: the server's messages, then this participant's key.
    pub fn update_remote(&mut self, key: Option<HumanInput>) {
        let duration_ms = self.options().duration_s as f64 * 1000.0;
        let step_ms = self.options().step_ms as f64;
        let fade_ms = self.options().fade_ms as f64;
        for text in web::room_take() {
            let Some(r) = &mut self.remote else { return };
            match r.take(&text) {
                remote::Event::None => {}
                remote::Event::Clock(left) => {
                    // The server's clock: started so long ago that `left` remains.
                    self.started = self.now - (duration_ms - left);
                    if self.screen == Screen::Start {
                        self.screen = Screen::Playing;
                    }
                }
                remote::Event::Round { reset, remaining_ms } => {
                    self.started = self.now - (duration_ms - remaining_ms);
                    if self.screen == Screen::Start {
                        self.screen = Screen::Playing;
                    }
                    if reset {
                        self.fade_end = self.now + fade_ms;
                        self.anim_end = self.now;
                    } else {
                        self.anim_end = self.now + step_ms;
                    }
                }
                remote::Event::Ended => self.screen = Screen::End,
            }
        }
        if self.screen != Screen::Playing || self.now < self.anim_end || self.now < self.fade_end {
            return; // keys during the animation or the fade are ignored
        }
        if let (Some(k), Some(r)) = (key, &mut self.remote)
            && let Some(msg) = r.move_for(k)
        {
            web::room_send(&msg);
        }
    }

    /// Append a line to the log text and hand it to the page.
    fn emit(&mut self, line: &str) {
        web::emit_line(self.lines, line);
        self.lines += 1;
        self.log_text.push_str(line);
        self.log_text.push('\n');
    }

    /// Stop the clock: the page was hidden or the game lost focus.
    fn pause(&mut self, reason: kitchen::PauseReason) {
        let t = ((self.now - self.started) * 1000.0).round() / 1000.0;
        let Some(log) = &mut self.log else { return };
        // The clock cannot stop before the last step's time.
        let t = log.steps.last().and_then(|s| s.time_ms).map_or(t, |l| t.max(l));
        log.pauses.push(kitchen::Pause { after_steps: log.steps.len() as u32, time_ms: t, reason, paused_ms: None });
        let line = kitchen::EventLine::Pause { time_ms: t, reason }.to_line();
        self.emit(&line);
        self.paused = Some((self.now, reason));
    }

    /// Start the clock again; the paused time does not count.
    fn resume_clock(&mut self) {
        let Some((since, _)) = self.paused.take() else { return };
        let d = ((self.now - since).max(0.0) * 1000.0).round() / 1000.0;
        let Some(log) = &mut self.log else { return };
        let Some(p) = log.pauses.last_mut() else { return };
        p.paused_ms = Some(d);
        let line = kitchen::EventLine::Resume { time_ms: p.time_ms, paused_ms: d }.to_line();
        // The active clock stood still at the pause's time.
        self.started = self.now - p.time_ms;
        self.anim_end = self.anim_end.max(self.now);
        self.fade_end = if self.fade_end > since { self.fade_end + d } else { self.fade_end };
        self.emit(&line);
    }

    /// Replay the resumed lines into `session` and `log`; returns the active time they cover (ms).
    fn continue_from(&mut self, session: &mut Session, log: &mut Log) -> Result<f64, String> {
        let text: String = self.resume.iter().map(|l| format!("{l}\n")).collect();
        let saved = Log::from_jsonl(&text).map_err(|e| e.to_string())?;
        if saved.header.seed != log.header.seed || saved.header.condition != log.header.condition {
            return Err("the saved log belongs to another session".into());
        }
        let (replayed, events) = kitchen::replay_session(session.kitchen(), &saved).map_err(|e| e.to_string())?;
        *session = replayed;
        *log = saved;
        self.log_text = text;
        self.lines = self.resume.len() as u32;
        Ok(events.last_time.unwrap_or(0.0))
    }

    fn record(&mut self, r: StepRecord) {
        let line = serde_json::to_string(&r).expect("record serialises");
        self.emit(&line);
        let step = self.options().step_ms as f64;
        if r.reset {
            self.fade_end = self.now + self.options().fade_ms as f64;
            self.anim_end = self.now;
        } else {
            self.anim_end = self.now + step;
        }
        if let Some(log) = &mut self.log {
            log.steps.push(r);
        }
    }

    fn finish(&mut self) {
        if let Some(log) = &mut self.log {
            let n = log.steps.len() as u32;
            let end = LogEnd {
                duration_ms: ((self.now - self.started) * 1000.0).round() / 1000.0,
                steps: n,
                pauses: log.pauses.len() as u32,
                paused_ms: log.pauses.iter().filter_map(|p| p.paused_ms).sum(),
            };
            log.end = Some(end.clone());
            let line = end.to_line();
            self.emit(&line);
        }
        self.screen = Screen::End;
    }

    /// The session log (JSON lines), as recorded so far: the one function a
    /// study server needs to send it.
    pub fn log_text(&self) -> &str {
        &self.log_text
    }

    /// One frame of game logic: time, then at most one step.
    pub fn update(&mut self, key: Option<HumanInput>, any_input: bool) {
        if self.screen != Screen::Playing {
            return;
        }
        // Hidden page or lost focus: the clock stops and keys are ignored
        // until the participant comes back and clicks or presses a key.
        let hidden = web::page_hidden();
        let focused = web::canvas_focused();
        if self.paused.is_none() && (hidden || !focused) {
            self.pause(if hidden { kitchen::PauseReason::Hidden } else { kitchen::PauseReason::Blur });
            return;
        }
        if self.paused.is_some() {
            if !hidden && focused && any_input {
                self.resume_clock();
            }
            return;
        }
        if self.remaining_s() <= 0.0 {
            self.finish();
            return;
        }
        if self.now < self.anim_end || self.now < self.fade_end {
            return; // keys during the animation or the fade are ignored
        }
        let Some(session) = &mut self.session else { return };
        let withdrawing = session.state().human.reach.is_some();
        let input = if withdrawing { Some(HumanInput::None) } else { key };
        let Some(input) = input else { return };
        let before = session.view();
        let t = self.now - self.started;
        if let StepOutcome::Stepped(r) = session.step_at(input, Some((t * 1000.0).round() / 1000.0)) {
            let after = session.view();
            self.prev = Some(if r.reset { after.clone() } else { before });
            self.view = Some(after);
            self.record(*r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tables(scenario: &str) -> tables::Tables {
        let path = format!("{}/../../assets/scenarios/{scenario}.toml", env!("CARGO_MANIFEST_DIR"));
        let scenario = layout::parse_scenario(&std::fs::read_to_string(path).unwrap()).unwrap();
        synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables
    }

    /// The one-human build (what a study's participant loads) refuses a
    /// kitchen of several humans with a message that names the other
    /// builds; the seat build loads it for a seat only, the crowd build for
    /// both a seat and one screen; every build loads one human.
    #[test]
    fn several_humans_load_in_the_builds_made_for_them() {
        let duo = tables("burger-duo");
        let ls = Condition::LeastLimiting;
        let (game, seat, crowd) = ((false, false), (true, false), (true, true));
        for room in [false, true] {
            assert_eq!(load_in(duo.clone(), 2, ls, room, game).err().as_deref(), Some(ONE_HUMAN));
        }
        assert!(ONE_HUMAN.contains("seat_bg.wasm") && ONE_HUMAN.contains("crowd_bg.wasm"));
        assert!(matches!(load_in(duo.clone(), 2, ls, true, seat), Ok(Loaded::Seat(_))));
        assert_eq!(load_in(duo.clone(), 2, ls, false, seat).err().as_deref(), Some(NO_SCREEN));
        assert!(NO_SCREEN.contains("crowd_bg.wasm"));
        assert!(matches!(load_in(duo.clone(), 2, ls, true, crowd), Ok(Loaded::Seat(_))));
        assert!(matches!(load_in(duo, 2, ls, false, crowd), Ok(Loaded::Many(_))));
        let one = tables("burger-study");
        for build in [game, seat, crowd] {
            let loaded = load_in(one.clone(), 1, ls, false, build);
            assert!(matches!(loaded, Ok(Loaded::One(_))), "one human loads in every build");
        }
    }
}
