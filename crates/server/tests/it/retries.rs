//! Retried, duplicated, overlapping, out-of-order and tampered batches:
//! nothing duplicated, nothing lost, the documented status codes.

use kitchen::BotKind;
use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_batch_twice_and_overlapping_batches_store_each_line_once() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "dup").await;
    let a = a.unwrap();
    let all = lines(&play(&srv.kitchen, &a, BotKind::Compliant, 300));
    let mut from = 0;
    while from < all.len() {
        let to = (from + 10).min(all.len());
        for _ in 0..2 {
            let r = post_lines(&mut c, &a.session, from, &all[from..to]).await;
            assert_eq!((r.status, r.json()["stored"].as_u64()), (200, Some(to as u64)));
        }
        // An overlapping batch: the last 3 lines again plus 4 new ones.
        let back = from.max(3) - 3;
        let fwd = (to + 4).min(all.len());
        let r = post_lines(&mut c, &a.session, back, &all[back..fwd]).await;
        assert_eq!((r.status, r.json()["stored"].as_u64()), (200, Some(fwd as u64)));
        from = fwd;
    }
    let r = srv.researcher().get(&format!("/api/sessions/{}/log", a.session)).await.unwrap();
    let held: Vec<String> = serde_json::from_value(r.json()["lines"].clone()).unwrap();
    assert_eq!(held, all, "the server holds exactly the log, each line once");
    let steps = srv.researcher().get("/api/export/steps.csv").await.unwrap();
    let (_, rows) = csv_rows(&steps.body);
    assert_eq!(rows.len(), 300);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gaps_conflicts_tampering_and_batches_after_finish() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "t").await;
    let a = a.unwrap();
    let all = lines(&play(&srv.kitchen, &a, BotKind::Ignorer, 100));
    // Out of order: a later batch first is a gap, with what the server holds.
    let r = post_lines(&mut c, &a.session, 10, &all[10..20]).await;
    assert_eq!((r.status, r.json()["code"].as_str(), r.json()["stored"].as_u64()), (409, Some("gap"), Some(0)));
    assert_eq!(post_lines(&mut c, &a.session, 0, &all[0..10]).await.status, 200);
    assert_eq!(post_lines(&mut c, &a.session, 10, &all[10..20]).await.status, 200);
    // A different line where the server holds one: conflict, naming the line.
    let mut changed: serde_json::Value = serde_json::from_str(&all[5]).unwrap();
    changed["time_ms"] = 1.5.into();
    let r = post_lines(&mut c, &a.session, 5, &[changed.to_string()]).await;
    assert_eq!((r.status, r.json()["code"].as_str(), r.json()["line"].as_u64()), (409, Some("conflict"), Some(5)));
    // A tampered record in a batch: 422 naming line and field, and nothing of the batch is stored.
    let mut batch: Vec<String> = all[20..30].to_vec();
    let mut rec: serde_json::Value = serde_json::from_str(&batch[4]).unwrap();
    rec["collision"] = (!rec["collision"].as_bool().unwrap()).into();
    batch[4] = rec.to_string();
    let r = post_lines(&mut c, &a.session, 20, &batch).await;
    let v = r.json();
    assert_eq!(
        (r.status, v["code"].as_str(), v["line"].as_u64(), v["field"].as_str()),
        (422, Some("replay_mismatch"), Some(24), Some("collision"))
    );
    assert_eq!(stored(&mut c, &a.session).await, 20);
    // A record whose input was changed (at a step where the human moved) replays differently.
    let i = (20..all.len() - 1)
        .find(|&i| serde_json::from_str::<serde_json::Value>(&all[i]).unwrap()["human_move"].get("move").is_some())
        .unwrap();
    let mut rec: serde_json::Value = serde_json::from_str(&all[i]).unwrap();
    rec["input"] = json!("wait");
    let mut batch = all[20..i].to_vec();
    batch.push(rec.to_string());
    let r = post_lines(&mut c, &a.session, 20, &batch).await;
    let v = r.json();
    assert_eq!((r.status, v["code"].as_str(), v["field"].as_str()), (422, Some("replay_mismatch"), Some("human_move")));
    assert_eq!(stored(&mut c, &a.session).await, 20);
    // A line that is not a record.
    let r = post_lines(&mut c, &a.session, 20, &["{\"index\": \"x\"}".to_string()]).await;
    assert_eq!(
        (r.status, r.json()["code"].as_str(), r.json()["line"].as_u64()),
        (422, Some("malformed_line"), Some(20))
    );
    // An end line with the wrong step count.
    let r = post_lines(&mut c, &a.session, 20, &["{\"end\":{\"duration_ms\":1000.0,\"steps\":3}}".to_string()]).await;
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("end")));
    // A resume without a pause, and a step while paused.
    let r = post_lines(&mut c, &a.session, 20, &["{\"resume\":{\"time_ms\":1.0,\"paused_ms\":5.0}}".to_string()]).await;
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("resume")));
    let pause = "{\"pause\":{\"time_ms\":999999.0,\"reason\":\"hidden\"}}".to_string();
    let r = post_lines(&mut c, &a.session, 20, &[pause, all[20].clone()]).await;
    assert_eq!((r.status, r.json()["field"].as_str(), r.json()["line"].as_u64()), (422, Some("time_ms"), Some(21)));
    // The rest, then finish; afterwards identical lines are acknowledged, new ones refused.
    let r = complete(&mut c, &a, &all, 25).await;
    assert_eq!(r.status, 200);
    let r = post_lines(&mut c, &a.session, 90, &all[90..]).await;
    assert_eq!((r.status, r.json()["stored"].as_u64()), (200, Some(all.len() as u64)));
    let r = post_lines(&mut c, &a.session, all.len(), &all[1..2]).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("finished")));
    assert_eq!(stored(&mut c, &a.session).await, all.len() as u64);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_header_must_match_the_session() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "h").await;
    let a = a.unwrap();
    let all = lines(&play(&srv.kitchen, &a, BotKind::Compliant, 10));
    let header: serde_json::Value = serde_json::from_str(&all[0]).unwrap();
    let other_condition = if a.condition.name() == "no-advice" { "next-move" } else { "no-advice" };
    for (field, value) in [
        ("seed", json!(a.seed + 1)),
        ("condition", json!(other_condition)),
        ("participant_id", json!("someone-else")),
        ("tables_hash", json!("fnv1a64:0000000000000000")),
        ("study_id", json!("S1")),
    ] {
        let mut h = header.clone();
        h[field] = value;
        let r = post_lines(&mut c, &a.session, 0, &[h.to_string()]).await;
        let v = r.json();
        assert_eq!(
            (r.status, v["code"].as_str(), v["field"].as_str()),
            (422, Some("header_mismatch"), Some(field)),
            "{v}"
        );
    }
    let mut h = header.clone();
    h["options"]["duration_s"] = 600.into();
    let r = post_lines(&mut c, &a.session, 0, &[h.to_string()]).await;
    assert_eq!(r.json()["field"], "options");
    assert_eq!(stored(&mut c, &a.session).await, 0);
    // More steps than the session's length allows (120 s at 400 ms: 300) are refused.
    let long =
        lines(&kitchen::simulate(&srv.kitchen, a.condition, BotKind::Random, a.seed, &a.pid, 301, Default::default()));
    assert_eq!(long.len(), 303);
    let r = post_lines(&mut c, &a.session, 0, &long[..301]).await;
    assert_eq!(r.status, 200);
    let r = post_lines(&mut c, &a.session, 301, &long[301..302]).await;
    assert_eq!((r.status, r.json()["field"].as_str(), r.json()["line"].as_u64()), (422, Some("index"), Some(301)));
}
