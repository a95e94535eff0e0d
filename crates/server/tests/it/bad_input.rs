//! Every refusal class: a 4xx with `{"code", "message"}`, never a panic, and
//! participants' text stored verbatim and shown escaped.

use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_refusal_class_has_its_status_and_code() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "b").await;
    let a = a.unwrap();
    let log = format!("/api/sessions/{}/log", a.session);
    /// Method, path, (content type, body), expected status and code.
    type Case<'a> = (&'a str, String, Option<(&'a str, Vec<u8>)>, u16, &'a str);
    let cases: Vec<Case> = vec![
        (
            "POST",
            "/api/sessions".into(),
            Some(("application/json", b"{\"participant_id\": ".to_vec())),
            400,
            "malformed_json",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(("application/json", b"{\"participant_id\": 7}".to_vec())),
            422,
            "invalid_body",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(("application/json", b"{\"participant_id\": \"x\", \"age\": 3}".to_vec())),
            422,
            "invalid_body",
        ),
        ("POST", "/api/sessions".into(), Some(("application/json", b"{}".to_vec())), 422, "invalid_body"),
        (
            "POST",
            "/api/sessions".into(),
            Some(("application/json", b"{\"participant_id\": \"\"}".to_vec())),
            422,
            "invalid_body",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(("application/json", b"{\"participant_id\": \"a\\nb\"}".to_vec())),
            422,
            "invalid_body",
        ),
        (
            "POST",
            "/api/sessions".into(),
            Some(("text/plain", b"{\"participant_id\": \"x\"}".to_vec())),
            415,
            "unsupported_media_type",
        ),
        ("POST", "/api/sessions".into(), Some(("application/json", vec![b' '; 100 << 10])), 413, "body_too_large"),
        (
            "POST",
            log.clone(),
            Some(("application/json", b"{\"from\": -1, \"lines\": []}".to_vec())),
            422,
            "invalid_body",
        ),
        (
            "POST",
            log.clone(),
            Some(("application/json", b"{\"from\": 0, \"lines\": [1]}".to_vec())),
            422,
            "invalid_body",
        ),
        (
            "POST",
            log.clone(),
            Some(("application/json", b"{\"from\": 0, \"lines\": [\"not json\"]}".to_vec())),
            422,
            "malformed_line",
        ),
        ("GET", "/api/sessions/0123456789abcdef0123456789abcdef".into(), None, 404, "unknown_session"),
        ("GET", "/api/sessions/nope".into(), None, 404, "unknown_session"),
        ("GET", "/api/sessions/'%20OR%201=1".into(), None, 404, "unknown_session"),
        (
            "POST",
            "/api/sessions/0123456789abcdef0123456789abcdef/log".into(),
            Some(("application/json", b"{\"from\": 0, \"lines\": []}".to_vec())),
            404,
            "unknown_session",
        ),
        ("GET", "/api/export/sessions.csv".into(), None, 401, "unauthorized"),
        ("GET", "/api/export/steps.csv".into(), None, 401, "unauthorized"),
        ("GET", "/api/export/sessions.json".into(), None, 401, "unauthorized"),
        ("GET", "/api/export/study.sqlite".into(), None, 401, "unauthorized"),
        ("GET", "/api/researcher/overview".into(), None, 401, "unauthorized"),
        ("GET", "/api/nothing-here".into(), None, 404, "not_found"),
        ("PUT", "/api/sessions".into(), None, 405, "method_not_allowed"),
    ];
    for (method, path, body, status, code) in cases {
        let mut req =
            hyper_request(&srv, method, &path, body.as_ref().map(|b| b.0), body.as_ref().map(|b| b.1.clone()));
        let (got, v) = req.send().await;
        assert_eq!((got, v["code"].as_str()), (status, Some(code)), "{method} {path}: {v}");
        assert!(v["message"].as_str().is_some_and(|m| !m.is_empty()), "{method} {path}: {v}");
    }
    // A wrong token.
    let mut r = srv.client();
    r.authorization = Some("Bearer 00".into());
    assert_eq!(r.get("/api/export/sessions.csv").await.unwrap().status, 401);
    // A 10 MB log batch.
    let big = json!({ "from": 0, "lines": ["x".repeat(10 << 20)] });
    let r = c.post(&log, &big).await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (413, Some("body_too_large")));
    // The server is still fine.
    assert_eq!(c.get("/healthz").await.unwrap().status, 200);
    assert_eq!(stored(&mut c, &a.session).await, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn questionnaire_answers_are_checked_field_by_field() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "q").await;
    let a = a.unwrap();
    let path = format!("/api/sessions/{}/questionnaire", a.session);
    for (field, value) in [
        ("AgitatedCalm", json!(0)),
        ("UnrestrictiveRestrictive", json!(6)),
        ("IncompliantCompliant", json!("3")),
        ("attention_check", json!(5)),
        ("Age", json!(17)),
        ("Age", json!(30.5)),
        ("Gender", json!("Other")),
        ("Fluency", json!("native")),
        ("VideoGameHabit", json!(null)),
        ("comments", json!(7)),
        ("favourite_colour", json!("blue")),
    ] {
        let mut ans = answers();
        ans[field] = value.clone();
        let r = c.post(&path, &json!({ "answers": ans })).await.unwrap();
        let v = r.json();
        assert_eq!(
            (r.status, v["code"].as_str(), v["field"].as_str()),
            (422, Some("invalid_answer"), Some(field)),
            "{field}={value}"
        );
    }
    let mut ans = answers();
    ans.as_object_mut().unwrap().remove("Gender");
    let r = c.post(&path, &json!({ "answers": ans })).await.unwrap();
    assert_eq!(r.json()["field"], "Gender");
    let r = c.post(&path, &json!({ "answers": answers(), "extra": 1 })).await.unwrap();
    assert_eq!(r.json()["code"], "invalid_body");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sql_and_html_looking_text_is_stored_verbatim_and_shown_escaped() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let nasty_pid = "<script>alert(1)</script>'; DROP TABLE sessions; --";
    let (r, a) = create(&mut c, nasty_pid).await;
    assert_eq!(r.status, 201);
    let a = a.unwrap();
    let log = play(&srv.kitchen, &a, kitchen::BotKind::Compliant, 12);
    let all = lines(&log);
    assert_eq!(post_lines(&mut c, &a.session, 0, &all).await.status, 200);
    let comment = "Robert'); DROP TABLE lines;-- <img src=x onerror=alert(1)> \"quoted\", and a, comma\nsecond line";
    let mut ans = answers();
    ans["comments"] = comment.into();
    let r = c.post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": ans })).await.unwrap();
    assert_eq!(r.status, 200);
    let mut res = srv.researcher();
    let csv = res.get("/api/export/sessions.csv").await.unwrap();
    let (h, rows) = csv_rows(&csv.body);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][col(&h, "participant_id")], nasty_pid);
    assert_eq!(rows[0][col(&h, "comments")], comment);
    // The overview (HTML) names no participant; the sessions page gives the id
    // verbatim as JSON, which the researcher page puts in as text.
    let html = String::from_utf8(res.get("/api/researcher/overview").await.unwrap().body.to_vec()).unwrap();
    assert!(!html.contains("<script>alert") && !html.contains("DROP TABLE"), "{html}");
    let page = res.get("/api/researcher/sessions").await.unwrap().json();
    assert_eq!(page["sessions"][0]["participant_id"], nasty_pid);
    assert!(pages_script_inserts_text_only(server::pages::RESEARCHER_JS));
    let json = res.get("/api/export/sessions.json").await.unwrap().json();
    assert_eq!(json[0]["answers"]["comments"], comment);
    assert_eq!(json[0]["participant_id"], nasty_pid);
}

/// The researcher page's script puts server text into the page with
/// `textContent` only; `innerHTML` is kept for the fragments the server
/// renders escaped (the overview, the report) and the plots it draws.
fn pages_script_inserts_text_only(js: &str) -> bool {
    let uses: Vec<&str> = js.lines().filter(|l| l.contains("innerHTML")).map(str::trim).collect();
    uses == [
        "overview.innerHTML = await r.text();",
        "report.innerHTML = a.report_html;",
        "fig.innerHTML = p.svg || \"\";",
    ]
}

struct RawRequest {
    addr: std::net::SocketAddr,
    method: String,
    path: String,
    content_type: Option<String>,
    body: Option<Vec<u8>>,
}

fn hyper_request(srv: &TestServer, method: &str, path: &str, ct: Option<&str>, body: Option<Vec<u8>>) -> RawRequest {
    RawRequest { addr: srv.addr, method: method.into(), path: path.into(), content_type: ct.map(str::to_string), body }
}

impl RawRequest {
    async fn send(&mut self) -> (u16, serde_json::Value) {
        use http_body_util::{BodyExt, Full};
        let stream = tokio::net::TcpStream::connect(self.addr).await.unwrap();
        let (mut sender, conn) =
            hyper::client::conn::http1::handshake(hyper_util::rt::TokioIo::new(stream)).await.unwrap();
        tokio::spawn(conn);
        let mut b = hyper::Request::builder().method(self.method.as_str()).uri(self.path.as_str()).header("host", "x");
        if let Some(ct) = &self.content_type {
            b = b.header("content-type", ct.as_str());
        }
        let req = b.body(Full::new(bytes::Bytes::from(self.body.clone().unwrap_or_default()))).unwrap();
        let resp = sender.send_request(req).await.unwrap();
        let status = resp.status().as_u16();
        let body = resp.into_body().collect().await.unwrap().to_bytes();
        (status, serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null))
    }
}

/// Guards the next-move condition past the exact planner's budget: a
/// twelve-ingredient kitchen used to start with tables that held no plan,
/// print a next-move pilot link and assign participants to a condition that
/// showed nothing. Now its tables carry the bounded planner's plan, and a
/// next-move session there is advised at every step.
#[tokio::test]
async fn a_next_move_study_past_the_exact_budget_runs_the_bounded_planner() {
    let dir = tempfile::tempdir().unwrap();
    let config = big_kitchen_study(dir.path(), "");
    let server = server::Server::start(config).await.expect("a next-move study on a bounded plan starts");
    let k = std::sync::Arc::clone(server.state.versions.current().kitchen());
    assert_eq!(k.tables().next_move.as_ref().map(|p| p.planner()), Some("bounded"));
    k.supports(kitchen::Condition::NextMove).unwrap();
    let mut s = kitchen::Session::new(k, kitchen::Condition::NextMove, 5, kitchen::Options::default());
    let mut bot = kitchen::Bot::new(kitchen::BotKind::NextmoveFollower, 5);
    for _ in 0..100 {
        assert!(matches!(s.advice(), kitchen::Advice::NextMove { .. }), "advice at every step");
        s.step(bot.choose(&s));
    }
    assert_eq!(s.state().counters.violations, 0);
}

/// A study may require the exact NextMove planner: a kitchen past its
/// budget is then refused at the study file's line, with the size reached.
#[tokio::test]
async fn a_study_requiring_the_exact_planner_refuses_a_kitchen_past_its_budget() {
    let dir = tempfile::tempdir().unwrap();
    let config = big_kitchen_study(dir.path(), "next_move_planner = \"exact\"\n");
    let e = match server::Server::start(config).await {
        Ok(_) => panic!("a kitchen past the exact budget started under next_move_planner = \"exact\""),
        Err(e) => e,
    };
    assert!(matches!(e, server::StartError::Invalid(_)), "bad input (exit 2), not {e:?}");
    let msg = e.to_string();
    assert!(msg.contains("study.toml:7:"), "at the line of `next_move_planner`: {msg}");
    assert!(msg.contains("exceeded 2000000 joint states"), "with the size reached: {msg}");
    assert!(msg.contains('^'), "{msg}");
}

/// A next-move study (with `extra` lines) of a twelve-ingredient kitchen,
/// past the exact NextMove planner's default budget, in `dir`.
fn big_kitchen_study(dir: &std::path::Path, extra: &str) -> server::Config {
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    std::fs::write(scenarios.join("big.toml"), layout::generated_kitchen(12)).unwrap();
    let study = format!(
        "id = \"big\"\ntitle = \"Big\"\nscenario = \"big\"\nconditions = [\"next-move\"]\n\
         duration_s = 120\nconsent = \"I agree.\"\n{extra}"
    );
    let mut config = test_config(dir, &study);
    config.scenarios = scenarios;
    config
}
