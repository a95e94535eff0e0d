//! A study's own questionnaire file: every item kind over two pages, served
//! as a paged form, answers checked item by item (422 with the item's id),
//! the export's columns and cells; a mistake in the file stops the server at
//! its `FILE:LINE:COL`.

use kitchen::BotKind;
use serde_json::json;

use crate::support::*;

/// Two pages: a Likert item, an instructed-response item, a semantic
/// differential with 7 points; a multiple choice, a single choice of
/// numbers that checks the session's minutes, a number, an optional text
/// (the browser test answers the same file).
const LAB: &str = include_str!("../data/lab-questionnaire.toml");

async fn lab_server(questionnaire: &str) -> Result<TestServer, server::StartError> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lab-questions.toml"), questionnaire).unwrap();
    TestServer::try_start_in(dir, &study_toml("questionnaire = \"lab-questions.toml\"")).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_labs_own_questionnaire_is_served_checked_and_exported() {
    let srv = lab_server(LAB).await.expect("a study with its own questionnaire starts");
    let mut c = srv.client();
    let study = c.get("/api/study").await.unwrap().json();
    let html = study["questionnaire_html"].as_str().unwrap();
    assert!(html.contains("<section class=\"q-page\" data-page=\"1\">"), "{html}");
    assert!(html.contains("<section class=\"q-page\" data-page=\"2\" hidden>"), "{html}");
    assert!(html.contains("type=\"checkbox\"") && html.contains("aria-label=\"4 (Neither)\""), "{html}");
    assert!(
        html.contains("<span>4</span><span class=\"mid\" aria-hidden=\"true\">Neither</span>"),
        "the midpoint's label shows"
    );
    assert!(!html.contains("Godspeed") && !html.contains("IncompetentCompetent"), "the paper's items are gone");

    let (_, a) = create(&mut c, "lab-1").await;
    let a = a.unwrap();
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 300);
    let ls = lines(&log);
    assert_eq!(post_lines(&mut c, &a.session, 0, &ls).await.status, 200);
    let path = format!("/api/sessions/{}/questionnaire", a.session);
    let good = json!({ "liked": 6, "attention": 4, "calm": 7, "sides": ["lettuce", "bun"], "minutes": 2, "hours": 5 });
    // Each wrong answer is refused with the item's id.
    for (field, value) in [
        ("liked", json!(8)),
        ("attention", json!(0)),
        ("calm", json!("7")),
        ("sides", json!("bun")),
        ("sides", json!([])),
        ("sides", json!(["bun", "bun"])),
        ("sides", json!(["cheese"])),
        ("minutes", json!(3)),
        ("hours", json!(101)),
        ("why", json!("x".repeat(51))),
        ("IncompetentCompetent", json!(3)),
    ] {
        let mut ans = good.clone();
        ans[field] = value.clone();
        let r = c.post(&path, &json!({ "answers": ans })).await.unwrap();
        let v = r.json();
        assert_eq!(
            (r.status, v["code"].as_str(), v["field"].as_str()),
            (422, Some("invalid_answer"), Some(field)),
            "{field}={value}"
        );
    }
    // A required item left out is refused; the optional one may be.
    let mut ans = good.clone();
    ans.as_object_mut().unwrap().remove("hours");
    let r = c.post(&path, &json!({ "answers": ans })).await.unwrap();
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("hours")));
    let r = c.post(&path, &json!({ "answers": good })).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(c.post(&format!("/api/sessions/{}/finish", a.session), &json!({})).await.unwrap().status, 200);

    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (h, rows) = csv_rows(&csv.body);
    let items: Vec<&str> = h[6..13].iter().map(String::as_str).collect();
    assert_eq!(items, ["minutes", "liked", "attention", "calm", "sides", "hours", "why"], "the file's column order");
    assert_eq!(h[13], "attention_minutes");
    let row = &rows[0];
    let get = |name: &str| row[col(&h, name)].clone();
    assert_eq!(get("minutes"), "True", "2 minutes is the session's length");
    assert_eq!(get("attention_minutes"), "2");
    assert_eq!(get("liked"), "6");
    assert_eq!(get("attention"), "False", "4 is not the instructed 5");
    assert_eq!(get("sides"), "bun;lettuce", "the options chosen, in the options' order");
    assert_eq!(get("hours"), "5");
    assert_eq!(get("why"), "");
    // What participants were asked is exported beside their answers.
    let q = srv.researcher().get("/api/export/questionnaire.toml").await.unwrap();
    assert_eq!((q.status, String::from_utf8_lossy(&q.body).into_owned()), (200, LAB.to_string()));
    assert_eq!(c.get("/api/export/questionnaire.toml").await.unwrap().status, 401, "researchers only");
}

#[tokio::test]
async fn a_mistake_in_the_questionnaire_file_stops_the_server_at_its_place() {
    for (from, to, line, want) in [
        ("kind = \"number\"", "kind = \"slider\"", 30, "unknown item kind `slider`"),
        ("id = \"why\"", "id = \"hours\"", 35, "item id `hours` is used twice"),
        ("low = \"Agitated\", ", "", 11, "needs `low`"),
    ] {
        assert!(LAB.contains(from), "{from}");
        let e = match lab_server(&LAB.replacen(from, to, 1)).await {
            Ok(_) => panic!("{to}: started"),
            Err(e) => e,
        };
        assert!(matches!(e, server::StartError::Invalid(_)), "bad input (exit 2), not {e:?}");
        let msg = e.to_string();
        assert!(msg.contains(&format!("lab-questions.toml:{line}:")), "{to}: at line {line}: {msg}");
        assert!(msg.contains(want) && msg.contains('^'), "{to}: {msg}");
    }
    // A file that is not there is the study file's mistake.
    let dir = tempfile::tempdir().unwrap();
    let e = match TestServer::try_start_in(dir, &study_toml("questionnaire = \"gone.toml\"")).await {
        Ok(_) => panic!("started without its questionnaire"),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert!(msg.contains("study.toml:7:") && msg.contains("cannot read the questionnaire file"), "{msg}");
}
