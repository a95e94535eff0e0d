//! The ends of a session other than finishing, and the comprehension check:
//! a check before the game (the game's lines refused until it is passed,
//! tries counted, a failed check ending at its own code), a declined
//! consent stored and exported, the time limit, the funnel's outcomes and
//! the exports' status.

use kitchen::BotKind;
use serde_json::{Value, json};
use study::comprehension::CheckQuestion;

use crate::support::*;

/// The paper's questionnaire with a comprehension check: the generated
/// questions and one of the lab's own for the least-limiting condition.
fn check_questionnaire() -> String {
    format!(
        "{}\n[comprehension]\ntries = 2\n\n[[comprehension.questions]]\nid = \"goal\"\n\
         prompt = \"What is your goal?\"\noptions = [\"Make burgers with the robot\", \"Race the robot\"]\n\
         answer = \"Make burgers with the robot\"\nexplanation = \"You and the robot make burgers together.\"\n\
         conditions = [\"least-limiting\"]\n",
        study::questionnaire::PAPER_TOML
    )
}

/// A server whose study has the check, on SQLite or on `db`. (The file is
/// named by its absolute path, which a study file may do.)
async fn check_server(extra: &str, db: Option<store::Database>, files: &tempfile::TempDir) -> TestServer {
    let file = files.path().join("check.toml");
    std::fs::write(&file, check_questionnaire()).unwrap();
    let study = study_toml(&format!("questionnaire = \"{}\"\n{extra}", file.display()));
    match db {
        None => TestServer::start(&study).await,
        Some(db) => TestServer::start_on(&study, db).await,
    }
}

fn questions(srv: &TestServer, a: &Assigned) -> Vec<CheckQuestion> {
    let check = srv.state.study.questionnaire.comprehension.as_ref().expect("a check");
    check.questions_for(a.condition, srv.kitchen.layout(), study::language::english())
}

/// Every question answered right (`right`) or wrong.
fn answers_of(qs: &[CheckQuestion], right: bool) -> Value {
    let m: serde_json::Map<String, Value> = qs
        .iter()
        .map(|q| (q.id.clone(), json!(if right { q.answer } else { (q.answer + 1) % q.options.len() })))
        .collect();
    Value::Object(m)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_comprehension_check_comes_before_the_game_and_a_failed_one_ends_at_its_own_code() {
    check_case(None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn the_comprehension_check_on_postgres() {
    check_case(Some(crate::store::postgres_database().await)).await;
}

async fn check_case(db: Option<store::Database>) {
    let files = tempfile::tempdir().unwrap();
    let srv = check_server("[outcomes.failed-check]\ncode = \"FAILCHK\"\n", db, &files).await;
    let mut c = srv.client();
    let study = c.get("/api/study").await.unwrap().json();
    assert_eq!(study["check"], true);

    // A: wrong once, then right; plays and finishes.
    let (_, a) = create(&mut c, "check-a").await;
    let a = a.unwrap();
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    assert_eq!(info["check"], json!({ "passed": false, "tries": 2, "tries_left": 2 }));
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 200);
    let ls = lines(&log);
    let r = post_lines(&mut c, &a.session, 0, &ls).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("check_required")), "no game before the check");

    let page = c.get(&format!("/api/sessions/{}/check", a.session)).await.unwrap().json();
    let html = page["html"].as_str().unwrap();
    let qs = questions(&srv, &a);
    assert_eq!(qs[0].id, "rule-collide", "the rule first: {qs:?}");
    for q in &qs {
        assert!(html.contains(&format!("data-check=\"{}\"", q.id)), "{} in {html}", q.id);
        for i in 0..q.options.len() {
            assert!(html.contains(&format!("value=\"{i}\"")), "{html}");
        }
    }
    if !qs.iter().all(|q| q.picture.is_empty()) {
        assert!(html.contains("<svg class=\"glyphs\""), "the condition's pictures: {html}");
    }
    // The same page for the same session (options in its own order).
    let again = c.get(&format!("/api/sessions/{}/check", a.session)).await.unwrap().json();
    assert_eq!(again["html"], page["html"]);

    let path = format!("/api/sessions/{}/check", a.session);
    let mut bad = answers_of(&qs, true);
    bad[&qs[0].id] = json!(99);
    let r = c.post(&path, &json!({ "answers": bad })).await.unwrap();
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some(qs[0].id.as_str())),
        "a bad answer names its question"
    );
    let wrong = c.post(&path, &json!({ "answers": answers_of(&qs, false) })).await.unwrap().json();
    assert_eq!(wrong["passed"], false);
    assert_eq!(wrong["tries_left"], 1);
    assert_eq!(wrong["wrong"].as_array().unwrap().len(), qs.len());
    assert!(wrong.get("ending").is_none(), "a try is left");
    let right = c.post(&path, &json!({ "answers": answers_of(&qs, true) })).await.unwrap().json();
    assert_eq!(right["passed"], true);
    let done = complete(&mut c, &a, &ls, 100).await;
    assert_eq!(done.status, 200, "{}", String::from_utf8_lossy(&done.body));

    // B: wrong twice: the session ends as failed-check with its code.
    let (_, b) = create(&mut c, "check-b").await;
    let b = b.unwrap();
    let qb = questions(&srv, &b);
    let path = format!("/api/sessions/{}/check", b.session);
    let first = c.post(&path, &json!({ "answers": answers_of(&qb, false) })).await.unwrap().json();
    assert_eq!(first["tries_left"], 1);
    let last = c.post(&path, &json!({ "answers": answers_of(&qb, false) })).await.unwrap().json();
    assert_eq!(last["passed"], false);
    assert_eq!(last["ending"]["outcome"], "failed-check");
    assert_eq!(last["ending"]["completion_code"], "FAILCHK");
    let log = play(&srv.kitchen, &b, BotKind::Compliance(0.9), 50);
    let r = post_lines(&mut c, &b.session, 0, &lines(&log)).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("session_ended")));
    assert_eq!(r.json()["ending"]["outcome"], "failed-check");
    let r = c.post(&path, &json!({ "answers": answers_of(&qb, true) })).await.unwrap();
    assert_eq!(r.status, 409, "no try after the last");
    // Coming back (a reload, the same participant id) shows the ending again.
    let (r, _) = create(&mut c, "check-b").await;
    assert_eq!(r.json()["ending"]["completion_code"], "FAILCHK");

    // The exports and the funnel.
    let mut res = srv.researcher();
    let csv = res.get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&csv.body);
    let row_of = |pid: &str| rows.iter().find(|r| r[col(&header, "participant_id")] == pid).unwrap().clone();
    let (ra, rb) = (row_of("check-a"), row_of("check-b"));
    assert_eq!(header[header.len() - 3..], ["check_tries", "check_passed", "check_first_right"]);
    assert_eq!(
        [&ra[col(&header, "status")], &ra[col(&header, "check_tries")], &ra[col(&header, "check_passed")]],
        ["finished", "2", "True"]
    );
    assert_eq!(ra[col(&header, "check_first_right")], "0");
    assert_eq!(
        [&rb[col(&header, "status")], &rb[col(&header, "check_tries")], &rb[col(&header, "check_passed")]],
        ["failed-check", "2", "False"]
    );
    let funnel = res.get("/api/researcher/funnel").await.unwrap().json();
    assert_eq!(funnel["all"]["outcomes"]["finished"], 1);
    assert_eq!(funnel["all"]["outcomes"]["failed-check"], 1);
    assert_eq!(funnel["all"]["check"], json!({ "passed": 1, "failed": 1 }));
    let listed = res.get("/api/researcher/sessions?status=failed-check").await.unwrap().json();
    assert_eq!(listed["total"], 1, "{listed}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_declined_consent_is_stored_with_its_code_counted_and_exported() {
    decline_case(None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn a_declined_consent_on_postgres() {
    decline_case(Some(crate::store::postgres_database().await)).await;
}

async fn decline_case(db: Option<store::Database>) {
    let study = study_toml("[outcomes.declined]\ncode = \"NOCONSENT\"\nurl = \"https://example.org/done?cc={code}\"\n");
    let srv = match db {
        None => TestServer::start(&study).await,
        Some(db) => TestServer::start_on(&study, db).await,
    };
    let mut c = srv.client();
    let r = c.post("/api/declines", &json!({ "participant_id": "d-1", "study_id": "S" })).await.unwrap();
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let ending = &r.json()["ending"];
    assert_eq!(ending["outcome"], "declined");
    assert_eq!(ending["completion_code"], "NOCONSENT");
    assert_eq!(ending["redirect"], "https://example.org/done?cc=NOCONSENT");
    let r = c.post("/api/declines", &json!({ "participant_id": "" })).await.unwrap();
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("participant_id")));
    // A pilot link's decline is marked, and kept out of the funnel.
    let cond = srv.state.study.conditions[0].name();
    let body = json!({ "participant_id": "pilot-1", "condition": cond, "pilot": srv.pilot_token });
    assert_eq!(c.post("/api/declines", &body).await.unwrap().status, 201);
    let bad = json!({ "participant_id": "pilot-2", "condition": cond, "pilot": "forged" });
    assert_eq!(c.post("/api/declines", &bad).await.unwrap().status, 403);

    let mut res = srv.researcher();
    let csv = res.get("/api/export/declines.csv").await.unwrap();
    assert_eq!(csv.status, 200);
    let (header, rows) = csv_rows(&csv.body);
    assert_eq!(header, server::export::DECLINE_COLUMNS);
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0][..3], ["d-1", "S", ""]);
    assert_eq!([&rows[0][4], &rows[0][5], &rows[1][5]], ["NOCONSENT", "False", "True"]);
    assert!(rows[0][3].ends_with('Z'), "an ISO time: {}", rows[0][3]);
    let funnel = res.get("/api/researcher/funnel").await.unwrap().json();
    assert_eq!(funnel["all"]["outcomes"]["declined"], 1, "the pilot's is not counted");
    assert_eq!(srv.client().get("/api/export/declines.csv").await.unwrap().status, 401);
    // No session was made: the participant may still take part.
    let (r, a) = create(&mut c, "d-1").await;
    assert_eq!(r.status, 201);
    assert!(a.is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_past_the_time_limit_ends_timed_out_at_its_own_code() {
    time_limit_case(None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn the_time_limit_on_postgres() {
    time_limit_case(Some(crate::store::postgres_database().await)).await;
}

async fn time_limit_case(db: Option<store::Database>) {
    let study = study_toml("time_limit_s = 600\n[outcomes.timed-out]\ncode = \"LATE\"\n");
    let srv = match db {
        None => TestServer::start(&study).await,
        Some(db) => TestServer::start_on(&study, db).await,
    };
    let mut c = srv.client();
    let (_, a) = create(&mut c, "on-time").await;
    let a = a.unwrap();
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    let left = info["time_left_ms"].as_i64().unwrap();
    assert!((590_000..=600_000).contains(&left), "{left}");
    assert!(info["ending"].is_null());
    // A session made 11 minutes ago (copied in, as `adviser migrate` would).
    let mut row = srv.state.store.session(&a.session).await.unwrap().unwrap();
    row.session = study::ids::random_hex(16);
    row.participant_id = "late".into();
    row.created_ms -= 660_000;
    assert!(srv.state.store.import(row.clone(), Vec::new()).await.unwrap());
    let late = Assigned { session: row.session.clone(), pid: "late".into(), ..a.clone() };
    let log = play(&srv.kitchen, &late, BotKind::Compliance(0.9), 20);
    let r = post_lines(&mut c, &late.session, 0, &lines(&log)).await;
    assert_eq!(
        (r.status, r.json()["code"].as_str()),
        (409, Some("session_ended")),
        "{}",
        String::from_utf8_lossy(&r.body)
    );
    assert_eq!(r.json()["ending"]["outcome"], "timed-out");
    assert_eq!(r.json()["ending"]["completion_code"], "LATE");
    let info = c.get(&format!("/api/sessions/{}", late.session)).await.unwrap().json();
    assert_eq!(info["ending"]["outcome"], "timed-out");
    assert_eq!(info["time_left_ms"], 0);
    // The one on time plays on.
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 20);
    assert_eq!(post_lines(&mut c, &a.session, 0, &lines(&log)).await.status, 200);
    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&csv.body);
    let status: Vec<(&str, &str)> =
        rows.iter().map(|r| (r[col(&header, "participant_id")].as_str(), r[col(&header, "status")].as_str())).collect();
    assert!(status.contains(&("late", "timed-out")) && status.contains(&("on-time", "questionnaire")), "{status:?}");
    assert!(!header.contains(&"check_tries".to_string()), "no check: no check columns");
}
