//! The light and sound conditions through the study server: assigned in
//! balance, each step checked by replay (a changed signal is refused), and
//! exported with what was lit or heard (a sound session after its sound
//! check); `adviser analyze` reads them.

use std::collections::BTreeMap;

use kitchen::BotKind;
use serde_json::json;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn light_and_sound_sessions_are_assigned_checked_and_exported_like_the_others() {
    let study = study_toml("").replace(
        "conditions = [\"least-limiting\", \"next-move\", \"no-advice\"]",
        "conditions = [\"least-limiting\", \"light\", \"sound\"]",
    );
    assert!(study.contains("\"sound\""));
    let srv = TestServer::start(&study).await;
    let mut c = srv.client();
    let mut seen: BTreeMap<&str, u32> = BTreeMap::new();
    let mut sound = None;
    for i in 0..6 {
        let (_, a) = create(&mut c, &format!("ls{i:02}")).await;
        let a = a.unwrap();
        *seen.entry(a.condition.name()).or_default() += 1;
        let log = play(&srv.kitchen, &a, BotKind::Compliance(0.8), 300);
        if a.condition == kitchen::Condition::Sound {
            // The sound check comes first.
            let r = post_lines(&mut c, &a.session, 0, &lines(&log)[..3]).await;
            assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("sound_check_required")));
            hear_sound_check(&mut c, &a).await;
        }
        if a.condition == kitchen::Condition::Sound && sound.is_none() {
            // A warning left out of a line is caught by the replay, naming the field.
            let all = lines(&log);
            let at = (1..all.len() - 1)
                .find(|&i| all[i].contains(r#""kind":"sound","warn""#))
                .expect("a step with a warning");
            let mut rec: serde_json::Value = serde_json::from_str(&all[at]).unwrap();
            rec["advice"]["warn"] = json!([]);
            let mut batch = all[..at].to_vec();
            batch.push(rec.to_string());
            let r = post_lines(&mut c, &a.session, 0, &batch).await;
            let v = r.json();
            assert_eq!(
                (r.status, v["code"].as_str(), v["field"].as_str()),
                (422, Some("replay_mismatch"), Some("advice"))
            );
            assert_eq!(stored(&mut c, &a.session).await, 0, "nothing of the batch is stored");
            sound = Some(a.session.clone());
        }
        assert_eq!(complete(&mut c, &a, &lines(&log), 25).await.status, 200);
    }
    assert_eq!(seen, BTreeMap::from([("least-limiting", 2), ("light", 2), ("sound", 2)]), "balanced");
    let mut r = srv.researcher();
    let csv = r.get("/api/export/sessions.csv").await.unwrap();
    let (h, rows) = csv_rows(&csv.body);
    let modes: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[col(&h, "adviser_mode")].as_str()).collect();
    assert_eq!(modes, ["LeastLimiting", "Light", "Sound"].into());
    let data = analysis::read_csv(&csv.body[..], &analysis::Options::default()).unwrap();
    let out = analysis::analyze(&data).unwrap();
    assert_eq!(out.n_per_condition.keys().map(String::as_str).collect::<Vec<_>>(), ["LeastLimiting", "Light", "Sound"]);
    // steps.csv names the modality and what it signalled.
    let steps = r.get("/api/export/steps.csv").await.unwrap();
    let (sh, srows) = csv_rows(&steps.body);
    let of = |s: &str| srows.iter().filter(|r| r[col(&sh, "session")] == s).collect::<Vec<_>>();
    let mine = of(sound.as_deref().unwrap());
    assert_eq!(mine.len(), 300);
    let advice: std::collections::BTreeSet<&str> = mine.iter().map(|r| r[col(&sh, "advice")].as_str()).collect();
    assert!(advice.contains("sound") && advice.iter().all(|a| *a == "sound" || *a == "none"), "{advice:?}");
    assert!(mine.iter().any(|r| r[col(&sh, "advice")] == "sound" && !r[col(&sh, "advice_forbidden")].is_empty()));
    assert!(srows.iter().any(|r| r[col(&sh, "advice")] == "light" && !r[col(&sh, "advice_forbidden")].is_empty()));
    // The researcher page's analysis and plots take the new conditions too.
    let a = r.get("/api/researcher/analysis").await.unwrap().json();
    assert_eq!((a["finished"].as_u64(), a["ready"].as_bool()), (Some(6), Some(true)), "{a}");
    let n = a["analysis"]["n_per_condition"].as_object().unwrap();
    assert_eq!(n.keys().map(String::as_str).collect::<Vec<_>>(), ["LeastLimiting", "Light", "Sound"]);
    let plots = a["plots"].as_array().unwrap();
    assert!(plots.iter().all(|p| p["svg"].as_str().is_some_and(|s| s.contains("Light") && s.contains("Sound"))));
}
