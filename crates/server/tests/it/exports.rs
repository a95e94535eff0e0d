//! Simulated participants posted through the API appear in every export with
//! the numbers their logs give; `adviser analyze`'s reader takes the export;
//! the database copy is consistent; exports stream.

use std::sync::Arc;

use kitchen::BotKind;
use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn round_trip_through_all_exports() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let mut expected = Vec::new();
    for i in 0..12 {
        let (_, a) = create(&mut c, &format!("rt{i:02}")).await;
        let a = a.unwrap();
        let bot = if i % 2 == 0 { BotKind::Compliance(0.9) } else { BotKind::Ignorer };
        let log = play(&srv.kitchen, &a, bot, 300);
        assert_eq!(complete(&mut c, &a, &lines(&log), 10).await.status, 200);
        expected.push((a, log));
    }
    let mut r = srv.researcher();
    let csv = r.get("/api/export/sessions.csv").await.unwrap();
    assert_eq!(csv.status, 200);
    let (h, rows) = csv_rows(&csv.body);
    assert_eq!(
        &h[..6],
        ["participant_id", "adviser_mode", "steps_taken", "safety_violated", "human_burgers", "robot_burgers"]
    );
    assert_eq!(rows.len(), 12);
    for (a, log) in &expected {
        let res = log.result();
        let row = rows.iter().find(|r| r[0] == a.pid).unwrap();
        let get = |name: &str| row[col(&h, name)].clone();
        assert_eq!(get("adviser_mode"), a.condition.study_name());
        assert_eq!(get("condition"), a.condition.name());
        assert_eq!(get("steps_taken"), res.steps_taken.to_string());
        assert_eq!(get("safety_violated"), res.violations.to_string());
        assert_eq!(get("human_burgers"), res.human_burgers.to_string());
        assert_eq!(get("robot_burgers"), res.robot_burgers.to_string());
        assert_eq!(get("collisions"), res.collisions.to_string());
        assert_eq!(get("advice_shown"), res.advice_shown.to_string());
        assert_eq!(get("advice_followed"), res.advice_followed.to_string());
        assert_eq!(get("seed"), a.seed.to_string());
        assert_eq!(get("session"), a.session);
        assert_eq!(get("status"), "finished");
        assert_eq!(get("attention_check"), "True");
        assert_eq!(get("attention_minutes"), "2");
        assert_eq!(get("IncompetentCompetent"), "4");
        assert_eq!(get("Gender"), "Female");
        assert_eq!(get("stored_lines"), (res.steps_taken + 2).to_string());
        assert!(get("started").ends_with('Z') && get("finished").ends_with('Z'));
    }
    // The analysis reads the export as it reads the original study's data.
    let data = analysis::read_csv(&csv.body[..], &analysis::Options::default()).unwrap();
    assert_eq!(data.rows.len(), 12);
    let out = analysis::analyze(&data).unwrap();
    let total: u32 = expected.iter().map(|(_, l)| l.result().violations).sum();
    assert_eq!(out.violations_total.values().sum::<u64>() as u32, total);

    // steps.csv: one row per step, in order, with the logged values.
    let steps = r.get("/api/export/steps.csv").await.unwrap();
    let (sh, srows) = csv_rows(&steps.body);
    assert_eq!(srows.len(), expected.iter().map(|(_, l)| l.steps.len()).sum::<usize>());
    let (a0, l0) = &expected[0];
    let mine: Vec<&Vec<String>> = srows.iter().filter(|r| r[col(&sh, "session")] == a0.session).collect();
    assert_eq!(mine.len(), l0.steps.len());
    for (row, rec) in mine.iter().zip(&l0.steps) {
        assert_eq!(row[col(&sh, "step")], rec.index.to_string());
        assert_eq!(row[col(&sh, "state_hash")], rec.state_hash);
        assert_eq!(row[col(&sh, "robot_move")], rec.robot_move);
        assert_eq!(row[col(&sh, "violation")], if rec.violation { "True" } else { "False" });
    }

    // sessions.json with the logs: every stored log replays.
    let json = r.get("/api/export/sessions.json?log=true").await.unwrap().json();
    let arr = json.as_array().unwrap();
    assert_eq!(arr.len(), 12);
    for s in arr {
        let text: String = s["log"].as_array().unwrap().iter().map(|l| format!("{}\n", l.as_str().unwrap())).collect();
        let log = kitchen::Log::from_jsonl(&text).unwrap();
        let rep = kitchen::replay(&srv.kitchen, &log).unwrap();
        assert_eq!(rep.result.steps_taken.to_string(), s["steps_taken"].as_str().unwrap());
        assert_eq!(s["answers"]["Age"], 33);
    }

    // The database copy: a consistent SQLite file with every session and line.
    let db = r.get("/api/export/study.sqlite").await.unwrap();
    assert_eq!(db.status, 200);
    assert!(db.body.starts_with(b"SQLite format 3\0"));
    let path = srv.dir.path().join("copy.sqlite");
    std::fs::write(&path, &db.body).unwrap();
    let conn = rusqlite::Connection::open(&path).unwrap();
    let n: u32 = conn.query_row("SELECT COUNT(*) FROM sessions", [], |r| r.get(0)).unwrap();
    let lines: u32 = conn.query_row("SELECT COUNT(*) FROM lines", [], |r| r.get(0)).unwrap();
    assert_eq!(n, 12);
    assert_eq!(lines as usize, expected.iter().map(|(_, l)| l.steps.len() + 2).sum::<usize>());
    let ok: String = conn.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
    assert_eq!(ok, "ok");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exports_of_ten_thousand_sessions_stream_in_chunks() {
    let srv = TestServer::start(&study_toml("")).await;
    // 10,000 participants with short logs, written straight into the database
    // (the API path is covered above; this is about the export).
    {
        let mut c = srv.client();
        let (_, a) = create(&mut c, "seed-row").await;
        let a = a.unwrap();
        let all = lines(&play(&srv.kitchen, &a, BotKind::Random, 3));
        assert_eq!(post_lines(&mut c, &a.session, 0, &all).await.status, 200);
        let mut conn = rusqlite::Connection::open(srv.dir.path().join("data/study.sqlite")).unwrap();
        conn.busy_timeout(std::time::Duration::from_secs(30)).unwrap();
        let tx = conn.transaction().unwrap();
        for i in 1..10_000 {
            tx.execute(
                "INSERT INTO sessions (session, study, participant_id, condition, seed, scenario, tables_hash, duration_s, \
                 created_ms, last_seen_ms, stored, steps) SELECT printf('%032x', ?1), study, 'bulk-' || ?1, condition, seed, \
                 scenario, tables_hash, duration_s, created_ms + ?1, last_seen_ms, 5, 3 FROM sessions WHERE session = ?2",
                rusqlite::params![i, a.session],
            )
            .unwrap();
            let sid = tx.last_insert_rowid();
            for (n, l) in all.iter().enumerate() {
                tx.execute("INSERT INTO lines (sid, n, text) VALUES (?1, ?2, ?3)", rusqlite::params![sid, n as i64, l])
                    .unwrap();
            }
        }
        tx.commit().unwrap();
        let _ = Arc::clone(&srv.kitchen);
    }
    let addr = srv.addr;
    // Read the export chunk by chunk: it arrives as a stream, not one buffer.
    use http_body_util::BodyExt;
    let stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let (mut sender, conn) = hyper::client::conn::http1::handshake(hyper_util::rt::TokioIo::new(stream)).await.unwrap();
    tokio::spawn(conn);
    let req = hyper::Request::builder()
        .uri("/api/export/sessions.csv")
        .header("host", "x")
        .header("authorization", format!("Bearer {}", srv.token))
        .body(http_body_util::Empty::<bytes::Bytes>::new())
        .unwrap();
    let resp = sender.send_request(req).await.unwrap();
    assert_eq!(resp.status(), 200);
    assert!(resp.headers().get("content-length").is_none(), "a streamed body has no length up front");
    let mut body = resp.into_body();
    let (mut frames, mut bytes, mut rows) = (0, 0, 0);
    while let Some(f) = body.frame().await {
        let data = f.unwrap().into_data().unwrap();
        frames += 1;
        bytes += data.len();
        rows += data.iter().filter(|&&b| b == b'\n').count();
    }
    assert_eq!(rows, 10_001);
    assert!(frames > 10 && bytes / frames <= 128 << 10, "{frames} frames for {bytes} bytes");
    // steps.csv streams too: 3 steps for each of the 10,000.
    let mut r = srv.researcher();
    let steps = r.get("/api/export/steps.csv").await.unwrap();
    assert_eq!(steps.body.iter().filter(|&&b| b == b'\n').count(), 30_001);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pauses_are_checked_stored_and_exported() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "pauser").await;
    let a = a.unwrap();
    let mut log = play(&srv.kitchen, &a, BotKind::Compliant, 50);
    for (i, s) in log.steps.iter_mut().enumerate() {
        s.time_ms = Some(i as f64 * 410.0);
    }
    log.pauses = vec![kitchen::Pause {
        after_steps: 25,
        time_ms: 10_000.0,
        reason: kitchen::PauseReason::Hidden,
        paused_ms: Some(4_200.5),
    }];
    let end = log.end.as_mut().unwrap();
    end.pauses = 1;
    end.paused_ms = 4_200.5;
    let all = lines(&log);
    assert_eq!(all.len(), 54);
    assert_eq!(complete(&mut c, &a, &all, 9).await.status, 200);
    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (h, rows) = csv_rows(&csv.body);
    assert_eq!(rows[0][col(&h, "pauses")], "1");
    assert_eq!(rows[0][col(&h, "paused_ms")], "4200.5");
    assert_eq!(rows[0][col(&h, "steps_taken")], "50");
    let steps = srv.researcher().get("/api/export/steps.csv").await.unwrap();
    assert_eq!(csv_rows(&steps.body).1.len(), 50, "pause lines are not steps");
}

/// `bonuses.csv`: the study file's rule over each finished, non-pilot
/// participant's burgers, in cents, capped; the unfinished, the pilots and
/// the zero amounts are left out; no rule, no list.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bonuses_follow_the_rule_over_each_finished_participants_burgers() {
    let srv = TestServer::start(&study_toml("[bonus]\nper_burger = 0.35\ncap = 1.00\n")).await;
    let mut c = srv.client();
    let mut want = Vec::new();
    for (i, bot) in
        [BotKind::Compliant, BotKind::Ignorer, BotKind::Compliance(0.5), BotKind::Compliant].iter().enumerate()
    {
        let (_, a) = create(&mut c, &format!("bonus-{i}")).await;
        let a = a.unwrap();
        let log = play(&srv.kitchen, &a, *bot, 300);
        let burgers = log.result().human_burgers;
        if i == 3 {
            // Unfinished: the log, no questionnaire.
            assert_eq!(post_lines(&mut c, &a.session, 0, &lines(&log)).await.status, 200);
            continue;
        }
        assert_eq!(complete(&mut c, &a, &lines(&log), 50).await.status, 200);
        let cents = (35 * burgers).min(100);
        if cents > 0 {
            want.push(format!("{},{}.{:02}", a.pid, cents / 100, cents % 100));
        }
    }
    // A pilot session earns nothing here.
    let body = json!({ "participant_id": "bonus-pilot", "condition": "least-limiting", "pilot": srv.pilot_token });
    let r = c.post("/api/sessions", &body).await.unwrap();
    let v = r.json();
    let pilot = Assigned {
        session: v["session"].as_str().unwrap().to_string(),
        condition: kitchen::Condition::LeastLimiting,
        seed: v["seed"].as_u64().unwrap(),
        pid: "bonus-pilot".into(),
    };
    let log = play(&srv.kitchen, &pilot, BotKind::Compliant, 300);
    assert!(log.result().human_burgers > 0);
    assert_eq!(complete(&mut c, &pilot, &lines(&log), 50).await.status, 200);
    let r = srv.researcher().get("/api/export/bonuses.csv").await.unwrap();
    assert_eq!(r.status, 200);
    let text = String::from_utf8(r.body.to_vec()).unwrap();
    let got: Vec<&str> = text.lines().collect();
    assert!(!want.is_empty() && want.iter().any(|w| w.ends_with(",1.00")), "the cap is reached: {want:?}");
    assert_eq!(got, want);
    assert_eq!(c.get("/api/export/bonuses.csv").await.unwrap().status, 401, "researchers only");
    // No rule, no list.
    let plain = TestServer::start(&study_toml("")).await;
    let r = plain.researcher().get("/api/export/bonuses.csv").await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("not_found")));
}
