//! The sound condition's sound check through the study server: the tones
//! of each try, the game's lines and the room socket refused until a try is
//! right, tries counted, the last wrong try ending the session as
//! `cannot-take-part` at its own code, the exports' columns, the funnel,
//! the status filter; a study that turns it off; both backends.

use kitchen::{BotKind, Condition};
use loadgen::http::{Client, Reply};
use serde_json::{Value, json};

use crate::support::*;

fn sound_study(extra: &str) -> String {
    study_toml(extra).replace(
        "conditions = [\"least-limiting\", \"next-move\", \"no-advice\"]",
        "conditions = [\"sound\", \"least-limiting\"]",
    )
}

/// The next `sound` session (the others are played through, as a study
/// would): assigned in balance, so at most two creates.
async fn sound_session(c: &mut Client, srv: &TestServer, pid: &str) -> Assigned {
    for k in 0..3 {
        let (_, a) = create(c, &format!("{pid}-{k}")).await;
        let a = a.unwrap();
        if a.condition == Condition::Sound {
            return a;
        }
        let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 40);
        assert_eq!(complete(c, &a, &lines(&log), 40).await.status, 200);
    }
    panic!("no sound session in three");
}

async fn get_check(c: &mut Client, a: &Assigned) -> Value {
    let r = c.get(&format!("/api/sessions/{}/sound-check", a.session)).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    r.json()
}

async fn post_try(c: &mut Client, a: &Assigned, answer: u32, audio: &str) -> Reply {
    c.post(&format!("/api/sessions/{}/sound-check", a.session), &json!({ "answer": answer, "audio": audio }))
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sound_check_comes_before_the_game_and_an_unheard_one_ends_at_its_own_code() {
    sound_case(None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn the_sound_check_on_postgres() {
    sound_case(Some(crate::store::postgres_database().await)).await;
}

async fn sound_case(db: Option<store::Database>) {
    let study = sound_study("sound_check_tries = 2\n[outcomes.cannot-take-part]\ncode = \"NOSOUND\"\n");
    let srv = match db {
        None => TestServer::start(&study).await,
        Some(db) => TestServer::start_on(&study, db).await,
    };
    let mut c = srv.client();

    // A: wrong once, then right; plays and finishes.
    let a = sound_session(&mut c, &srv, "snd-a").await;
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    let sc = &info["sound_check"];
    assert_eq!(
        (sc["heard"].as_bool(), sc["tries"].as_u64(), sc["tries_left"].as_u64()),
        (Some(false), Some(2), Some(2))
    );
    let tones = sc["tones"].as_u64().unwrap() as u32;
    assert!((1..=3).contains(&tones));
    assert_eq!(sc["tones"], get_check(&mut c, &a).await["tones"], "the same tones until a try is made");
    assert_eq!(sc["tone_hz"], json!(kitchen::signals::CHECK_TONE.0));
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 120);
    let ls = lines(&log);
    let r = post_lines(&mut c, &a.session, 0, &ls).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("sound_check_required")), "no game before it");
    // Bad tries are refused, naming the field, and use no try.
    let r = post_try(&mut c, &a, 4, "running").await;
    assert_eq!(
        (r.status, r.json()["code"].as_str(), r.json()["field"].as_str()),
        (422, Some("invalid_answer"), Some("answer"))
    );
    let r = post_try(&mut c, &a, 1, &"x".repeat(201)).await;
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("audio")));
    let r = c.post(&format!("/api/sessions/{}/sound-check", a.session), &json!({ "answer": 1 })).await.unwrap();
    assert_eq!(r.status, 422, "the audio state is required");
    let wrong = post_try(&mut c, &a, tones % 3 + 1, "running").await.json();
    assert_eq!((wrong["heard"].as_bool(), wrong["tries_left"].as_u64()), (Some(false), Some(1)));
    assert!(wrong.get("ending").is_none(), "a try is left");
    let next = wrong["tones"].as_u64().unwrap() as u32;
    assert_ne!(next, tones, "other tones at the next try");
    let right = post_try(&mut c, &a, next, "running").await.json();
    assert_eq!(right["heard"], true);
    // Heard: a further try changes nothing.
    assert_eq!(post_try(&mut c, &a, 0, "running").await.json()["heard"], true);
    let done = complete(&mut c, &a, &ls, 60).await;
    assert_eq!(done.status, 200, "{}", String::from_utf8_lossy(&done.body));

    // B: nothing heard twice: the session ends as cannot-take-part with its code.
    let b = sound_session(&mut c, &srv, "snd-b").await;
    let first = post_try(&mut c, &b, 0, "suspended").await.json();
    assert_eq!(first["tries_left"], 1);
    let last = post_try(&mut c, &b, 0, "this browser has no Web Audio").await.json();
    assert_eq!(last["heard"], false);
    assert_eq!(last["ending"]["outcome"], "cannot-take-part");
    assert_eq!(last["ending"]["completion_code"], "NOSOUND");
    assert!(last["ending"]["message"].as_str().unwrap().contains("needs sound"), "{last}");
    let log = play(&srv.kitchen, &b, BotKind::Compliance(0.9), 20);
    let r = post_lines(&mut c, &b.session, 0, &lines(&log)).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("session_ended")));
    assert_eq!(r.json()["ending"]["outcome"], "cannot-take-part");
    assert_eq!(post_try(&mut c, &b, 1, "running").await.status, 409, "no try after the last");
    // Coming back (a reload, the same participant id) shows the ending again.
    let (r, _) = create(&mut c, &b.pid).await;
    assert_eq!(r.json()["ending"]["completion_code"], "NOSOUND");

    // Another condition has no sound check: 404, and its session shows none.
    let mut other = None;
    for k in 0..3 {
        let (_, o) = create(&mut c, &format!("snd-other{k}")).await;
        other = o.filter(|o| o.condition == Condition::LeastLimiting);
        if other.is_some() {
            break;
        }
    }
    let other = other.expect("a least-limiting session in three");
    let r = c.get(&format!("/api/sessions/{}/sound-check", other.session)).await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("not_found")));
    let info = c.get(&format!("/api/sessions/{}", other.session)).await.unwrap().json();
    assert!(info["sound_check"].is_null(), "{info}");

    // The exports, the funnel and the status filter.
    let mut res = srv.researcher();
    let csv = res.get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&csv.body);
    assert_eq!(header[header.len() - 3..], ["sound_tries", "sound_heard", "sound_audio"]);
    let row_of = |pid: &str| rows.iter().find(|r| r[col(&header, "participant_id")] == pid).unwrap().clone();
    let cells =
        |r: &Vec<String>| ["status", "sound_tries", "sound_heard", "sound_audio"].map(|k| r[col(&header, k)].clone());
    assert_eq!(cells(&row_of(&a.pid)), ["finished", "2", "True", "running"]);
    assert_eq!(cells(&row_of(&b.pid)), ["cannot-take-part", "2", "False", "this browser has no Web Audio"]);
    assert_eq!(cells(&row_of(&other.pid)), ["consented", "0", "", ""]);
    // `adviser analyze` leaves the unheard session out.
    let data = analysis::read_csv(&csv.body[..], &analysis::Options::default()).unwrap();
    assert!(
        data.excluded.iter().any(|(pid, why)| pid == &b.pid && why == "status cannot-take-part"),
        "{:?}",
        data.excluded
    );
    let funnel = res.get("/api/researcher/funnel").await.unwrap().json();
    assert_eq!(funnel["all"]["outcomes"]["cannot-take-part"], 1);
    assert_eq!(funnel["conditions"]["sound"]["outcomes"]["cannot-take-part"], 1);
    let listed = res.get("/api/researcher/sessions?status=cannot-take-part").await.unwrap().json();
    assert_eq!(listed["total"], 1, "{listed}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_that_turns_the_sound_check_off_plays_sound_sessions_at_once() {
    let srv = TestServer::start(&sound_study("sound_check_tries = 0\n")).await;
    let mut c = srv.client();
    let a = sound_session(&mut c, &srv, "off").await;
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    assert!(info["sound_check"].is_null(), "{info}");
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 40);
    assert_eq!(complete(&mut c, &a, &lines(&log), 40).await.status, 200);
    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (header, _) = csv_rows(&csv.body);
    assert!(!header.iter().any(|h| h.starts_with("sound_")), "no sound columns without a check: {header:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_room_seat_waits_for_its_sound_check_before_the_socket_opens() {
    let study = crate::rooms::duo_study("").replace("[\"least-limiting\", \"no-advice\"]", "[\"sound\"]");
    let srv = TestServer::start(&study).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "room-snd").await;
    let a = a.unwrap();
    assert_eq!(a.condition, Condition::Sound);
    // The upgrade is refused (409 sound_check_required), so the socket does not open.
    assert!(loadgen::socket::RoomClient::connect(srv.addr, &a.session).await.is_err(), "no seat before the check");
    hear_sound_check(&mut c, &a).await;
    assert!(loadgen::socket::RoomClient::connect(srv.addr, &a.session).await.is_ok(), "the lobby after it");
}
