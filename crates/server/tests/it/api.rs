//! Sessions, assignment, resuming, finishing, withdrawal and restarts.

use kitchen::{BotKind, Condition};
use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn assignment_is_balanced_and_a_reload_resumes_the_same_session() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let mut per = std::collections::BTreeMap::new();
    let mut first = None;
    for i in 0..9 {
        let (r, a) = create(&mut c, &format!("p{i}")).await;
        assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
        let a = a.unwrap();
        assert!(a.seed < 1 << 53, "seeds are exact in JavaScript");
        assert_eq!(a.session.len(), 32);
        *per.entry(a.condition.name()).or_insert(0) += 1;
        first.get_or_insert(a);
    }
    assert_eq!(per.values().copied().collect::<Vec<_>>(), [3, 3, 3], "{per:?}");
    // The same participant again: the same session back, not a new assignment.
    let a = first.unwrap();
    let (r, again) = create(&mut c, "p0").await;
    assert_eq!(r.status, 200);
    assert_eq!(r.json()["resumed"], true);
    let again = again.unwrap();
    assert_eq!((again.session.as_str(), again.seed, again.condition), (a.session.as_str(), a.seed, a.condition));
    // Finish it; a third visit is refused.
    let log = play(&srv.kitchen, &a, BotKind::Compliant, 40);
    let r = complete(&mut c, &a, &lines(&log), 10).await;
    assert_eq!(r.status, 200);
    let code = r.json()["completion_code"].as_str().unwrap().to_string();
    assert_eq!(code.len(), 10);
    // Finishing twice gives the same code.
    let r2 = c.post(&format!("/api/sessions/{}/finish", a.session), &json!({})).await.unwrap();
    assert_eq!(r2.json()["completion_code"], code.as_str());
    let (r, _) = create(&mut c, "p0").await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("already_participated")));
    let s = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    assert_eq!((s["finished"].as_bool(), s["stored"].as_u64()), (Some(true), Some(lines(&log).len() as u64)));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forced_conditions_caps_and_redirects() {
    let srv = TestServer::start(&study_toml(
        "max_participants = 2\ncompletion_url = \"https://example.invalid/done?cc={code}\"\ncompletion_code = \"AB&C1\"\n\
         allow_condition_override = true",
    ))
    .await;
    let mut c = srv.client();
    let r = c.post("/api/sessions", &json!({ "participant_id": "a", "condition": "next-move" })).await.unwrap();
    assert_eq!((r.status, r.json()["condition"].as_str()), (201, Some("next-move")));
    let r = c.post("/api/sessions", &json!({ "participant_id": "b", "condition": "sideways" })).await.unwrap();
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("condition")));
    let (r, b) = create(&mut c, "b").await;
    assert_eq!(r.status, 201);
    let (r, _) = create(&mut c, "c").await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("study_full")));
    // A finished participant still counts; the fixed code goes into the redirect, URL-encoded.
    let b = b.unwrap();
    let log = play(&srv.kitchen, &b, BotKind::Compliant, 20);
    let r = complete(&mut c, &b, &lines(&log), 7).await;
    let v = r.json();
    assert_eq!(v["completion_code"], "AB&C1");
    assert_eq!(v["redirect"], "https://example.invalid/done?cc=AB%26C1");
}

/// Regression: `allow_condition_override` defaulted to on, so any
/// participant could pick their condition by editing the URL.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unsigned_condition_is_ignored_unless_the_study_allows_it() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    // With balance over three conditions, 30 participants asking for next-move
    // get ten of each: the request decides nothing.
    let mut got = std::collections::BTreeMap::new();
    for i in 0..30 {
        let r = c.post("/api/sessions", &json!({ "participant_id": format!("p{i}"), "condition": "next-move" })).await;
        let v = r.unwrap().json();
        assert_eq!(v["pilot"], false);
        *got.entry(v["condition"].as_str().unwrap().to_string()).or_insert(0) += 1;
    }
    assert_eq!(got.values().copied().collect::<Vec<u32>>(), [10, 10, 10], "{got:?}");
    // Even a condition that is no condition is ignored, not an error.
    let r = c.post("/api/sessions", &json!({ "participant_id": "q", "condition": "sideways" })).await.unwrap();
    assert_eq!(r.status, 201);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pilot_sessions_are_signed_marked_and_kept_out_of_balance_and_the_cap() {
    let srv = TestServer::start(&study_toml("max_participants = 1")).await;
    let key = std::fs::read_to_string(srv.dir.path().join("data/pilot-secret")).unwrap();
    let key = server::pilot::PilotKey::from_hex(&key).unwrap();
    let mut c = srv.client();
    let token = key.token("test-study", Condition::NextMove);
    // Three pilot sessions of next-move: none counts, so balance and the cap are untouched.
    for i in 0..3 {
        let body = json!({ "participant_id": format!("pilot{i}"), "condition": "next-move", "pilot": token });
        let r = c.post("/api/sessions", &body).await.unwrap();
        assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
        assert_eq!((r.json()["condition"].as_str(), r.json()["pilot"].as_bool()), (Some("next-move"), Some(true)));
    }
    let (r, a) = create(&mut c, "real").await;
    assert_eq!(r.status, 201, "the cap of 1 counts no pilot session");
    assert_eq!(r.json()["pilot"], false);
    let (r, _) = create(&mut c, "real2").await;
    assert_eq!(r.json()["code"], "study_full");
    // A token opens only its own condition; a changed one nothing.
    // (The changed token differs in its first digit: replacing chosen
    // digits left a token without them unchanged, about one run in 70.)
    let changed = format!("{}{}", if token.starts_with('0') { '1' } else { '0' }, &token[1..]);
    for (cond, tok) in [("least-limiting", token.clone()), ("next-move", changed)] {
        let body = json!({ "participant_id": "x", "condition": cond, "pilot": tok });
        let r = c.post("/api/sessions", &body).await.unwrap();
        assert_eq!((r.status, r.json()["code"].as_str()), (403, Some("pilot_link_invalid")));
    }
    let r = c.post("/api/sessions", &json!({ "participant_id": "x", "pilot": token })).await.unwrap();
    assert_eq!(r.status, 422);
    // Marked in the exports and the overview; removed in one action.
    let mut res = srv.researcher();
    let csv = res.get("/api/export/sessions.csv").await.unwrap();
    let (cols, rows) = csv_rows(&csv.body);
    let pilot = cols.iter().position(|c| c == "pilot").unwrap();
    let marks: Vec<&str> = rows.iter().map(|r| r[pilot].as_str()).collect();
    assert_eq!(marks.iter().filter(|m| **m == "True").count(), 3);
    assert_eq!(marks.iter().filter(|m| **m == "False").count(), 1);
    let page = res.get("/api/researcher/sessions?pilot=true").await.unwrap().json();
    assert_eq!(page["total"], 3);
    assert!(page["sessions"].as_array().unwrap().iter().all(|s| s["pilot"] == true));
    let html = String::from_utf8_lossy(&res.get("/api/researcher/overview").await.unwrap().body).to_string();
    assert!(html.contains("<span id=\"pilot-count\">3</span>"), "{html}");
    assert_eq!(c.request("DELETE", "/api/pilot-sessions", None).await.unwrap().status, 401);
    let r = res.request("DELETE", "/api/pilot-sessions", None).await.unwrap();
    assert_eq!((r.status, r.json()["deleted"].as_u64()), (200, Some(3)));
    let (_, rows) = csv_rows(&res.get("/api/export/sessions.csv").await.unwrap().body);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][0], "real");
    let a = a.unwrap();
    assert_eq!(stored(&mut c, &a.session).await, 0, "the real session is untouched");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_that_never_steps_stops_counting_after_a_while() {
    let srv = TestServer::start(&study_toml("max_participants = 1\nunstarted_expire_s = 1")).await;
    let mut c = srv.client();
    let (r, _) = create(&mut c, "idle").await;
    assert_eq!(r.status, 201);
    let (r, _) = create(&mut c, "second").await;
    assert_eq!(r.json()["code"], "study_full", "a fresh session counts");
    tokio::time::sleep(std::time::Duration::from_millis(1100)).await;
    let (r, b) = create(&mut c, "second").await;
    assert_eq!(r.status, 201, "an idle session that never stepped no longer counts");
    // One that plays counts however long ago it started.
    let b = b.unwrap();
    let all = lines(&play(&srv.kitchen, &b, BotKind::Compliant, 3));
    assert_eq!(post_lines(&mut c, &b.session, 0, &all[..3]).await.status, 200);
    tokio::time::sleep(std::time::Duration::from_millis(1100)).await;
    let (r, _) = create(&mut c, "third").await;
    assert_eq!(r.json()["code"], "study_full");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finishing_needs_the_whole_log_and_the_questionnaire() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "x").await;
    let a = a.unwrap();
    let finish = format!("/api/sessions/{}/finish", a.session);
    let r = c.post(&finish, &json!({})).await.unwrap();
    assert_eq!(r.status, 409);
    assert_eq!(r.json()["missing"], json!(["log", "questionnaire"]));
    let all = lines(&play(&srv.kitchen, &a, BotKind::Random, 30));
    assert_eq!(post_lines(&mut c, &a.session, 0, &all[..all.len() - 1]).await.status, 200);
    let r =
        c.post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": answers() })).await.unwrap();
    assert_eq!(r.status, 200);
    let r = c.post(&finish, &json!({})).await.unwrap();
    assert_eq!((r.status, r.json()["missing"].clone()), (409, json!(["log"])));
    assert_eq!(post_lines(&mut c, &a.session, all.len() - 1, &all[all.len() - 1..]).await.status, 200);
    let r = c.post(&finish, &json!({})).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // Answers are final once finished.
    let mut other = answers();
    other["Age"] = 50.into();
    let r = c.post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": other })).await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("finished")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn withdrawal_removes_everything_of_a_participant() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "leaver").await;
    let (_, b) = create(&mut c, "stayer").await;
    let (a, b) = (a.unwrap(), b.unwrap());
    for x in [&a, &b] {
        let log = play(&srv.kitchen, x, BotKind::Compliant, 25);
        assert_eq!(complete(&mut c, x, &lines(&log), 10).await.status, 200);
    }
    let path = format!("/api/sessions/{}", a.session);
    assert_eq!(c.request("DELETE", &path, None).await.unwrap().status, 401);
    let mut r = srv.researcher();
    let d = r.request("DELETE", &path, None).await.unwrap();
    assert_eq!(d.status, 200);
    assert_eq!(d.json()["lines"], 27);
    assert_eq!(c.get(&path).await.unwrap().status, 404);
    assert_eq!(r.request("DELETE", &path, None).await.unwrap().status, 404);
    let csv = r.get("/api/export/sessions.csv").await.unwrap();
    let text = String::from_utf8_lossy(&csv.body);
    assert!(!text.contains("leaver") && text.contains("stayer"), "{text}");
    let steps = r.get("/api/export/steps.csv").await.unwrap();
    assert!(!String::from_utf8_lossy(&steps.body).contains(&a.session));
    // The participant may take part again (nothing of them is left).
    let (r2, _) = create(&mut c, "leaver").await;
    assert_eq!(r2.status, 201);
    // Nothing of the withdrawn session is left in the database file either.
    let db = std::fs::read(srv.dir.path().join("data/study.sqlite")).unwrap();
    assert!(!db.windows(32).any(|w| w == a.session.as_bytes()), "the withdrawn session key is still in the file");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restarted_server_continues_every_session_by_replay() {
    let srv = TestServer::start(&study_toml("")).await;
    let token = srv.token.clone();
    let mut c = srv.client();
    let mut sessions = Vec::new();
    for i in 0..6 {
        let (_, a) = create(&mut c, &format!("r{i}")).await;
        let a = a.unwrap();
        let all = lines(&play(&srv.kitchen, &a, BotKind::Compliance(0.8), 120));
        assert_eq!(post_lines(&mut c, &a.session, 0, &all[..60]).await.status, 200);
        sessions.push((a, all));
    }
    let dir = srv.stop().await;
    let srv = TestServer::start_in(dir, &study_toml("")).await;
    assert_eq!(srv.token, token, "the token survives a restart");
    let mut c = srv.client();
    for (a, all) in &sessions {
        assert_eq!(stored(&mut c, &a.session).await, 60);
        // A tampered continuation is still caught: the state was rebuilt, not trusted.
        let mut bad: serde_json::Value = serde_json::from_str(&all[60]).unwrap();
        bad["robot_burgers"] = 99.into();
        let r = post_lines(&mut c, &a.session, 60, &[bad.to_string()]).await;
        assert_eq!((r.status, r.json()["code"].as_str()), (422, Some("replay_mismatch")));
        let r = post_lines(&mut c, &a.session, 60, &all[60..]).await;
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        let r = c
            .post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": answers() }))
            .await
            .unwrap();
        assert_eq!(r.status, 200);
        assert_eq!(c.post(&format!("/api/sessions/{}/finish", a.session), &json!({})).await.unwrap().status, 200);
    }
    let _ = Condition::ALL;
}
