//! Study files (TOML): which scenario, which conditions, how long, what the
//! participant consents to and where they go at the end. Errors carry a byte
//! span and render as `FILE:LINE:COL` with a caret, like scenario files.

use std::path::Path;

use kitchen::Condition;
use layout::ScenarioError;
use serde::Deserialize;
use toml::Spanned;

/// A study, as the server runs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// Study id (letters, digits, `-`, `_`).
    pub id: String,
    /// Title shown to participants.
    pub title: String,
    /// Scenario id under `assets/scenarios`.
    pub scenario: String,
    /// Conditions participants are assigned to, in the file's order.
    pub conditions: Vec<Condition>,
    /// Session length in seconds.
    pub duration_s: u32,
    /// How participants finish.
    pub completion: Completion,
    /// Consent text (Markdown).
    pub consent_markdown: String,
    /// At most this many participants (finished or in progress, not abandoned).
    pub max_participants: Option<u32>,
    /// A session with no activity for this long that has not finished is abandoned.
    pub abandon_after_s: u32,
    /// Whether an unsigned condition given by the client (`?condition=`) is
    /// honoured (off unless the study file turns it on; piloting goes
    /// through pilot links instead).
    pub allow_condition_override: bool,
    /// Sessions one client address may create per minute (0: no limit);
    /// loopback addresses are never limited.
    pub sessions_per_minute: u32,
    /// A session that has posted no step for this long after it was created
    /// stops counting toward balance and `max_participants`.
    pub unstarted_expire_s: u32,
    /// Several humans per game (`humans` of 2 or more): how rooms form and
    /// run. `None`: one participant per game, today's flow.
    pub rooms: Option<RoomRules>,
    /// `next_move_planner = "exact"`: the study's next-move advice must be
    /// the exact policy (a kitchen past its budget is refused at start, not
    /// served the bounded planner's moves); the value's place in the file,
    /// for that message. `None`: either planner (`"any"`, the default).
    pub require_exact_plan: Option<std::ops::Range<usize>>,
    /// The questionnaire after the game: the paper's unless the file names
    /// one (then [`Study::load_questionnaire`] reads it).
    pub questionnaire: crate::questionnaire::Questionnaire,
    /// `questionnaire = "FILE"`: the file (relative to the study file's
    /// folder) and the value's place in the study file.
    pub questionnaire_file: Option<(String, std::ops::Range<usize>)>,
    /// `[bonus]`: what each finished participant earns on top of the
    /// study's reward, for `bonuses.csv`.
    pub bonus: Option<BonusRule>,
    /// `trusted_proxies`: the reverse proxies whose forwarding headers give
    /// the client's address (none: the headers are ignored).
    pub trusted_proxies: crate::proxies::TrustedProxies,
    /// `base_path`: the path every page, asset, API route and socket is
    /// served under (`/burger`; `None`: the root).
    pub base_path: Option<String>,
    /// `[outcomes.NAME]`: the code or redirect of each way a session ends
    /// other than finishing (finishing is `completion`); an outcome not
    /// listed ends on a page without a code.
    pub outcomes: std::collections::BTreeMap<crate::outcome::Outcome, Completion>,
    /// `time_limit_s`: a session not finished this long after consent ends
    /// as timed out (`None`: no limit).
    pub time_limit_s: Option<u32>,
    /// `sound_check_tries`: the tries of the sound check that a `sound`
    /// session passes before its game (0: no sound check).
    pub sound_check_tries: u32,
    /// `backup_every_s`: an SQLite database is copied into `DATA/backups/`
    /// this often (`None`: no backups).
    pub backup_every_s: Option<u32>,
    /// `backup_keep`: the newest this many backups are kept.
    pub backup_keep: u32,
    /// `language` / `languages`: the languages the study runs in, the
    /// first its default (English when the file gives none).
    pub languages: Vec<kitchen::words::Language>,
    /// `[translations.LANG]`: the study's own words in each further language.
    pub translations: std::collections::BTreeMap<kitchen::words::Language, crate::translations::Translation>,
    /// `language_files = { de = "FILE" }`: a lab's own words for a
    /// language, read by [`Study::load_questionnaire`] (the shipped file's
    /// words otherwise), and the value's place in the study file.
    pub language_files: std::collections::BTreeMap<kitchen::words::Language, (String, std::ops::Range<usize>)>,
    /// The words of each language of the study (the shipped files', or the lab's).
    pub words: std::collections::BTreeMap<kitchen::words::Language, crate::language::Texts>,
}

/// The default of `sound_check_tries`.
pub const DEFAULT_SOUND_CHECK_TRIES: u32 = 3;

/// The default of `backup_keep`: two days of hourly backups.
pub const DEFAULT_BACKUP_KEEP: u32 = 48;

/// Check a base path: `/` then segments of letters, digits and `-._~`,
/// separated by `/`, no `/` at the end (`/burger`, `/lab/burger`).
pub fn check_base_path(p: &str) -> Result<(), String> {
    let segments: Vec<&str> = p.strip_prefix('/').map(|r| r.split('/').collect()).unwrap_or_default();
    let ok = !segments.is_empty()
        && segments.iter().all(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-._~".contains(c)))
        && !segments.iter().any(|s| *s == "." || *s == "..");
    if ok {
        Ok(())
    } else {
        Err(format!(
            "the base path `{p}` must start with `/` and be segments of letters, digits, '-', '.', '_' or '~'              separated by `/`, without a `/` at the end (like /burger)"
        ))
    }
}

/// A bonus rule, in cents: `fixed + per_burger x the participant's burgers`,
/// at most `cap`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BonusRule {
    /// For finishing.
    pub fixed_cents: u32,
    /// Per burger the participant made.
    pub per_burger_cents: u32,
    /// At most this much in all.
    pub cap_cents: Option<u32>,
    /// Per comprehension question answered right at the first try.
    pub per_check_answer_cents: u32,
}

impl BonusRule {
    /// The bonus of a participant who made `burgers` burgers and answered
    /// `check_right` comprehension questions right at the first try, in cents.
    pub fn cents(&self, burgers: u32, check_right: u32) -> u32 {
        let earned = self
            .fixed_cents
            .saturating_add(self.per_burger_cents.saturating_mul(burgers))
            .saturating_add(self.per_check_answer_cents.saturating_mul(check_right));
        self.cap_cents.map_or(earned, |cap| earned.min(cap))
    }

    /// Cents as an amount with two decimals (`1.05`).
    pub fn amount(cents: u32) -> String {
        format!("{}.{:02}", cents / 100, cents % 100)
    }
}

/// How the rooms of a study with several humans form and run.
#[derive(Clone, Debug, PartialEq)]
pub struct RoomRules {
    /// Humans per room (the scenario's humans).
    pub humans: u32,
    /// A participant unmatched this long plays with simulated partners.
    pub lobby_timeout_s: u32,
    /// A round resolves this long after its first move, without the missing seats' moves.
    pub round_deadline_ms: u32,
    /// A seat whose participant has left waits this long before the bot takes it.
    pub reconnect_grace_s: u32,
    /// A matched room's clock starts when every seat is ready, or this long after matching.
    pub start_timeout_s: u32,
    /// Who plays a simulated partner, and an empty seat past its grace.
    pub partner: kitchen::BotKind,
}

/// The defaults of a study's room rules.
pub const DEFAULT_LOBBY_TIMEOUT_S: u32 = 180;
/// See [`RoomRules::round_deadline_ms`].
pub const DEFAULT_ROUND_DEADLINE_MS: u32 = 1000;
/// See [`RoomRules::reconnect_grace_s`].
pub const DEFAULT_RECONNECT_GRACE_S: u32 = 15;
/// See [`RoomRules::start_timeout_s`].
pub const DEFAULT_START_TIMEOUT_S: u32 = 30;

/// How a participant finishes.
#[derive(Clone, Debug, PartialEq)]
pub enum Completion {
    /// The same code for everyone.
    Code(String),
    /// A redirect; `{code}` is replaced by the completion code (fixed, or per session).
    Url {
        /// The URL template.
        template: String,
        /// A fixed code, if given.
        code: Option<String>,
    },
    /// A fresh random code per session.
    PerSession,
}

impl Completion {
    /// The code it gives: its fixed one, else `fresh` (a code per session).
    pub fn code(&self, fresh: &str) -> String {
        match self {
            Completion::Code(c) | Completion::Url { code: Some(c), .. } => c.clone(),
            _ => fresh.to_string(),
        }
    }
}

impl Study {
    /// The session options the study requires of every log.
    pub fn session_options(&self) -> kitchen::Options {
        kitchen::Options { duration_s: self.duration_s, language: self.languages[0], ..kitchen::Options::default() }
    }

    /// The cut-off for abandoned sessions at `now_ms`: an unfinished session
    /// whose last line is older than this counts as abandoned (the one rule
    /// the funnel, the exports and the researcher page share).
    pub fn abandoned_before(&self, now_ms: i64) -> i64 {
        now_ms - self.abandon_after_s as i64 * 1000
    }

    /// The completion code for a new session (`fresh` is a random code).
    pub fn completion_code(&self, fresh: &str) -> String {
        self.completion.code(fresh)
    }

    /// Where to send the participant with `code`, if anywhere.
    pub fn redirect(&self, code: &str) -> Option<String> {
        redirect_of(&self.completion, code)
    }

    /// The code and redirect of `outcome` (finishing: `completion`;
    /// `None`: the study file gives that outcome none).
    pub fn completion_for(&self, outcome: crate::outcome::Outcome) -> Option<&Completion> {
        match outcome {
            crate::outcome::Outcome::Finished => Some(&self.completion),
            other => self.outcomes.get(&other),
        }
    }

    /// The code a session that ends as `outcome` is given (`fresh`: a
    /// random one, for a code per session), if the outcome has one.
    pub fn code_for(&self, outcome: crate::outcome::Outcome, fresh: &str) -> Option<String> {
        Some(self.completion_for(outcome)?.code(fresh))
    }

    /// Where a participant whose session ended as `outcome` with `code` is sent, if anywhere.
    pub fn redirect_for(&self, outcome: crate::outcome::Outcome, code: &str) -> Option<String> {
        redirect_of(self.completion_for(outcome)?, code)
    }

    /// The tries of the sound check a session of `condition` passes before
    /// its game: the `sound` condition's when the file does not turn it off.
    pub fn sound_check_for(&self, condition: kitchen::Condition) -> Option<u32> {
        (condition == kitchen::Condition::Sound && self.sound_check_tries > 0).then_some(self.sound_check_tries)
    }

    /// Whether some sessions of the study pass a sound check (it has the
    /// `sound` condition and does not turn the check off).
    pub fn has_sound_check(&self) -> bool {
        self.sound_check_for(kitchen::Condition::Sound).is_some()
            && self.conditions.contains(&kitchen::Condition::Sound)
    }

    /// Whether a session created at `created_ms` is past the time limit at `now_ms`.
    pub fn timed_out(&self, created_ms: i64, now_ms: i64) -> bool {
        self.time_limit_s.is_some_and(|l| now_ms >= created_ms + l as i64 * 1000)
    }

    /// The consent text (in the default language) as HTML; raw HTML in the
    /// Markdown is shown as text, never interpreted. A heading that opens
    /// the text and repeats the study's title is left out (the page shows
    /// the title already).
    pub fn consent_html(&self) -> String {
        crate::consent::consent_html_of(&self.consent_markdown, &self.title)
    }

    /// Read the questionnaire file the study file names (if any) from
    /// `base`. Errors come rendered as `FILE:LINE:COL` with a caret: in the
    /// study file (`study_file`, `study_src`) when the file cannot be read,
    /// in the questionnaire file when it has a mistake.
    /// The translations' questionnaires are read too, and checked to have
    /// the study's questionnaire's shape.
    pub fn load_questionnaire(&mut self, base: &Path, study_file: &str, study_src: &str) -> Result<(), String> {
        if let Some((rel, span)) = &self.questionnaire_file {
            let path = base.join(rel);
            let src = std::fs::read_to_string(&path).map_err(|e| {
                at(span, format!("cannot read the questionnaire file {}: {e}", path.display()))
                    .render(study_file, study_src)
            })?;
            self.questionnaire = crate::questionnaire::parse_questionnaire(&src)
                .map_err(|e| e.render(&path.display().to_string(), &src))?;
        }
        self.load_translated_questionnaires(base, study_file, study_src)?;
        self.load_language_files(base, study_file, study_src)
    }

    /// The attention-check answer (minutes) that matches the session length.
    pub fn attention_minutes(&self) -> u32 {
        ((self.duration_s as f64 / 60.0).round() as u32).clamp(1, 3)
    }
}

fn redirect_of(completion: &Completion, code: &str) -> Option<String> {
    match completion {
        Completion::Url { template, .. } => Some(template.replace("{code}", &percent_encode(code))),
        _ => None,
    }
}

fn percent_encode(s: &str) -> String {
    let mut out = String::new();
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    id: Spanned<String>,
    title: Spanned<String>,
    scenario: Spanned<String>,
    conditions: Spanned<Vec<Spanned<String>>>,
    duration_s: Spanned<i64>,
    completion_code: Option<Spanned<String>>,
    completion_url: Option<Spanned<String>>,
    consent: Spanned<String>,
    max_participants: Option<Spanned<i64>>,
    abandon_after_s: Option<Spanned<i64>>,
    allow_condition_override: Option<bool>,
    sessions_per_minute: Option<Spanned<i64>>,
    unstarted_expire_s: Option<Spanned<i64>>,
    humans: Option<Spanned<i64>>,
    lobby_timeout_s: Option<Spanned<i64>>,
    round_deadline_ms: Option<Spanned<i64>>,
    reconnect_grace_s: Option<Spanned<i64>>,
    start_timeout_s: Option<Spanned<i64>>,
    simulated_partner: Option<Spanned<String>>,
    next_move_planner: Option<Spanned<String>>,
    questionnaire: Option<Spanned<String>>,
    bonus: Option<Spanned<RawBonus>>,
    trusted_proxies: Option<Vec<Spanned<String>>>,
    base_path: Option<Spanned<String>>,
    outcomes: Option<std::collections::BTreeMap<Spanned<String>, Spanned<RawEnding>>>,
    time_limit_s: Option<Spanned<i64>>,
    sound_check_tries: Option<Spanned<i64>>,
    backup_every_s: Option<Spanned<i64>>,
    backup_keep: Option<Spanned<i64>>,
    language: Option<Spanned<String>>,
    languages: Option<Spanned<Vec<Spanned<String>>>>,
    translations: Option<std::collections::BTreeMap<Spanned<String>, Spanned<crate::translations::RawTranslation>>>,
    language_files: Option<std::collections::BTreeMap<Spanned<String>, Spanned<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnding {
    code: Option<Spanned<String>>,
    url: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBonus {
    fixed: Option<Spanned<f64>>,
    per_burger: Option<Spanned<f64>>,
    cap: Option<Spanned<f64>>,
    per_check_answer: Option<Spanned<f64>>,
}

/// An amount of money in the study file as cents: from 0 to 1000, at most two decimals.
fn cents_of(v: &Spanned<f64>, name: &str) -> Result<u32, ScenarioError> {
    let x = *v.get_ref();
    let cents = (x * 100.0).round();
    if !(0.0..=1000.0).contains(&x) || (x * 100.0 - cents).abs() > 1e-6 {
        return Err(at(&v.span(), format!("`{name}` must be an amount from 0 to 1000 with at most two decimals")));
    }
    Ok(cents as u32)
}

fn bonus_of(raw: &Raw) -> Result<Option<BonusRule>, ScenarioError> {
    let Some(b) = &raw.bonus else { return Ok(None) };
    let r = b.get_ref();
    let cents = |v: &Option<Spanned<f64>>, name: &str| v.as_ref().map(|v| cents_of(v, name)).transpose();
    let rule = BonusRule {
        fixed_cents: cents(&r.fixed, "bonus.fixed")?.unwrap_or(0),
        per_burger_cents: cents(&r.per_burger, "bonus.per_burger")?.unwrap_or(0),
        cap_cents: cents(&r.cap, "bonus.cap")?,
        per_check_answer_cents: cents(&r.per_check_answer, "bonus.per_check_answer")?.unwrap_or(0),
    };
    if rule.fixed_cents == 0 && rule.per_burger_cents == 0 && rule.per_check_answer_cents == 0 {
        return Err(at(&b.span(), "`[bonus]` needs `fixed`, `per_burger` or `per_check_answer` above 0".into()));
    }
    Ok(Some(rule))
}

/// The default of `sessions_per_minute`: a participant reloading the page
/// or retrying never comes near it; a script filling the study does.
pub const DEFAULT_SESSIONS_PER_MINUTE: u32 = 20;

/// The default of `unstarted_expire_s`: time to read the consent text and
/// the game's instructions before the first move.
pub const DEFAULT_UNSTARTED_EXPIRE_S: u32 = 600;

fn ident_ok(s: &str) -> bool {
    !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Parse a study file. `base` is the folder that a consent file path is relative to.
pub fn parse_study(src: &str, base: &Path) -> Result<Study, ScenarioError> {
    let raw: Raw = toml::from_str(src).map_err(|e| match e.span() {
        Some(span) => ScenarioError::at(span, e.message().to_string()),
        None => ScenarioError::whole(e.message().to_string()),
    })?;
    for (name, v) in [("id", &raw.id), ("scenario", &raw.scenario)] {
        if !ident_ok(v.get_ref()) {
            return Err(at(&v.span(), format!("`{name}` must be 1 to 64 letters, digits, '-' or '_'")));
        }
    }
    if raw.title.get_ref().trim().is_empty() {
        return Err(at(&raw.title.span(), "`title` is empty".into()));
    }
    let conditions = conditions_of(&raw)?;
    let duration_s = *raw.duration_s.get_ref();
    if !(10..=3600).contains(&duration_s) {
        return Err(at(&raw.duration_s.span(), "`duration_s` must be from 10 to 3600 seconds".into()));
    }
    let completion = completion_of(&raw)?;
    let consent_markdown = crate::consent::consent_text(&raw.consent, base)?;
    let max_participants = match &raw.max_participants {
        Some(m) if !(1..=10_000_000).contains(m.get_ref()) => {
            return Err(at(&m.span(), "`max_participants` must be from 1 to 10000000".into()));
        }
        Some(m) => Some(*m.get_ref() as u32),
        None => None,
    };
    let abandon_after_s = match &raw.abandon_after_s {
        Some(a) if *a.get_ref() < duration_s || *a.get_ref() > 7 * 86_400 => {
            return Err(at(&a.span(), "`abandon_after_s` must be at least `duration_s` and at most a week".into()));
        }
        Some(a) => *a.get_ref() as u32,
        None => 1800u32.max(duration_s as u32 * 2),
    };
    let sessions_per_minute = match &raw.sessions_per_minute {
        Some(m) if !(0..=100_000).contains(m.get_ref()) => {
            return Err(at(&m.span(), "`sessions_per_minute` must be from 0 (no limit) to 100000".into()));
        }
        Some(m) => *m.get_ref() as u32,
        None => DEFAULT_SESSIONS_PER_MINUTE,
    };
    let unstarted_expire_s = match &raw.unstarted_expire_s {
        Some(u) if !(1..=86_400).contains(u.get_ref()) => {
            return Err(at(&u.span(), "`unstarted_expire_s` must be from 1 to 86400 seconds".into()));
        }
        Some(u) => *u.get_ref() as u32,
        None => DEFAULT_UNSTARTED_EXPIRE_S,
    };
    let humans = bounded(&raw.humans, "humans", 1, 4, 1)?;
    let rooms = room_rules_of(&raw, humans)?;
    let require_exact_plan = planner_of(&raw, &conditions)?;
    let questionnaire_file = match &raw.questionnaire {
        Some(q) if !q.get_ref().ends_with(".toml") || q.get_ref().trim() != q.get_ref() => {
            return Err(at(&q.span(), "`questionnaire` is the path of a .toml file beside the study file".into()));
        }
        Some(q) => Some((q.get_ref().clone(), q.span())),
        None => None,
    };
    let bonus = bonus_of(&raw)?;
    if let Some(b) = &raw.base_path {
        check_base_path(b.get_ref()).map_err(|e| at(&b.span(), format!("`base_path`: {e}")))?;
    }
    let base_path = raw.base_path.as_ref().map(|b| b.get_ref().clone());
    let Endings { time_limit_s, outcomes, backup_every_s, backup_keep } = endings_of(&raw, duration_s)?;
    let crate::translations::Languages { languages, translations, language_files } = crate::translations::languages_of(
        crate::translations::RawLanguages {
            language: &raw.language,
            languages: &raw.languages,
            translations: &raw.translations,
            language_files: &raw.language_files,
            own_questionnaire: questionnaire_file.is_some(),
            rooms: humans > 1,
        },
        base,
    )?;
    let mut trusted_proxies = crate::proxies::TrustedProxies::default();
    for entry in raw.trusted_proxies.iter().flatten() {
        let one = crate::proxies::TrustedProxies::parse([entry.get_ref().as_str()])
            .map_err(|e| at(&entry.span(), format!("`trusted_proxies`: {e}")))?;
        trusted_proxies = trusted_proxies.with(&one);
    }
    Ok(Study {
        id: raw.id.into_inner(),
        title: raw.title.into_inner(),
        scenario: raw.scenario.into_inner(),
        conditions,
        duration_s: duration_s as u32,
        completion,
        consent_markdown,
        max_participants,
        abandon_after_s,
        allow_condition_override: raw.allow_condition_override.unwrap_or(false),
        sessions_per_minute,
        unstarted_expire_s,
        rooms,
        require_exact_plan,
        questionnaire: crate::questionnaire::Questionnaire::paper_in(languages[0]),
        questionnaire_file,
        bonus,
        trusted_proxies,
        base_path,
        outcomes,
        time_limit_s,
        sound_check_tries: bounded(&raw.sound_check_tries, "sound_check_tries", 0, 10, DEFAULT_SOUND_CHECK_TRIES)?,
        backup_every_s,
        backup_keep,
        words: languages.iter().map(|&l| (l, crate::language::Texts::shipped(l).clone())).collect(),
        languages,
        translations,
        language_files,
    })
}

/// `next_move_planner`: `"exact"` (its place in the file), or `"any"`.
fn planner_of(raw: &Raw, conditions: &[Condition]) -> Result<Option<std::ops::Range<usize>>, ScenarioError> {
    match &raw.next_move_planner {
        None => Ok(None),
        Some(p) if p.get_ref() == "any" => Ok(None),
        Some(p) if p.get_ref() == "exact" => {
            if !conditions.contains(&Condition::NextMove) {
                return Err(at(&p.span(), "`next_move_planner` is for a study with the next-move condition".into()));
            }
            Ok(Some(p.span()))
        }
        Some(p) => {
            Err(at(&p.span(), format!("`next_move_planner` must be \"exact\" or \"any\", not {:?}", p.get_ref())))
        }
    }
}

/// How sessions end besides finishing, and the backups: the study file's
/// `time_limit_s`, `[outcomes]`, `backup_every_s` and `backup_keep`.
struct Endings {
    time_limit_s: Option<u32>,
    outcomes: std::collections::BTreeMap<crate::outcome::Outcome, Completion>,
    backup_every_s: Option<u32>,
    backup_keep: u32,
}

fn endings_of(raw: &Raw, duration_s: i64) -> Result<Endings, ScenarioError> {
    let time_limit_s = match &raw.time_limit_s {
        Some(t) if *t.get_ref() < duration_s + 60 || *t.get_ref() > 86_400 => {
            return Err(at(
                &t.span(),
                "`time_limit_s` must be at least `duration_s` plus 60 seconds and at most a day".into(),
            ));
        }
        Some(t) => Some(*t.get_ref() as u32),
        None => None,
    };
    let outcomes = outcomes_of(raw)?;
    let backup_every_s = match &raw.backup_every_s {
        Some(b) if !(60..=604_800).contains(b.get_ref()) => {
            return Err(at(&b.span(), "`backup_every_s` must be from 60 seconds to a week".into()));
        }
        Some(b) => Some(*b.get_ref() as u32),
        None => None,
    };
    if let (Some(k), None) = (&raw.backup_keep, &raw.backup_every_s) {
        return Err(at(&k.span(), "`backup_keep` is for a study with `backup_every_s`".into()));
    }
    let backup_keep = bounded(&raw.backup_keep, "backup_keep", 1, 10_000, DEFAULT_BACKUP_KEEP)?;
    Ok(Endings { time_limit_s, outcomes, backup_every_s, backup_keep })
}

fn at(s: &std::ops::Range<usize>, m: String) -> ScenarioError {
    ScenarioError::at(s.clone(), m)
}

/// An optional whole number from `lo` to `hi`, or `default`.
fn bounded(v: &Option<Spanned<i64>>, name: &str, lo: i64, hi: i64, default: u32) -> Result<u32, ScenarioError> {
    match v {
        Some(x) if !(lo..=hi).contains(x.get_ref()) => {
            Err(ScenarioError::at(x.span(), format!("`{name}` must be from {lo} to {hi}")))
        }
        Some(x) => Ok(*x.get_ref() as u32),
        None => Ok(default),
    }
}

/// The conditions: each known, none twice, at least one.
fn conditions_of(raw: &Raw) -> Result<Vec<Condition>, ScenarioError> {
    let mut conditions = Vec::new();
    for c in raw.conditions.get_ref() {
        let cond: Condition =
            c.get_ref().parse().map_err(|e: kitchen::UnknownCondition| at(&c.span(), e.to_string()))?;
        if conditions.contains(&cond) {
            return Err(at(&c.span(), format!("condition `{cond}` is listed twice")));
        }
        conditions.push(cond);
    }
    if conditions.is_empty() {
        return Err(at(&raw.conditions.span(), "`conditions` needs at least one condition".into()));
    }
    Ok(conditions)
}

/// Where a participant goes at the end: a redirect with the code, one code
/// for everyone, or a code per session.
fn completion_of(raw: &Raw) -> Result<Completion, ScenarioError> {
    ending_of(&raw.completion_code, &raw.completion_url, "completion_code", "completion_url")
}

/// The `[outcomes.NAME]` tables: each a known outcome other than finishing,
/// with a `code`, a `url` or both.
fn outcomes_of(raw: &Raw) -> Result<std::collections::BTreeMap<crate::outcome::Outcome, Completion>, ScenarioError> {
    use crate::outcome::Outcome;
    let mut out = std::collections::BTreeMap::new();
    for (name, ending) in raw.outcomes.iter().flatten() {
        let outcome: Outcome = name.get_ref().parse().map_err(|e| at(&name.span(), format!("`[outcomes]`: {e}")))?;
        if outcome == Outcome::Finished {
            return Err(at(
                &name.span(),
                "finishing's code and redirect are `completion_code` and `completion_url`".into(),
            ));
        }
        let e = ending.get_ref();
        if e.code.is_none() && e.url.is_none() {
            return Err(at(&ending.span(), format!("`[outcomes.{outcome}]` needs a `code`, a `url` or both")));
        }
        out.insert(outcome, ending_of(&e.code, &e.url, "code", "url")?);
    }
    if out.contains_key(&Outcome::TimedOut) && raw.time_limit_s.is_none() {
        let (name, _) = raw.outcomes.iter().flatten().find(|(n, _)| n.get_ref() == "timed-out").expect("listed");
        return Err(at(&name.span(), "`[outcomes.timed-out]` is for a study with `time_limit_s`".into()));
    }
    for (o, name) in [(Outcome::PartnerLost, "partner-lost"), (Outcome::RoomFailed, "room-failed")] {
        if out.contains_key(&o) && raw.humans.as_ref().is_none_or(|h| *h.get_ref() < 2) {
            let (key, _) = raw.outcomes.iter().flatten().find(|(n, _)| n.get_ref() == name).expect("listed");
            return Err(at(&key.span(), format!("`[outcomes.{name}]` is for studies with `humans` of 2 or more")));
        }
    }
    Ok(out)
}

/// A code and a redirect template (either may be missing).
fn ending_of(
    code: &Option<Spanned<String>>,
    url: &Option<Spanned<String>>,
    code_key: &str,
    url_key: &str,
) -> Result<Completion, ScenarioError> {
    let code = match code {
        Some(c) => {
            let t = c.get_ref();
            if t.is_empty() || t.len() > 64 || !t.chars().all(|c| c.is_ascii_graphic()) {
                return Err(at(&c.span(), format!("`{code_key}` must be 1 to 64 printable ASCII characters")));
            }
            Some(t.clone())
        }
        None => None,
    };
    Ok(match url {
        Some(u) => {
            let t = u.get_ref();
            if !(t.starts_with("https://") || t.starts_with("http://")) {
                return Err(at(&u.span(), format!("`{url_key}` must start with https:// or http://")));
            }
            if !t.contains("{code}") {
                return Err(at(
                    &u.span(),
                    format!("`{url_key}` must contain `{{code}}` where the completion code goes"),
                ));
            }
            if t.chars().any(|c| c.is_whitespace() || c == '"' || c == '<' || c == '>') {
                return Err(at(&u.span(), format!("`{url_key}` contains a space, quote or angle bracket")));
            }
            Completion::Url { template: t.clone(), code }
        }
        None => code.map_or(Completion::PerSession, Completion::Code),
    })
}

/// The room rules of a study with several humans (none of their keys with
/// one human).
fn room_rules_of(raw: &Raw, humans: u32) -> Result<Option<RoomRules>, ScenarioError> {
    let room_keys = [
        ("lobby_timeout_s", &raw.lobby_timeout_s),
        ("round_deadline_ms", &raw.round_deadline_ms),
        ("reconnect_grace_s", &raw.reconnect_grace_s),
        ("start_timeout_s", &raw.start_timeout_s),
    ];
    Ok(if humans == 1 {
        if let Some((name, Some(v))) = room_keys.iter().find(|(_, v)| v.is_some()) {
            return Err(at(&v.span(), format!("`{name}` is for studies with `humans` of 2 or more")));
        }
        if let Some(p) = &raw.simulated_partner {
            return Err(at(&p.span(), "`simulated_partner` is for studies with `humans` of 2 or more".into()));
        }
        None
    } else {
        let partner = match &raw.simulated_partner {
            Some(p) => p.get_ref().parse::<kitchen::BotKind>().map_err(|e| at(&p.span(), e.to_string()))?,
            None => kitchen::BotKind::Compliant,
        };
        Some(RoomRules {
            humans,
            lobby_timeout_s: bounded(&raw.lobby_timeout_s, "lobby_timeout_s", 1, 3600, DEFAULT_LOBBY_TIMEOUT_S)?,
            round_deadline_ms: bounded(
                &raw.round_deadline_ms,
                "round_deadline_ms",
                20,
                60_000,
                DEFAULT_ROUND_DEADLINE_MS,
            )?,
            reconnect_grace_s: bounded(&raw.reconnect_grace_s, "reconnect_grace_s", 1, 600, DEFAULT_RECONNECT_GRACE_S)?,
            start_timeout_s: bounded(&raw.start_timeout_s, "start_timeout_s", 1, 600, DEFAULT_START_TIMEOUT_S)?,
            partner,
        })
    })
}

pub mod keys;
#[cfg(test)]
mod tests;
