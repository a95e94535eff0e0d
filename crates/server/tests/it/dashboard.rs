//! The researcher's live view: funnel, paged and filtered sessions, and the
//! paper's analysis of the finished sessions so far.

use kitchen::{BotKind, Condition};
use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn funnel_sessions_and_analysis_follow_the_study() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let mut res = srv.researcher();
    // Six finish (two per condition by balance), one plays and leaves, one only consents.
    let mut done = Vec::new();
    for i in 0..6 {
        let (_, a) = create(&mut c, &format!("f{i}")).await;
        let a = a.unwrap();
        let log = play(&srv.kitchen, &a, BotKind::Compliance(0.8), 30);
        assert_eq!(complete(&mut c, &a, &lines(&log), 10).await.status, 200);
        done.push(a);
    }
    let (_, p) = create(&mut c, "player").await;
    let p = p.unwrap();
    let all = lines(&play(&srv.kitchen, &p, BotKind::Compliant, 10));
    assert_eq!(post_lines(&mut c, &p.session, 0, &all[..5]).await.status, 200);
    let (_, _q) = create(&mut c, "reader").await;
    // A pilot session is not in the funnel.
    let key = std::fs::read_to_string(srv.dir.path().join("data/pilot-secret")).unwrap();
    let token = server::pilot::PilotKey::from_hex(&key).unwrap().token("test-study", Condition::NoAdvice);
    let body = json!({ "participant_id": "pilot", "condition": "no-advice", "pilot": token });
    assert_eq!(c.post("/api/sessions", &body).await.unwrap().status, 201);

    assert_eq!(c.get("/api/researcher/funnel").await.unwrap().status, 401);
    let f = res.get("/api/researcher/funnel").await.unwrap().json();
    let counts = |v: &serde_json::Value| -> Vec<u64> {
        v["stages"].as_array().unwrap().iter().map(|s| s["count"].as_u64().unwrap()).collect()
    };
    assert_eq!(counts(&f["all"]), [8, 7, 6, 6, 6], "{f}");
    let left: Vec<u64> =
        f["all"]["stages"].as_array().unwrap().iter().map(|s| s["left_here"].as_u64().unwrap()).collect();
    assert_eq!(left, [1, 1, 0, 0, 0]);
    let per: u64 = ["least-limiting", "next-move", "no-advice"].iter().map(|c| counts(&f["conditions"][c])[0]).sum();
    assert_eq!(per, 8);
    // Every finished session has its stage times: the medians exist.
    assert!(f["all"]["stages"][1]["median_s_to_next"].as_f64().is_some());

    // Paging and filters.
    let page = res.get("/api/researcher/sessions?limit=4").await.unwrap().json();
    assert_eq!((page["total"].as_u64(), page["sessions"].as_array().unwrap().len()), (Some(9), 4));
    let rest = res.get("/api/researcher/sessions?limit=4&offset=8").await.unwrap().json();
    assert_eq!(rest["sessions"].as_array().unwrap().len(), 1);
    let finished = res.get("/api/researcher/sessions?status=finished&pilot=false").await.unwrap().json();
    assert_eq!(finished["total"], 6);
    let playing = res.get("/api/researcher/sessions?status=playing").await.unwrap().json();
    assert_eq!(playing["sessions"][0]["participant_id"], "player");
    let consented = res.get("/api/researcher/sessions?status=consented&pilot=false").await.unwrap().json();
    assert_eq!(consented["sessions"][0]["participant_id"], "reader");
    let nm = res.get("/api/researcher/sessions?condition=next-move&pilot=false").await.unwrap().json();
    assert!(nm["sessions"].as_array().unwrap().iter().all(|s| s["condition"] == "next-move"));
    for bad in ["status=lost", "condition=sideways", "limit=x"] {
        let r = res.get(&format!("/api/researcher/sessions?{bad}")).await.unwrap();
        assert!(r.status == 400 || r.status == 422, "{bad}: {}", r.status);
    }

    // The analysis of the six finished sessions, with its plots.
    let a = res.get("/api/researcher/analysis").await.unwrap().json();
    assert_eq!((a["finished"].as_u64(), a["ready"].as_bool()), (Some(6), Some(true)), "{a}");
    assert!(a["report_html"].as_str().unwrap().contains("Table I"));
    assert_eq!(
        a["analysis"]["n_per_condition"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum::<u64>(),
        6
    );
    let names: Vec<&str> = a["plots"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["likert", "likert-boxplots", "violations", "burgers"]);
    assert!(a["plots"][0]["svg"].as_str().unwrap().starts_with("<svg"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_analysis_says_why_it_cannot_run_yet() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut res = srv.researcher();
    let a = res.get("/api/researcher/analysis").await.unwrap().json();
    assert_eq!((a["finished"].as_u64(), a["ready"].as_bool()), (Some(0), Some(false)));
    assert!(!a["message"].as_str().unwrap().is_empty());
}
