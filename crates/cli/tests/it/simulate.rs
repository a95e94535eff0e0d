//! `adviser simulate` and `adviser replay`.

use crate::adviser;

fn scenario(name: &str) -> String {
    format!("{}/../../assets/scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("adviser-sim-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn simulate_json_csv_and_logs_then_replay_them() {
    let dir = tmp("run");
    let csv = dir.join("rows.csv");
    let logs = dir.join("logs");
    let study = scenario("burger-study.toml");
    let args = [
        "simulate",
        "--scenario",
        &study,
        "--condition",
        "least-limiting",
        "--bot",
        "compliant",
        "--participants",
        "4",
        "--seed",
        "9",
        "--duration-steps",
        "120",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--logs",
        logs.to_str().unwrap(),
    ];
    let o = adviser(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    let rows = v["participants"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        for k in ["participant_id", "adviser_mode", "steps_taken", "safety_violated", "human_burgers", "robot_burgers"]
        {
            assert!(!r[k].is_null(), "{k}");
        }
        assert_eq!(r["steps_taken"], 120);
        assert_eq!(r["safety_violated"], 0);
        assert_eq!(r["participant_id"].as_str().unwrap().len(), 6);
    }
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with("participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,"));
    assert_eq!(header.lines().count(), 5);
    // Same seed, same output.
    let again = adviser(&args);
    assert_eq!(again.stdout, o.stdout);
    // Every log replays.
    let mut n = 0;
    for e in std::fs::read_dir(&logs).unwrap() {
        let p = e.unwrap().path();
        let o = adviser(&["replay", p.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        assert_eq!(v["ok"], true);
        assert_eq!(v["report"]["steps"], 120);
        n += 1;
    }
    assert_eq!(n, 4);
    // A tampered log fails at its step with exit code 2, naming the step and the field.
    let p = std::fs::read_dir(&logs).unwrap().next().unwrap().unwrap().path();
    let src = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    lines[31] = lines[31].replacen("\"human_burgers\":", "\"human_burgers\":7", 1);
    std::fs::write(&p, lines.join("\n")).unwrap();
    let o = adviser(&["replay", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("step 30") && err.contains("human_burgers"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_arguments_and_malformed_logs() {
    let study = scenario("burger-study.toml");
    let o = adviser(&["simulate", "--scenario", &study, "--condition", "LeastLimiting", "--bot", "compliant"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("least-limiting"), "{}", text(&o.stderr));
    let o = adviser(&["simulate", "--scenario", &study, "--condition", "no-advice", "--bot", "compliance=2"]);
    assert_eq!(o.status.code(), Some(2));
    let o =
        adviser(&["simulate", "--scenario", &scenario("door-mdp.toml"), "--condition", "no-advice", "--bot", "random"]);
    assert_eq!(o.status.code(), Some(2), "explicit MDPs have no kitchen");
    assert!(text(&o.stderr).contains("no kitchen"), "{}", text(&o.stderr));
    let dir = tmp("bad");
    let p = dir.join("bad.jsonl");
    std::fs::write(&p, "{\"format\":\"adviser-log\"}\n").unwrap();
    let o = adviser(&["replay", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("line 1"), "{}", text(&o.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn text_condition_simulates_and_replays_with_sentences_in_the_log() {
    let dir = tmp("text");
    let logs = dir.join("logs");
    let study = scenario("burger-study.toml");
    let o = adviser(&[
        "simulate",
        "--scenario",
        &study,
        "--condition",
        "text",
        "--bot",
        "compliant",
        "--participants",
        "2",
        "--json",
        "--logs",
        logs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    for r in v["participants"].as_array().unwrap() {
        assert_eq!(r["adviser_mode"], "Text");
        assert_eq!(r["safety_violated"], 0);
    }
    for e in std::fs::read_dir(&logs).unwrap() {
        let p = e.unwrap().path();
        let log = std::fs::read_to_string(&p).unwrap();
        assert!(log.contains(r#""kind":"text""#) && log.contains("Please don't reach into the"), "{}", &log[..400]);
        let o = adviser(&["replay", p.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        // A changed sentence is a mismatch.
        std::fs::write(&p, log.replacen("Please don't", "Please do", 1)).unwrap();
        let o = adviser(&["replay", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
        assert!(text(&o.stderr).contains("advice"), "{}", text(&o.stderr));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn two_humans_simulate_with_a_bot_each_and_their_logs_replay() {
    let dir = tmp("duo");
    let logs = dir.join("logs");
    let csv = dir.join("rows.csv");
    let duo = scenario("burger-duo.toml");
    let base = ["simulate", "--scenario", &duo, "--condition", "least-limiting", "--participants", "3", "--seed", "4"];
    let mut args = base.to_vec();
    args.extend(["--bot", "compliant,random", "--priority", "nearest", "--duty", "nearest", "--json", "--csv"]);
    args.extend([csv.to_str().unwrap(), "--logs", logs.to_str().unwrap()]);
    let o = adviser(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    let rows = v["participants"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "a row per human and session");
    for pair in rows.chunks(2) {
        assert_eq!(pair[0]["session_id"], pair[1]["session_id"]);
        assert_eq!((pair[0]["human"].as_u64(), pair[1]["human"].as_u64()), (Some(1), Some(2)));
        assert_eq!((pair[0]["bot"].as_str(), pair[1]["bot"].as_str()), (Some("compliant"), Some("random")));
        assert_eq!(pair[0]["safety_violated"], 0, "the compliant human never violates");
    }
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with("session_id,human,participant_id,adviser_mode,"), "{header}");
    // Without logs the rows are the same (the run keeps no step records).
    let mut quiet = base.to_vec();
    quiet.extend(["--bot", "compliant,random", "--priority", "nearest", "--duty", "nearest", "--json"]);
    let q = adviser(&quiet);
    assert_eq!(text(&q.stdout), text(&o.stdout));
    // Every log replays; a changed one is refused with exit 2.
    let mut n = 0;
    for e in std::fs::read_dir(&logs).unwrap() {
        let p = e.unwrap().path();
        let r = adviser(&["replay", p.to_str().unwrap(), "--json"]);
        assert!(r.status.success(), "{}", text(&r.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&r.stdout)).unwrap();
        assert_eq!(v["report"]["humans"].as_array().unwrap().len(), 2);
        n += 1;
        let log = std::fs::read_to_string(&p).unwrap();
        let bad = dir.join("bad.jsonl");
        std::fs::write(&bad, log.replacen("\"reset\":false", "\"reset\":true", 1)).unwrap();
        let r = adviser(&["replay", bad.to_str().unwrap()]);
        assert_eq!(r.status.code(), Some(2), "{}", text(&r.stderr));
        assert!(text(&r.stderr).contains("`reset` differs"), "{}", text(&r.stderr));
    }
    assert_eq!(n, 3);
}

#[test]
fn two_human_options_are_checked() {
    let duo = scenario("burger-duo.toml");
    let study = scenario("burger-study.toml");
    for (sc, extra, says) in [
        (&duo, vec!["--bot", "compliant,random,ignorer"], "3 bots for 2 humans"),
        (&duo, vec!["--bot", "compliant", "--priority", "loudest"], "unknown --priority"),
        (&duo, vec!["--bot", "compliant", "--duty", "all"], "unknown --duty"),
        (&duo, vec!["--bot", "compliant", "--priority", "fixed:5"], "split order 5"),
        (&study, vec!["--bot", "compliant,random"], "several humans"),
    ] {
        let mut args = vec!["simulate", "--scenario", sc, "--condition", "least-limiting"];
        args.extend(extra);
        let o = adviser(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(text(&o.stderr).contains(says), "{args:?}: {}", text(&o.stderr));
    }
    let o =
        adviser(&["simulate", "--scenario", &duo, "--condition", "next-move", "--bot", "compliant", "--duty", "every"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("next moves ask one human"), "{}", text(&o.stderr));
}

#[test]
fn two_humans_follow_their_next_moves_under_every_priority_and_their_logs_replay() {
    let dir = tmp("duo-next");
    let duo = scenario("burger-duo.toml");
    for priority in ["fixed", "fixed:1", "alternate", "nearest"] {
        let logs = dir.join(priority.replace(':', "-"));
        std::fs::create_dir_all(&logs).unwrap();
        let o = adviser(&[
            "simulate",
            "--scenario",
            &duo,
            "--condition",
            "next-move",
            "--bot",
            "nextmove-follower",
            "--participants",
            "4",
            "--seed",
            "9",
            "--priority",
            priority,
            "--json",
            "--logs",
            logs.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{priority}: {}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        let rows = v["participants"].as_array().unwrap();
        assert_eq!(rows.len(), 8);
        for r in rows {
            assert_eq!(
                (r["safety_violated"].as_u64(), r["collisions"].as_u64()),
                (Some(0), Some(0)),
                "{priority}: {r}"
            );
            assert_eq!((r["adviser_mode"].as_str(), r["duty"].as_str()), (Some("NextMove"), Some("nearest")));
            assert_eq!(r["advice_shown"], r["advice_followed"], "{priority}: followers follow");
        }
        assert!(rows.iter().any(|r| r["human_burgers"].as_u64() > Some(0)), "{priority}");
        for e in std::fs::read_dir(&logs).unwrap() {
            let p = e.unwrap().path();
            let r = adviser(&["replay", p.to_str().unwrap()]);
            assert!(r.status.success(), "{priority}: {}", text(&r.stderr));
        }
    }
}

/// Guards the next-move condition against tables without a NextMove plan:
/// `adviser simulate` ran such sessions with no advice at all.
#[test]
fn next_move_on_tables_without_a_plan_is_bad_input() {
    let dir = tmp("no-plan");
    let tables = dir.join("no-plan.json");
    let study = scenario("burger-study.toml");
    let o = adviser(&["synth", &study, "--no-next-move", "-o", tables.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = |condition: &str| {
        adviser(&[
            "simulate",
            "--scenario",
            &study,
            "--tables",
            tables.to_str().unwrap(),
            "--condition",
            condition,
            "--bot",
            "compliant",
            "--duration-steps",
            "20",
        ])
    };
    let o = run("next-move");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("NextMove plan") && err.contains("next-move") && err.contains("burger-study"), "{err}");
    assert!(run("least-limiting").status.success(), "least-limiting needs no plan");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_in_german_logs_german_sentences_that_replay() {
    let dir = tmp("german");
    let logs = dir.join("logs");
    let study = scenario("burger-study.toml");
    let run = |lang: &str| {
        adviser(&[
            "simulate",
            "--scenario",
            &study,
            "--condition",
            "text",
            "--bot",
            "compliant",
            "--participants",
            "1",
            "--participant-id",
            "p1",
            "--duration-steps",
            "60",
            "--language",
            lang,
            "--logs",
            logs.to_str().unwrap(),
        ])
    };
    let o = run("de");
    assert!(o.status.success(), "{}", text(&o.stderr));
    let log = logs.join("p1.jsonl");
    let src = std::fs::read_to_string(&log).unwrap();
    assert!(src.lines().next().unwrap().contains("\"language\":\"de\""), "{src}");
    assert!(src.contains("\"sentence\":\"Bitte"), "German sentences");
    let o = adviser(&["replay", log.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = run("sv");
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--language: unknown language `sv`"), "{}", text(&o.stderr));
}
