//! One test suite for the store, run against both backends: every case is
//! an `async fn` of a fresh store, and `both!` makes a `sqlite` and a
//! `postgres` test of it. The PostgreSQL tests need a server: they are
//! ignored (shown as such by `cargo test`) unless run with `--ignored` and
//! `ADVISER_TEST_POSTGRES=postgres://USER@HOST:PORT/DB`; each gets a
//! database of its own on that server. `.ci/run` starts a throwaway cluster
//! and runs them.

use kitchen::Condition;
use store::{
    Append, Appended, Created, Database, Durability, NewRoom, NewSession, Progress, RoomAppend, RoomCreated, SeatRow,
    SessionFilter, Store, copy_store,
};

/// A fresh store of one backend (and what keeps it alive).
pub struct Fresh {
    pub db: Database,
    pub store: Store,
    _dir: Option<tempfile::TempDir>,
}

/// The PostgreSQL server the tests use; a clear failure when it is not set
/// (these tests only run with `--ignored`).
pub fn postgres_base() -> String {
    std::env::var("ADVISER_TEST_POSTGRES").unwrap_or_else(|_| {
        panic!(
            "this test needs PostgreSQL: set ADVISER_TEST_POSTGRES=postgres://USER@HOST:PORT/DB \
             (.ci/pg-cluster start DIR prints one)"
        )
    })
}

/// A database of its own on the test PostgreSQL server.
pub async fn postgres_database() -> Database {
    Database::Postgres(store::scratch_database(&postgres_base(), "adviser_test").await.unwrap())
}

pub async fn fresh(backend: &str) -> Fresh {
    match backend {
        "sqlite" => {
            let dir = tempfile::tempdir().unwrap();
            let db = Database::Sqlite(dir.path().join("study.sqlite"));
            let store = Store::open(&db, Durability::Full).await.unwrap();
            Fresh { db, store, _dir: Some(dir) }
        }
        _ => {
            let db = postgres_database().await;
            let store = Store::open(&db, Durability::Full).await.unwrap();
            Fresh { db, store, _dir: None }
        }
    }
}

macro_rules! both {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                super::$name(super::fresh("sqlite").await).await
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            #[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
            async fn postgres() {
                super::$name(super::fresh("postgres").await).await
            }
        }
    )*};
}

both!(
    migrations_are_applied_once_and_meta_keeps_or_replaces,
    assignment_is_balanced_resumes_and_respects_the_cap,
    one_participant_created_many_times_at_once_has_one_session,
    an_append_starts_only_where_the_session_is,
    an_append_for_a_withdrawn_session_never_lands_in_the_one_that_took_its_row_id,
    concurrent_appends_at_one_line_store_exactly_one_batch,
    many_sessions_appended_at_once_each_get_their_own_answer,
    answers_finishing_and_withdrawal,
    counts_stage_times_and_pages_agree,
    snapshots_stream_pages_and_nest,
    a_copy_is_checked_session_by_session,
    a_copy_to_portable_sqlite_keeps_everything_but_secrets,
    rooms_are_balanced_over_rooms_and_a_seat_is_taken_once,
    room_rounds_append_only_where_the_room_is_and_update_each_seat,
    a_withdrawn_room_participant_leaves_a_nameless_seat_and_pilot_rooms_go,
    a_waiting_participant_seen_again_keeps_counting_toward_the_cap,
    scenario_versions_are_numbered_once_per_hash_and_made_current_by_time,
    a_sound_check_is_stored_and_its_last_unheard_try_ends_the_session,
);

/// The sound check's tries are stored as they come; the last unheard try
/// ends the session as `cannot-take-part` with its code, in the same write;
/// an ended session takes no more tries; the counts and the status filter
/// see the outcome.
async fn a_sound_check_is_stored_and_its_last_unheard_try_ends_the_session(f: Fresh) {
    let mut n = new_session("snd", 1);
    n.forced = Some(Condition::Sound);
    let r = created(&f.store, n).await;
    assert_eq!(r.sound, None, "no try yet");
    let first =
        store::SoundCheck { tries: 1, heard: None, tries_json: r#"[{"tones":2,"answer":3,"audio":"running"}]"#.into() };
    assert!(f.store.save_sound(&r.session, first.clone(), None, 20).await.unwrap());
    let row = f.store.session(&r.session).await.unwrap().unwrap();
    assert_eq!((row.sound.as_ref(), row.outcome, row.last_seen_ms), (Some(&first), None, 20));
    let last = store::SoundCheck {
        tries: 2,
        heard: Some(false),
        tries_json: r#"[{"tones":2,"answer":3,"audio":"running"},{"tones":1,"answer":0,"audio":"running"}]"#.into(),
    };
    assert!(f.store.save_sound(&r.session, last.clone(), Some("NOSOUND".into()), 30).await.unwrap());
    let row = f.store.session(&r.session).await.unwrap().unwrap();
    assert_eq!(row.sound.as_ref(), Some(&last));
    assert_eq!(row.outcome, Some(study::outcome::Outcome::CannotTakePart));
    assert_eq!((row.outcome_ms, row.completion_code.as_deref()), (Some(30), Some("NOSOUND")));
    assert_eq!(row.status(0), "cannot-take-part");
    let again = store::SoundCheck { tries: 3, heard: Some(true), ..last.clone() };
    assert!(!f.store.save_sound(&r.session, again, None, 40).await.unwrap(), "an ended session takes no try");
    assert_eq!(f.store.session(&r.session).await.unwrap().unwrap().sound, Some(last));
    // Heard: stored, the session stays open.
    let mut n = new_session("snd2", 2);
    n.forced = Some(Condition::Sound);
    let r2 = created(&f.store, n).await;
    let heard = store::SoundCheck { tries: 1, heard: Some(true), tries_json: "[]".into() };
    assert!(f.store.save_sound(&r2.session, heard.clone(), None, 50).await.unwrap());
    let row2 = f.store.session(&r2.session).await.unwrap().unwrap();
    assert_eq!((row2.sound, row2.outcome), (Some(heard), None));
    let counts = f.store.counts("s", 0).await.unwrap();
    assert_eq!(counts.iter().find(|(c, _)| *c == Condition::Sound).map(|(_, k)| k.cannot_take_part), Some(1));
    let filter =
        SessionFilter { status: Some(store::SessionStatus::CannotTakePart), limit: 10, ..SessionFilter::default() };
    let (total, rows) = f.store.sessions_page("s", filter).await.unwrap();
    assert_eq!((total, rows[0].participant_id.as_str()), (1, "snd"));
}

fn version(hash: &str, at: i64) -> store::ScenarioVersion {
    store::ScenarioVersion {
        study: "s".into(),
        tables_hash: hash.into(),
        number: 0,
        scenario: "burger-study".into(),
        scenario_toml: format!("id = \"burger-study\" # {hash}\n"),
        origin: store::VersionOrigin::Studio,
        recorded_ms: at,
        current_ms: at,
    }
}

/// A study's scenario versions: a hash is numbered when first recorded and
/// never again; recording a known hash without `make_current` changes
/// nothing (a restart with the study file's scenario does not undo a
/// publish); with it, only a later time moves it up; studies number apart.
async fn scenario_versions_are_numbered_once_per_hash_and_made_current_by_time(f: Fresh) {
    let st = &f.store;
    let a = st
        .record_version(store::ScenarioVersion { origin: store::VersionOrigin::StudyFile, ..version("aa", 10) }, false);
    assert_eq!(a.await.unwrap().number, 1);
    assert_eq!(st.record_version(version("bb", 20), true).await.unwrap().number, 2);
    // The study file's again at a restart: kept as it was.
    let again = st.record_version(version("aa", 30), false).await.unwrap();
    assert_eq!((again.number, again.current_ms, again.origin), (1, 10, store::VersionOrigin::StudyFile));
    // Published again: current from then on, still number 1.
    let back = st.record_version(version("aa", 40), true).await.unwrap();
    assert_eq!((back.number, back.current_ms, back.recorded_ms), (1, 40, 10));
    // An older time never moves it back.
    assert_eq!(st.record_version(version("aa", 35), true).await.unwrap().current_ms, 40);
    let other = store::ScenarioVersion { study: "t".into(), ..version("aa", 50) };
    assert_eq!(st.record_version(other, true).await.unwrap().number, 1, "numbered per study");
    let all = st.scenario_versions("s").await.unwrap();
    assert_eq!(
        all.iter().map(|v| (v.number, v.tables_hash.as_str(), v.current_ms)).collect::<Vec<_>>(),
        [(1, "aa", 40), (2, "bb", 20)]
    );
    assert_eq!(all[1].scenario_toml, "id = \"burger-study\" # bb\n");
    // Many at once (two instances publishing together): each its own number.
    let many =
        futures_util::future::join_all((0..20).map(|i| st.record_version(version(&format!("h{i}"), 60 + i), true)));
    let mut numbers: Vec<u32> = many.await.into_iter().map(|r| r.unwrap().number).collect();
    numbers.sort();
    assert_eq!(numbers, (3..23).collect::<Vec<_>>());
    assert!(st.scenario_versions("nobody").await.unwrap().is_empty());
}

/// Regression: a room participant waiting in the lobby past
/// `unstarted_expire_s` stopped counting toward `max_participants`, so a full
/// study over-recruited. A session seen again (the lobby touches its
/// waiting every 30 s) counts from its last sighting; failed and timed-out
/// sessions never count.
async fn a_waiting_participant_seen_again_keeps_counting_toward_the_cap(f: Fresh) {
    let capped = |pid: &str, now: i64| NewSession {
        now_ms: now,
        max_participants: Some(1),
        unstarted_before_ms: now - 600_000,
        abandoned_before_ms: now - 1_800_000,
        ..new_session(pid, 0)
    };
    let a = created(&f.store, capped("waits", 1_000)).await;
    // 11 minutes on: unseen, it no longer counts.
    let later = 1_000 + 660_000;
    assert!(matches!(f.store.create_session(capped("probe", later)).await.unwrap(), Created::New(_)));
    f.store
        .delete(
            &f.store
                .sessions_page("s", SessionFilter { limit: 10, ..SessionFilter::default() })
                .await
                .unwrap()
                .1
                .iter()
                .find(|r| r.participant_id == "probe")
                .unwrap()
                .session,
        )
        .await
        .unwrap();
    // Seen again (waiting in the lobby): it counts, the study is full.
    assert_eq!(f.store.touch(vec![a.session.clone(), "nobody".into()], later).await.unwrap(), 1);
    assert!(matches!(f.store.create_session(capped("late", later + 1)).await.unwrap(), Created::Full));
    // Ended as failed-check: it stops counting at once.
    let record = store::CheckRecord { tries: 1, passed: Some(false), first_right: 0, answers: "{}".into() };
    assert!(f.store.save_check(&a.session, record, None, later + 2).await.unwrap());
    assert!(matches!(f.store.create_session(capped("next", later + 3)).await.unwrap(), Created::New(_)));
}

pub fn new_session(pid: &str, tie: u64) -> NewSession {
    NewSession {
        session: study::ids::random_hex(16),
        study: "s".into(),
        participant_id: pid.into(),
        platform_study_id: Some("plat".into()),
        platform_session_id: None,
        conditions: vec![Condition::LeastLimiting, Condition::NextMove, Condition::NoAdvice],
        forced: None,
        seed: (1u64 << 52) + tie,
        tie_break: tie,
        scenario: "burger-study".into(),
        tables_hash: "h".into(),
        duration_s: 120,
        user_agent: "test \u{e9}".into(),
        now_ms: 1_000,
        abandoned_before_ms: 0,
        max_participants: None,
        unstarted_before_ms: 0,
        pilot: false,
        language: kitchen::words::Language::English,
    }
}

pub async fn created(store: &Store, n: NewSession) -> store::SessionRow {
    match store.create_session(n).await.unwrap() {
        Created::New(r) => r,
        other => panic!("expected a new session, got {other:?}"),
    }
}

fn lines(from: u32, k: u32, tag: &str) -> Vec<String> {
    (from..from + k).map(|i| format!("{{\"line\":{i},\"tag\":\"{tag}\"}}")).collect()
}

fn append(row: &store::SessionRow, from: u32, lines: Vec<String>, ended: bool) -> Append {
    let progress =
        Progress { steps: from + lines.len() as u32, duration_ms: ended.then_some(1234.5), ..Progress::default() };
    Append { sid: row.id, session: row.session.clone(), from, lines, progress, ended, now_ms: 2_000 + from as i64 }
}

async fn migrations_are_applied_once_and_meta_keeps_or_replaces(f: Fresh) {
    assert!(f.store.set_meta("k", "one", false).await.unwrap());
    assert!(!f.store.set_meta("k", "two", false).await.unwrap(), "kept: the key is there");
    assert_eq!(f.store.meta("k").await.unwrap().as_deref(), Some("one"));
    assert!(f.store.set_meta("k", "three", true).await.unwrap());
    assert_eq!(f.store.meta("k").await.unwrap().as_deref(), Some("three"));
    assert_eq!(f.store.meta("absent").await.unwrap(), None);
    let row = created(&f.store, new_session("p", 0)).await;
    // Opening again (another instance, or a restart) migrates nothing and sees everything.
    let again = Store::open(&f.db, Durability::Full).await.unwrap();
    assert_eq!(again.meta("k").await.unwrap().as_deref(), Some("three"));
    assert_eq!(again.session(&row.session).await.unwrap().unwrap(), row);
    assert_eq!(again.shared(), matches!(f.db, Database::Postgres(_)));
}

async fn assignment_is_balanced_resumes_and_respects_the_cap(f: Fresh) {
    // 30 sessions over 3 conditions, created concurrently: 10 each.
    let mut tasks = Vec::new();
    for i in 0..30u64 {
        let store = f.store.clone();
        tasks.push(tokio::spawn(async move { created(&store, new_session(&format!("p{i}"), i * 7919)).await }));
    }
    let mut per = std::collections::BTreeMap::new();
    for t in tasks {
        *per.entry(t.await.unwrap().condition.name()).or_insert(0) += 1;
    }
    assert_eq!(per.values().copied().collect::<Vec<_>>(), vec![10, 10, 10], "{per:?}");
    // The same participant again: resumed, with the activity time moved on.
    let mut again = new_session("p3", 1);
    again.now_ms = 5_000;
    let Created::Resumed(r) = f.store.create_session(again).await.unwrap() else { panic!("resumed") };
    assert_eq!((r.participant_id.as_str(), r.last_seen_ms), ("p3", 5_000));
    // A cap of 30 active sessions: full, except for a pilot.
    let mut capped = new_session("late", 0);
    capped.max_participants = Some(30);
    assert_eq!(f.store.create_session(capped.clone()).await.unwrap(), Created::Full);
    let pilot = NewSession { pilot: true, forced: Some(Condition::NoAdvice), ..capped };
    let row = created(&f.store, pilot).await;
    assert!(row.pilot);
    assert_eq!(row.condition, Condition::NoAdvice);
    // Pilot sessions do not count towards the balance.
    let counts = f.store.counts("s", 0).await.unwrap();
    let started: Vec<u32> = counts.iter().map(|c| c.1.started).collect();
    assert_eq!(started, vec![10, 10, 10]);
    assert_eq!(counts.iter().map(|c| c.1.pilot).sum::<u32>(), 1);
}

async fn one_participant_created_many_times_at_once_has_one_session(f: Fresh) {
    let other = Store::open(&f.db, Durability::Full).await.unwrap();
    let mut tasks = Vec::new();
    for i in 0..12u64 {
        let store = if i % 2 == 0 { f.store.clone() } else { other.clone() };
        // Others arrive in the same groups, and one participant finishes meanwhile.
        tasks.push(tokio::spawn(async move {
            let _ = store.create_session(new_session(&format!("bystander{i}"), i)).await.unwrap();
            store.create_session(new_session("same", i)).await.unwrap()
        }));
    }
    let (mut new, mut resumed, mut keys) = (0, 0, Vec::new());
    for t in tasks {
        match t.await.unwrap() {
            Created::New(r) => {
                new += 1;
                keys.push(r.session);
            }
            Created::Resumed(r) => {
                resumed += 1;
                keys.push(r.session);
            }
            other => panic!("{other:?}"),
        }
    }
    keys.dedup();
    assert_eq!((new, resumed, keys.len()), (1, 11, 1), "one session for one participant");
    let counts = f.store.counts("s", 0).await.unwrap();
    assert_eq!(counts.iter().map(|c| c.1.started).sum::<u32>(), 13);
}

async fn an_append_starts_only_where_the_session_is(f: Fresh) {
    let row = created(&f.store, new_session("p", 0)).await;
    assert_eq!(f.store.append(append(&row, 0, lines(0, 3, "a"), false)).await.unwrap(), Appended::Stored);
    let at = f.store.session(&row.session).await.unwrap().unwrap();
    assert_eq!((at.stored, at.started_ms, at.ended_ms, at.progress.steps), (3, Some(2_000), None, 3));
    // Not where the session is: nothing written, and told where it is.
    assert_eq!(f.store.append(append(&row, 1, lines(1, 3, "b"), false)).await.unwrap(), Appended::Moved { stored: 3 });
    assert_eq!(f.store.append(append(&row, 5, lines(5, 1, "b"), false)).await.unwrap(), Appended::Moved { stored: 3 });
    assert_eq!(f.store.append(append(&row, 3, lines(3, 2, "a"), true)).await.unwrap(), Appended::Stored);
    let at = f.store.session(&row.session).await.unwrap().unwrap();
    assert_eq!((at.stored, at.ended, at.ended_ms, at.progress.duration_ms), (5, true, Some(2_003), Some(1234.5)));
    assert_eq!(f.store.lines(&row.session, 0, 99).await.unwrap(), lines(0, 5, "a"));
    assert_eq!(f.store.lines(&row.session, 2, 4).await.unwrap(), lines(2, 2, "a"));
    // Text is kept byte for byte (quotes, backslashes, non-ASCII).
    let odd = created(&f.store, new_session("odd", 1)).await;
    let text = vec!["{\"s\":\"\\\"x\\\\ \u{1F354} caf\u{e9}\"}".to_string(), "'; DROP TABLE lines; --".into()];
    assert_eq!(f.store.append(append(&odd, 0, text.clone(), false)).await.unwrap(), Appended::Stored);
    assert_eq!(f.store.lines(&odd.session, 0, 2).await.unwrap(), text);
    // A withdrawn session takes nothing.
    assert_eq!(f.store.delete(&row.session).await.unwrap(), Some(5));
    assert_eq!(f.store.append(append(&row, 5, lines(5, 1, "a"), false)).await.unwrap(), Appended::Gone);
}

/// Regression: SQLite gives a new row the id of a deleted last row, and an
/// append matched on the id alone, so a late batch for a withdrawn session
/// could land in the next participant's.
async fn an_append_for_a_withdrawn_session_never_lands_in_the_one_that_took_its_row_id(f: Fresh) {
    let gone = created(&f.store, new_session("gone", 0)).await;
    assert_eq!(f.store.delete(&gone.session).await.unwrap(), Some(0));
    let next = created(&f.store, new_session("next", 1)).await;
    let late = append(&gone, 0, lines(0, 2, "late"), false);
    assert_eq!(f.store.append(late).await.unwrap(), Appended::Gone);
    let at = f.store.session(&next.session).await.unwrap().unwrap();
    assert_eq!((at.stored, f.store.lines(&next.session, 0, 9).await.unwrap().len()), (0, 0));
}

async fn concurrent_appends_at_one_line_store_exactly_one_batch(f: Fresh) {
    // Two handles on one database (two instances, on PostgreSQL).
    let other = Store::open(&f.db, Durability::Full).await.unwrap();
    let row = created(&f.store, new_session("p", 0)).await;
    for round in 0..5u32 {
        let from = round * 4;
        let mut tasks = Vec::new();
        for w in 0..8 {
            let store = if w % 2 == 0 { f.store.clone() } else { other.clone() };
            let ap = append(&row, from, lines(from, 4, &format!("w{w}")), false);
            tasks.push(tokio::spawn(async move { (w, store.append(ap).await.unwrap()) }));
        }
        let mut winners = Vec::new();
        for t in tasks {
            let (w, r) = t.await.unwrap();
            match r {
                Appended::Stored => winners.push(w),
                Appended::Moved { .. } => {}
                Appended::Gone => panic!("the session is there"),
            }
        }
        assert_eq!(winners.len(), 1, "round {round}: exactly one batch is stored, got {winners:?}");
        let held = f.store.lines(&row.session, from, from + 4).await.unwrap();
        assert_eq!(held, lines(from, 4, &format!("w{}", winners[0])), "round {round}: the winner's lines, no mix");
    }
    let at = other.session(&row.session).await.unwrap().unwrap();
    assert_eq!(at.stored, 20);
    assert_eq!(f.store.lines(&row.session, 0, 100).await.unwrap().len(), 20, "no duplicate, no gap");
}

async fn many_sessions_appended_at_once_each_get_their_own_answer(f: Fresh) {
    // 60 sessions; every round all of them post at once (one group, on
    // PostgreSQL one statement), a third of them from the wrong line, and
    // one was withdrawn.
    let mut rows = Vec::new();
    for i in 0..60u64 {
        rows.push(created(&f.store, new_session(&format!("m{i}"), i)).await);
    }
    let withdrawn = rows[7].clone();
    f.store.delete(&withdrawn.session).await.unwrap();
    let mut stored = vec![0u32; rows.len()];
    for round in 0..4u32 {
        let mut tasks = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            let wrong = (i as u32 + round).is_multiple_of(3);
            let from = if wrong { stored[i] + 1 } else { stored[i] };
            let k = 1 + (i as u32 % 4);
            let ap = append(row, from, lines(from, k, &format!("m{i}")), false);
            let store = f.store.clone();
            tasks.push(tokio::spawn(async move { (i, from, k, store.append(ap).await.unwrap()) }));
        }
        for t in tasks {
            let (i, from, k, r) = t.await.unwrap();
            let want = if i == 7 {
                Appended::Gone
            } else if from == stored[i] {
                Appended::Stored
            } else {
                Appended::Moved { stored: stored[i] }
            };
            assert_eq!(r, want, "round {round}, session {i}");
            if r == Appended::Stored {
                stored[i] += k;
            }
        }
    }
    for (i, row) in rows.iter().enumerate().filter(|(i, _)| *i != 7) {
        let at = f.store.session(&row.session).await.unwrap().unwrap();
        assert_eq!(at.stored, stored[i], "session {i}");
        let held = f.store.lines(&row.session, 0, 100).await.unwrap();
        assert_eq!(held, lines(0, stored[i], &format!("m{i}")), "session {i}: its own lines, dense");
    }
}

async fn answers_finishing_and_withdrawal(f: Fresh) {
    let row = created(&f.store, new_session("p", 0)).await;
    assert!(!f.store.finish(&row.session, "C", None, 10).await.unwrap(), "not ended, not answered");
    f.store.append(append(&row, 0, lines(0, 2, "a"), true)).await.unwrap();
    assert!(!f.store.finish(&row.session, "C", None, 10).await.unwrap(), "not answered");
    assert!(f.store.save_answers(&row.session, "{\"q\":1}".into(), 20).await.unwrap());
    assert!(f.store.finish(&row.session, "CODE-1", None, 30).await.unwrap());
    assert!(!f.store.finish(&row.session, "CODE-2", None, 40).await.unwrap(), "finished once");
    assert!(!f.store.save_answers(&row.session, "{}".into(), 50).await.unwrap(), "answers are final");
    let at = f.store.session(&row.session).await.unwrap().unwrap();
    assert_eq!(
        (at.answers.as_deref(), at.answers_ms, at.finished_ms, at.completion_code.as_deref()),
        (Some("{\"q\":1}"), Some(20), Some(30), Some("CODE-1"))
    );
    assert_eq!(f.store.create_session(new_session("p", 0)).await.unwrap(), Created::AlreadyParticipated);
    // Pilot sessions go together, with their lines; the others stay.
    let mut keys = Vec::new();
    for i in 0..3 {
        let n = NewSession { pilot: true, forced: Some(Condition::NextMove), ..new_session(&format!("pilot{i}"), i) };
        let r = created(&f.store, n).await;
        f.store.append(append(&r, 0, lines(0, 1, "p"), false)).await.unwrap();
        keys.push(r.session);
    }
    keys.sort();
    assert_eq!(f.store.delete_pilot("s").await.unwrap(), keys);
    assert!(f.store.session(&keys[0]).await.unwrap().is_none());
    assert!(f.store.session(&row.session).await.unwrap().is_some());
    assert_eq!(f.store.delete("0".repeat(32).as_str()).await.unwrap(), None);
    assert_eq!(f.store.delete(&row.session).await.unwrap(), Some(2));
    assert!(f.store.session(&row.session).await.unwrap().is_none());
}

async fn counts_stage_times_and_pages_agree(f: Fresh) {
    for i in 0..12u64 {
        let mut n = new_session(&format!("p{i:02}"), i);
        n.now_ms = 1_000 + i as i64;
        n.forced = Some([Condition::LeastLimiting, Condition::NoAdvice][i as usize % 2]);
        let r = created(&f.store, n).await;
        if i % 3 != 0 {
            f.store.append(append(&r, 0, lines(0, 2, "a"), i % 3 == 2)).await.unwrap();
        }
        if i % 3 == 2 && i < 8 {
            f.store.save_answers(&r.session, "{}".into(), 3_000).await.unwrap();
            f.store.finish(&r.session, "C", None, 3_001).await.unwrap();
        }
    }
    let counts = f.store.counts("s", 2_001).await.unwrap();
    let got: Vec<(Condition, u32, u32)> = counts.iter().map(|(c, k)| (*c, k.started, k.finished)).collect();
    assert_eq!(got, vec![(Condition::LeastLimiting, 6, 1), (Condition::NoAdvice, 6, 1)]);
    let times = f.store.stage_times("s").await.unwrap();
    assert_eq!(times.len(), 12);
    assert!(times.windows(2).all(|w| w[0].created_ms <= w[1].created_ms));
    assert_eq!(times.iter().filter(|t| t.started).count(), 8);
    assert_eq!(times.iter().filter(|t| t.ended).count(), 4);
    let page = |status: Option<&str>, condition: Option<Condition>, limit, offset| SessionFilter {
        condition,
        status: status.map(|s| s.parse().unwrap()),
        pilot: None,
        abandoned_before_ms: 0,
        limit,
        offset,
    };
    let (total, rows) = f.store.sessions_page("s", page(None, None, 5, 0)).await.unwrap();
    assert_eq!((total, rows.len()), (12, 5));
    assert_eq!(rows[0].participant_id, "p11", "newest first");
    let (_, rest) = f.store.sessions_page("s", page(None, None, 100, 10)).await.unwrap();
    assert_eq!(rest.iter().map(|r| r.participant_id.as_str()).collect::<Vec<_>>(), vec!["p01", "p00"]);
    let (finished, _) = f.store.sessions_page("s", page(Some("finished"), None, 100, 0)).await.unwrap();
    assert_eq!(finished, 2);
    let (na, _) = f.store.sessions_page("s", page(Some("finished"), Some(Condition::NoAdvice), 100, 0)).await.unwrap();
    assert_eq!(na, 1);
    let (consented, _) = f.store.sessions_page("s", page(Some("consented"), None, 100, 0)).await.unwrap();
    assert_eq!(consented, 4);
    // An unknown status cannot reach the store: it is not a `SessionStatus`.
    assert!("no-such-status".parse::<store::SessionStatus>().is_err());
}

async fn snapshots_stream_pages_and_nest(f: Fresh) {
    // More rows than one page of a PostgreSQL portal (512), in sessions and in one log.
    let long = created(&f.store, new_session("long", 0)).await;
    let many = lines(0, 1300, "l");
    for (i, chunk) in many.chunks(100).enumerate() {
        f.store.append(append(&long, i as u32 * 100, chunk.to_vec(), false)).await.unwrap();
    }
    for i in 0..600u64 {
        let mut n = new_session(&format!("q{i:03}"), i);
        n.now_ms = 2_000 + i as i64;
        let r = created(&f.store, n).await;
        if i % 100 == 0 {
            f.store.append(append(&r, 0, lines(0, 2, "q"), false)).await.unwrap();
        }
    }
    let many2 = many.clone();
    let (sessions, lines_of_long, line_count, order_ok) = f
        .store
        .snapshot(move |snap| {
            let mut sessions = 0;
            let mut long_lines = Vec::new();
            let mut err = None;
            // Reading a log inside the session stream (as sessions.json does).
            snap.for_each_session("s", |row| {
                sessions += 1;
                if row.participant_id == "long" {
                    match snap.log_lines(row.id) {
                        Ok(l) => long_lines = l,
                        Err(e) => err = Some(e),
                    }
                }
                true
            })?;
            assert!(err.is_none(), "{err:?}");
            let mut n = 0;
            let mut last: Option<(String, u32)> = None;
            let mut order_ok = true;
            snap.for_each_line("s", |l| {
                n += 1;
                if let Some((s, k)) = &last
                    && s == l.session
                {
                    order_ok &= l.n == k + 1;
                }
                last = Some((l.session.to_string(), l.n));
                true
            })?;
            Ok((sessions, long_lines, n, order_ok))
        })
        .await
        .unwrap();
    assert_eq!(sessions, 601);
    assert_eq!(lines_of_long, many2);
    assert_eq!(line_count, 1300 + 6 * 2);
    assert!(order_ok);
    // Stopping early stops.
    let seen = f
        .store
        .snapshot(|snap| {
            let mut k = 0;
            snap.for_each_session("s", |_| {
                k += 1;
                k < 3
            })?;
            Ok(k)
        })
        .await
        .unwrap();
    assert_eq!(seen, 3);
}

/// A few sessions with logs, answers and a pilot, in `store`.
async fn some_study(store: &Store) {
    for i in 0..7u64 {
        let mut n = new_session(&format!("c{i}"), i);
        n.pilot = i == 6;
        n.forced = n.pilot.then_some(Condition::NoAdvice);
        if i == 4 {
            n.language = kitchen::words::Language::German;
        }
        let r = created(store, n).await;
        assert_eq!(
            r.language,
            if i == 4 { kitchen::words::Language::German } else { kitchen::words::Language::English }
        );
        store.append(append(&r, 0, lines(0, 3 + i as u32, "c"), i % 2 == 0)).await.unwrap();
        if i % 2 == 0 {
            store.save_answers(&r.session, format!("{{\"i\":{i}}}"), 9).await.unwrap();
        }
        if i == 0 {
            store.finish(&r.session, "CODE", None, 10).await.unwrap();
        }
        if i == 2 {
            store.finish(&r.session, "LOST", Some(study::outcome::Outcome::PartnerLost), 11).await.unwrap();
        }
        if i == 3 {
            let record =
                store::CheckRecord { tries: 2, passed: Some(false), first_right: 1, answers: "{\"q\":1}".into() };
            assert!(store.save_check(&r.session, record, Some("FAIL".into()), 12).await.unwrap());
        }
        if i == 1 {
            let record = store::SoundCheck {
                tries: 2,
                heard: Some(false),
                tries_json:
                    r#"[{"tones":1,"answer":2,"audio":"running"},{"tones":3,"answer":0,"audio":"no Web Audio"}]"#.into(),
            };
            assert!(store.save_sound(&r.session, record, Some("DEAF".into()), 12).await.unwrap());
        }
        if i == 4 {
            let record = store::SoundCheck { tries: 1, heard: Some(true), tries_json: "[]".into() };
            assert!(store.save_sound(&r.session, record, None, 12).await.unwrap());
        }
        if i == 5 {
            let record =
                store::CheckRecord { tries: 1, passed: Some(true), first_right: 3, answers: "{\"q\":0}".into() };
            assert!(store.save_check(&r.session, record, None, 12).await.unwrap());
            assert!(
                store.end_as(&r.session, study::outcome::Outcome::TimedOut, Some("LATE".into()), 13).await.unwrap()
            );
            assert!(!store.end_as(&r.session, study::outcome::Outcome::TimedOut, None, 14).await.unwrap(), "once");
        }
    }
    for (pid, pilot) in [("no-1", false), ("no-2", true)] {
        let d = store::DeclineRow {
            id: 0,
            study: "s".into(),
            participant_id: pid.into(),
            platform_study_id: Some("P".into()),
            platform_session_id: None,
            user_agent: "ua".into(),
            created_ms: 5,
            pilot,
            completion_code: Some("NO".into()),
        };
        store.decline(d).await.unwrap();
    }
    let other = NewSession { study: "other".into(), ..new_session("x", 0) };
    created(store, other).await;
    store.set_meta("researcher_token_sha256", "abc", true).await.unwrap();
    store.set_meta("secret.pilot", "not for exports", true).await.unwrap();
    store.record_version(version("v1", 5), false).await.unwrap();
    store.record_version(version("v2", 6), true).await.unwrap();
}

async fn a_copy_is_checked_session_by_session(f: Fresh) {
    // From SQLite (what `adviser migrate` starts from) into this backend.
    let dir = tempfile::tempdir().unwrap();
    let src = Store::open(&Database::Sqlite(dir.path().join("src.sqlite")), Durability::Full).await.unwrap();
    some_study(&src).await;
    let r = copy_store(&src, &f.store).await.unwrap();
    assert_eq!(r.studies.len(), 2);
    let s = &r.studies["s"];
    assert_eq!((s.sessions, s.lines, s.copied, s.present), (7, 3 + 4 + 5 + 6 + 7 + 8 + 9, 7, 0));
    assert_eq!((s.declines, s.declines_copied), (2, 2));
    let strip = |v: Vec<store::DeclineRow>| v.into_iter().map(|d| store::DeclineRow { id: 0, ..d }).collect::<Vec<_>>();
    assert_eq!(strip(f.store.declines("s").await.unwrap()), strip(src.declines("s").await.unwrap()));
    assert_eq!(r.meta_copied, vec!["researcher_token_sha256".to_string(), "secret.pilot".into()]);
    assert_eq!(r.versions_copied, vec![("s".to_string(), 1), ("s".to_string(), 2)]);
    assert_eq!(f.store.scenario_versions("s").await.unwrap(), src.scenario_versions("s").await.unwrap());
    // Every row and log is there as it was (its language too).
    let a = src.sessions_page("s", SessionFilter { limit: 100, ..SessionFilter::default() }).await.unwrap().1;
    assert_eq!(a.iter().filter(|r| r.language == kitchen::words::Language::German).count(), 1);
    for row in &a {
        let b = f.store.session(&row.session).await.unwrap().unwrap();
        assert_eq!(store::SessionRow { id: 0, ..b }, store::SessionRow { id: 0, ..row.clone() });
        assert_eq!(f.store.lines(&row.session, 0, 100).await.unwrap(), src.lines(&row.session, 0, 100).await.unwrap());
    }
    // Again: nothing copied twice, the check still holds, the hash is the same.
    let again = copy_store(&src, &f.store).await.unwrap();
    assert!(again.versions_copied.is_empty(), "versions not copied twice");
    assert_eq!((again.studies["s"].copied, again.studies["s"].present), (0, 7));
    assert_eq!((again.studies["s"].declines, again.studies["s"].declines_copied), (2, 0), "declines not copied twice");
    assert_eq!(again.studies["s"].hash, s.hash);
    // A destination whose session differs fails the check, naming it.
    let other = tempfile::tempdir().unwrap();
    let dst = Store::open(&Database::Sqlite(other.path().join("d.sqlite")), Durability::Full).await.unwrap();
    let first = &a[a.len() - 1];
    let n = NewSession { session: first.session.clone(), ..new_session(&first.participant_id, 0) };
    created(&dst, n).await;
    let e = copy_store(&src, &dst).await.unwrap_err().to_string();
    assert!(e.contains(&first.session) && e.contains("differs"), "{e}");
}

async fn a_copy_to_portable_sqlite_keeps_everything_but_secrets(f: Fresh) {
    some_study(&f.store).await;
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("copy.sqlite");
    f.store.sqlite_copy(dest.clone()).await.unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&dest).unwrap().permissions().mode() & 0o777, 0o600);
    }
    let copy = Store::open(&Database::Sqlite(dest.clone()), Durability::Full).await.unwrap();
    assert_eq!(copy.meta("researcher_token_sha256").await.unwrap().as_deref(), Some("abc"));
    assert_eq!(copy.meta("secret.pilot").await.unwrap(), None, "secrets stay in the server");
    assert_eq!(copy.scenario_versions("s").await.unwrap(), f.store.scenario_versions("s").await.unwrap());
    // Equal to the original, session by session (the copy check, run backwards).
    let back = copy_store(&copy, &f.store).await.unwrap();
    assert_eq!((back.studies["s"].sessions, back.studies["s"].present, back.studies["s"].copied), (7, 7, 0));
    assert_eq!((back.studies["s"].declines, back.studies["s"].declines_copied), (2, 0), "the declines are in the copy");
    let statuses: Vec<String> = copy
        .sessions_page("s", SessionFilter { limit: 100, ..SessionFilter::default() })
        .await
        .unwrap()
        .1
        .iter()
        .map(|r| r.status(0).to_string())
        .collect();
    for want in ["finished", "partner-lost", "failed-check", "cannot-take-part", "timed-out"] {
        assert!(statuses.iter().any(|s| s == want), "{want} in {statuses:?}");
    }
    let c = rusqlite_count(&dest);
    assert_eq!(c, (8, 3 + 4 + 5 + 6 + 7 + 8 + 9));
    // An existing file is not overwritten.
    let e = f.store.sqlite_copy(dest).await.unwrap_err().to_string();
    assert!(e.contains("exists already"), "{e}");
}

fn rusqlite_count(path: &std::path::Path) -> (i64, i64) {
    let c = rusqlite::Connection::open(path).unwrap();
    let s = c.query_row("SELECT COUNT(*) FROM sessions", [], |r| r.get(0)).unwrap();
    let l = c.query_row("SELECT COUNT(*) FROM lines", [], |r| r.get(0)).unwrap();
    (s, l)
}

/// The SQLite backend as the PostgreSQL backend's oracle: random sequences
/// of operations (fixed seeds), applied to both, give the same answers
/// (row ids aside) and leave the same data.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn the_backends_agree_on_random_operation_sequences() {
    use store::SessionRow;
    fn norm(r: SessionRow) -> SessionRow {
        SessionRow { id: 0, ..r }
    }
    fn norm_created(c: Created) -> Created {
        match c {
            Created::New(r) => Created::New(norm(r)),
            Created::Resumed(r) => Created::Resumed(norm(r)),
            other => other,
        }
    }
    for seed in 1..=8u64 {
        let (a, b) = (fresh("sqlite").await, fresh("postgres").await);
        let mut rng = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let mut next = |n: u64| kitchen::splitmix64(&mut rng) % n;
        // Per created session: its key and row ids on both sides.
        let mut keys: Vec<(String, i64, i64)> = Vec::new();
        for op in 0..120u64 {
            let now = 10_000 + op as i64 * 100;
            let what = next(100);
            let ctx = format!("seed {seed}, op {op} ({what})");
            if what < 25 || keys.is_empty() {
                let pid = format!("p{}", next(12));
                let mut n = new_session(&pid, next(1000));
                n.session = format!("{:016x}{:016x}", seed, op);
                n.now_ms = now;
                n.abandoned_before_ms = now - 3_000;
                n.unstarted_before_ms = now - 1_500;
                n.pilot = next(6) == 0;
                if n.pilot || next(5) == 0 {
                    n.forced =
                        Some([Condition::LeastLimiting, Condition::NextMove, Condition::NoAdvice][next(3) as usize]);
                }
                if next(4) == 0 {
                    n.max_participants = Some(next(8) as u32);
                }
                let (x, y) =
                    (a.store.create_session(n.clone()).await.unwrap(), b.store.create_session(n).await.unwrap());
                if let (Created::New(rx), Created::New(ry)) = (&x, &y) {
                    keys.push((rx.session.clone(), rx.id, ry.id));
                }
                assert_eq!(norm_created(x), norm_created(y), "{ctx}");
                continue;
            }
            let (key, ia, ib) = keys[next(keys.len() as u64) as usize].clone();
            match what {
                25..=59 => {
                    let stored = a.store.session(&key).await.unwrap().map_or(0, |r| r.stored);
                    let from = match next(6) {
                        0 => stored.saturating_sub(1),
                        1 => stored + 1,
                        _ => stored,
                    };
                    let k = 1 + next(5) as u32;
                    let progress = Progress { steps: from + k, duration_ms: None, ..Progress::default() };
                    let mut ap = Append {
                        sid: ia,
                        session: key.clone(),
                        from,
                        lines: lines(from, k, &format!("s{seed}")),
                        progress,
                        ended: next(8) == 0,
                        now_ms: 0,
                    };
                    ap.now_ms = now;
                    ap.progress.violations = next(3) as u32;
                    ap.progress.pauses = next(2) as u32;
                    ap.progress.paused_ms = next(500) as f64 / 8.0;
                    let x = a.store.append(ap.clone()).await.unwrap();
                    let y = b.store.append(Append { sid: ib, ..ap }).await.unwrap();
                    assert_eq!(x, y, "{ctx}: append at {from} of {stored}");
                }
                60..=69 => {
                    let json = format!("{{\"a\":{}}}", next(7));
                    let x = a.store.save_answers(&key, json.clone(), now).await.unwrap();
                    assert_eq!(x, b.store.save_answers(&key, json, now).await.unwrap(), "{ctx}");
                }
                70..=79 => {
                    let x = a.store.finish(&key, "CODE", None, now).await.unwrap();
                    assert_eq!(x, b.store.finish(&key, "CODE", None, now).await.unwrap(), "{ctx}");
                }
                80..=83 => {
                    let x = a.store.delete(&key).await.unwrap();
                    assert_eq!(x, b.store.delete(&key).await.unwrap(), "{ctx}");
                }
                84 => {
                    let x = a.store.delete_pilot("s").await.unwrap();
                    assert_eq!(x, b.store.delete_pilot("s").await.unwrap(), "{ctx}");
                }
                85..=89 => {
                    let (k, v, replace) = (format!("k{}", next(3)), format!("v{}", next(3)), next(2) == 0);
                    let x = a.store.set_meta(&k, &v, replace).await.unwrap();
                    assert_eq!(x, b.store.set_meta(&k, &v, replace).await.unwrap(), "{ctx}");
                    assert_eq!(a.store.meta(&k).await.unwrap(), b.store.meta(&k).await.unwrap(), "{ctx}");
                }
                _ => {
                    let (from, to) = (next(6) as u32, next(12) as u32);
                    let x = a.store.lines(&key, from, to).await.unwrap();
                    assert_eq!(x, b.store.lines(&key, from, to).await.unwrap(), "{ctx}");
                    let cutoff = now - next(4000) as i64;
                    assert_eq!(a.store.counts("s", cutoff).await.unwrap(), b.store.counts("s", cutoff).await.unwrap());
                    let status = ["finished", "abandoned", "questionnaire", "playing", "consented"][next(5) as usize];
                    let filter = SessionFilter {
                        condition: (next(2) == 0).then_some(Condition::NextMove),
                        status: (next(3) > 0).then(|| status.parse().unwrap()),
                        pilot: [None, Some(true), Some(false)][next(3) as usize],
                        abandoned_before_ms: cutoff,
                        offset: next(3) as u32,
                        limit: 1 + next(6) as u32,
                    };
                    let (tx, rx) = a.store.sessions_page("s", filter.clone()).await.unwrap();
                    let (ty, ry) = b.store.sessions_page("s", filter.clone()).await.unwrap();
                    assert_eq!(tx, ty, "{ctx}: {filter:?}");
                    let rx: Vec<_> = rx.into_iter().map(norm).collect();
                    let ry: Vec<_> = ry.into_iter().map(norm).collect();
                    assert_eq!(rx, ry, "{ctx}: {filter:?}");
                }
            }
        }
        // The same data in the end: each side's copy check against the other.
        let r = copy_store(&a.store, &b.store).await.unwrap();
        assert_eq!(r.studies.values().map(|s| s.copied).sum::<u64>(), 0, "seed {seed}: nothing missing on PostgreSQL");
        assert!(r.studies.values().map(|s| s.lines).sum::<u64>() > 20, "seed {seed}: the sequence stored lines");
        let r = copy_store(&b.store, &a.store).await.unwrap();
        assert_eq!(r.studies.values().map(|s| s.copied).sum::<u64>(), 0, "seed {seed}: nothing missing on SQLite");
        assert_eq!(a.store.stage_times("s").await.unwrap(), b.store.stage_times("s").await.unwrap(), "seed {seed}");
    }
}

pub fn new_room(seats: &[Option<&str>], tie: u64) -> NewRoom {
    let key = study::ids::random_hex(16);
    NewRoom {
        room: key.clone(),
        study: "s".into(),
        conditions: vec![Condition::LeastLimiting, Condition::NoAdvice],
        forced: None,
        tie_break: tie,
        seed: (1u64 << 60) + tie,
        seats: seats
            .iter()
            .enumerate()
            .map(|(i, s)| SeatRow {
                seat: i as u32,
                session: s.map(str::to_string),
                participant_id: s.map_or_else(|| format!("sim-{i}"), |k| format!("pid-{k}")),
            })
            .collect(),
        pilot: false,
        now_ms: 3_000,
        tables_hash: format!("fnv1a64:{tie:016x}"),
    }
}

async fn rooms_are_balanced_over_rooms_and_a_seat_is_taken_once(f: Fresh) {
    // 20 participants, 10 rooms created at once: 5 per condition.
    let mut keys = Vec::new();
    for i in 0..20u64 {
        keys.push(created(&f.store, new_session(&format!("q{i}"), i)).await.session);
    }
    let mut tasks = Vec::new();
    for (i, pair) in keys.chunks(2).enumerate() {
        let (store, a, b) = (f.store.clone(), pair[0].clone(), pair[1].clone());
        tasks.push(tokio::spawn(async move {
            store.create_room(new_room(&[Some(&a), Some(&b)], i as u64 * 7919)).await.unwrap()
        }));
    }
    let mut per = std::collections::BTreeMap::new();
    for t in tasks {
        let RoomCreated::New(r) = t.await.unwrap() else { panic!("a new room") };
        *per.entry(r.condition.name()).or_insert(0) += 1;
        // Each seat's session now has the room's condition.
        for s in &r.seats {
            let row = f.store.session(s.session.as_deref().unwrap()).await.unwrap().unwrap();
            assert_eq!(row.condition, r.condition);
        }
        assert_eq!(r.status(), "waiting");
        // The room keeps the scenario version it was made with.
        let stored = f.store.room(&r.room).await.unwrap().unwrap();
        assert_eq!(stored.tables_hash, Some(format!("fnv1a64:{:016x}", r.seed - (1u64 << 60))));
    }
    assert_eq!(per.values().copied().collect::<Vec<_>>(), vec![5, 5], "{per:?}");
    // A seated participant cannot be seated again, nor an unknown session; nothing is written then.
    let again = f.store.create_room(new_room(&[Some(&keys[0]), None], 1)).await.unwrap();
    assert_eq!(again, RoomCreated::Refused(keys[0].clone()));
    let unknown = "0".repeat(32);
    assert_eq!(f.store.create_room(new_room(&[Some(&unknown), None], 1)).await.unwrap(), RoomCreated::Refused(unknown));
    assert_eq!(f.store.rooms("s", false).await.unwrap().len(), 10);
    // A simulated seat has no session.
    let lone = created(&f.store, new_session("lone", 99)).await.session;
    let RoomCreated::New(r) = f.store.create_room(new_room(&[Some(&lone), None], 3)).await.unwrap() else { panic!() };
    assert_eq!(r.simulated(), 1);
    assert_eq!(f.store.room_of(&lone).await.unwrap().unwrap(), r);
    assert_eq!(f.store.room(&r.room).await.unwrap().unwrap(), r);
}

async fn room_rounds_append_only_where_the_room_is_and_update_each_seat(f: Fresh) {
    let a = created(&f.store, new_session("ra", 1)).await.session;
    let b = created(&f.store, new_session("rb", 2)).await.session;
    let RoomCreated::New(r) = f.store.create_room(new_room(&[Some(&a), Some(&b)], 0)).await.unwrap() else { panic!() };
    let seats = |steps: u32, ended: bool| {
        vec![
            (
                a.clone(),
                Progress { steps, human_burgers: 1, duration_ms: ended.then_some(10.0), ..Progress::default() },
            ),
            (
                b.clone(),
                Progress { steps, human_burgers: 2, duration_ms: ended.then_some(10.0), ..Progress::default() },
            ),
        ]
    };
    let app = |from: u32, lines: Vec<String>, ended: bool| RoomAppend {
        rid: r.id,
        from,
        seats: seats(from + lines.len() as u32 - 1, ended),
        lines,
        ended,
        now_ms: 5_000 + from as i64,
        runner: None,
    };
    assert_eq!(f.store.append_room(app(0, lines(0, 1, "h"), false)).await.unwrap(), Appended::Stored);
    assert_eq!(f.store.room(&r.room).await.unwrap().unwrap().status(), "playing");
    // Two writers at one line: exactly one is stored.
    let (x, y) = tokio::join!(
        f.store.append_room(app(1, lines(1, 1, "x"), false)),
        f.store.append_room(app(1, lines(1, 1, "y"), false))
    );
    let mut got = [x.unwrap(), y.unwrap()];
    got.sort_by_key(|g| matches!(g, Appended::Stored));
    assert_eq!(got, [Appended::Moved { stored: 2 }, Appended::Stored]);
    assert_eq!(f.store.append_room(app(5, lines(5, 1, "gap"), false)).await.unwrap(), Appended::Moved { stored: 2 });
    assert_eq!(f.store.append_room(app(2, lines(2, 3, "r"), true)).await.unwrap(), Appended::Stored);
    let row = f.store.room(&r.room).await.unwrap().unwrap();
    assert_eq!((row.stored, row.status()), (5, "finished"));
    let held = f.store.room_lines(r.id).await.unwrap();
    assert_eq!(held.len(), 5);
    assert_eq!(held[2..], lines(2, 3, "r")[..]);
    // Each seat's session holds its results, ended (so it may answer and finish).
    for (key, burgers) in [(&a, 1), (&b, 2)] {
        let s = f.store.session(key).await.unwrap().unwrap();
        assert!(s.ended);
        assert_eq!((s.progress.steps, s.progress.human_burgers), (4, burgers));
        assert_eq!(s.status(0), "questionnaire");
    }
    let snap = f.store.snapshot(move |db| Ok((db.rooms("s")?, db.room_lines(r.id)?))).await.unwrap();
    assert_eq!(snap.0, vec![row]);
    assert_eq!(snap.1, held);
    // A copy holds the room whole: its row, seats and every line.
    let dir = tempfile::tempdir().unwrap();
    let to = Store::open(&Database::Sqlite(dir.path().join("copy.sqlite")), Durability::Full).await.unwrap();
    let report = copy_store(&f.store, &to).await.unwrap();
    assert_eq!((report.studies["s"].rooms, report.studies["s"].rooms_copied), (1, 1));
    let copied = to.room(&r.room).await.unwrap().unwrap();
    assert_eq!(to.room_lines(copied.id).await.unwrap(), held);
    assert_eq!(copied.seats, snap.0[0].seats);
}

async fn a_withdrawn_room_participant_leaves_a_nameless_seat_and_pilot_rooms_go(f: Fresh) {
    let a = created(&f.store, new_session("wa", 1)).await.session;
    let b = created(&f.store, new_session("wb", 2)).await.session;
    let RoomCreated::New(r) = f.store.create_room(new_room(&[Some(&a), Some(&b)], 0)).await.unwrap() else { panic!() };
    assert!(f.store.delete(&a).await.unwrap().is_some());
    let after = f.store.room(&r.room).await.unwrap().unwrap();
    assert_eq!(after.seats[0].session, None);
    assert_eq!(after.seats[0].participant_id, "withdrawn");
    assert_eq!(after.seats[1], r.seats[1], "the partner keeps its seat");
    assert_eq!(f.store.room_of(&a).await.unwrap(), None);
    // Pilot rooms are removed with the pilot sessions, their logs with them.
    let mut p = new_session("pilot-1", 3);
    p.pilot = true;
    let p = created(&f.store, p).await.session;
    let mut room = new_room(&[Some(&p), None], 1);
    room.pilot = true;
    let RoomCreated::New(pr) = f.store.create_room(room).await.unwrap() else { panic!() };
    let app = RoomAppend {
        rid: pr.id,
        from: 0,
        lines: lines(0, 2, "p"),
        ended: false,
        seats: vec![],
        now_ms: 9,
        runner: None,
    };
    assert_eq!(f.store.append_room(app).await.unwrap(), Appended::Stored);
    assert_eq!(f.store.delete_pilot("s").await.unwrap(), vec![p]);
    assert_eq!(f.store.room(&pr.room).await.unwrap(), None);
    assert!(f.store.room_lines(pr.id).await.unwrap().is_empty());
    assert_eq!(f.store.rooms("s", false).await.unwrap().len(), 1);
}
