//! Replay: simulator logs replay identically, an altered field is caught at
//! exactly its step, malformed logs name their line, and golden logs guard
//! the format.

use kitchen::{BotKind, Condition, Log, LogError, Options, replay, simulate};

use crate::{slippery, study};

#[test]
fn simulated_logs_replay_identically_in_every_condition() {
    for c in Condition::ALL {
        for bot in [BotKind::Compliant, BotKind::Ignorer, BotKind::Random, BotKind::NextmoveFollower] {
            for seed in 0..20 {
                let log = simulate(&study(), c, bot, seed, "100001", 300, Options::default());
                let text = log.to_jsonl();
                let back = Log::from_jsonl(&text).unwrap();
                assert_eq!(back, log);
                let report = replay(&study(), &back).unwrap_or_else(|e| panic!("{c} {bot} {seed}: {e}"));
                assert_eq!(report.steps, 300);
                assert_eq!(report.result, log.result());
            }
        }
    }
    // Stochastic robot outcomes replay too (the seed is in the header).
    let log = simulate(&slippery(), Condition::LeastLimiting, BotKind::Compliant, 5, "1", 300, Options::default());
    replay(&slippery(), &log).unwrap();
}

fn altered(log: &Log, step: usize, field: &str, value: serde_json::Value) -> Log {
    let mut v = serde_json::to_value(&log.steps[step]).unwrap();
    v[field] = value;
    let mut out = log.clone();
    out.steps[step] = serde_json::from_value(v).unwrap();
    out
}

#[test]
fn one_altered_field_is_rejected_at_exactly_that_step() {
    let log = simulate(&study(), Condition::LeastLimiting, BotKind::Compliant, 3, "1", 200, Options::default());
    let cases = [
        (17, "robot_burgers", serde_json::json!(99)),
        (50, "collision", serde_json::json!(true)),
        (120, "state_hash", serde_json::json!("0000000000000000")),
        (3, "human", serde_json::json!({"pos": {"x": 0, "y": 3}, "reach": null})),
        (199, "valuation", serde_json::json!(["patty_h"])),
    ];
    for (step, field, value) in cases {
        let bad = altered(&log, step, field, value);
        match replay(&study(), &bad) {
            Err(LogError::Divergence { step: s, field: f, .. }) => {
                assert_eq!((s as usize, f.as_str()), (step, field));
            }
            other => panic!("{field} at {step}: {other:?}"),
        }
    }
    // A changed input changes the whole step.
    let bad = altered(&log, 10, "input", serde_json::json!("wait"));
    assert!(matches!(replay(&study(), &bad), Err(LogError::Divergence { step: 10, .. })));
}

#[test]
fn tables_mismatch_and_malformed_logs() {
    let log = simulate(&study(), Condition::NoAdvice, BotKind::Ignorer, 1, "1", 30, Options::default());
    assert!(matches!(replay(&slippery(), &log), Err(LogError::TablesMismatch { .. })));
    let text = log.to_jsonl();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[5] = "{\"index\": 4, \"oops\": true}";
    match Log::from_jsonl(&lines.join("\n")) {
        Err(LogError::Malformed { line, .. }) => assert_eq!(line, 6),
        other => panic!("{other:?}"),
    }
    let mut lines: Vec<&str> = text.lines().collect();
    lines.remove(7);
    match Log::from_jsonl(&lines.join("\n")) {
        Err(LogError::Malformed { line, message }) => assert!(line == 8 && message.contains("index"), "{message}"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(Log::from_jsonl(""), Err(LogError::Empty)));
    assert!(matches!(Log::from_jsonl("not json"), Err(LogError::Malformed { line: 1, .. })));
    let other_version = text.replacen("\"version\":1", "\"version\":9", 1);
    assert!(matches!(Log::from_jsonl(&other_version), Err(LogError::Version(_, 9))));
}

fn golden(name: &str, log: &Log) {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let now = log.to_jsonl().replace(&kitchen::build_version(), "adviser-kitchen");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, &now).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    assert_eq!(now, want, "{name} changed; if intended, rerun with UPDATE_GOLDEN=1");
    // The golden file itself replays.
    let parsed = Log::from_jsonl(&want).unwrap();
    replay(&study(), &parsed).unwrap();
}

#[test]
fn golden_logs_guard_the_format() {
    golden(
        "least-limiting-compliant.jsonl",
        &simulate(&study(), Condition::LeastLimiting, BotKind::Compliant, 11, "424242", 60, Options::default()),
    );
    golden(
        "next-move-follower.jsonl",
        &simulate(&study(), Condition::NextMove, BotKind::NextmoveFollower, 11, "424243", 30, Options::default()),
    );
    golden(
        "no-advice-ignorer.jsonl",
        &simulate(&study(), Condition::NoAdvice, BotKind::Ignorer, 11, "424244", 60, Options::default()),
    );
}

#[test]
fn pauses_round_trip_and_are_checked_by_replay() {
    let kitchen = study();
    let mut log =
        kitchen::simulate(&kitchen, Condition::LeastLimiting, BotKind::Compliant, 3, "p", 40, Options::default());
    for (i, s) in log.steps.iter_mut().enumerate() {
        s.time_ms = Some(i as f64 * 400.0);
    }
    // Paused after step 10 for 2.5 s (hidden), and after step 20 for 0.75 s (focus lost).
    log.pauses = vec![
        kitchen::Pause {
            after_steps: 10,
            time_ms: 4000.0,
            reason: kitchen::PauseReason::Hidden,
            paused_ms: Some(2500.0),
        },
        kitchen::Pause { after_steps: 20, time_ms: 7700.0, reason: kitchen::PauseReason::Blur, paused_ms: Some(750.0) },
    ];
    let end = log.end.as_mut().unwrap();
    end.pauses = 2;
    end.paused_ms = 3250.0;
    let text = log.to_jsonl();
    assert!(text.contains("{\"pause\":{\"time_ms\":4000.0,\"reason\":\"hidden\"}}\n{\"resume\":{\"time_ms\":4000.0,\"paused_ms\":2500.0}}\n"));
    let back = Log::from_jsonl(&text).unwrap();
    assert_eq!(back, log);
    let rep = replay(&kitchen, &back).unwrap();
    assert_eq!((rep.result.pauses, rep.result.paused_ms), (2, 3250.0));
    // Broken pause structure is refused with the line.
    let lines: Vec<&str> = text.lines().collect();
    let bad = |ls: Vec<&str>| Log::from_jsonl(&(ls.join("\n") + "\n")).unwrap_err().to_string();
    // A step while paused (the resume line dropped).
    let mut ls = lines.clone();
    ls.remove(12);
    assert!(bad(ls).contains("while the game is paused"));
    // The end line's totals must match.
    let mut ls = lines.clone();
    let last = ls.len() - 1;
    let wrong = ls[last].replace("3250.0", "3000.0");
    ls[last] = &wrong;
    assert!(bad(ls).contains("pauses of 3000"));
    // A pause time before the last step.
    let mut ls = lines.clone();
    let early = ls[11].replace("4000.0", "100.0");
    ls[11] = &early;
    assert!(bad(ls).contains("before the previous"));
    // An in-memory log with a pause out of order fails replay too.
    let mut l2 = log.clone();
    l2.pauses[1].time_ms = 1.0;
    assert!(matches!(replay(&kitchen, &l2), Err(LogError::Malformed { .. })));
}

/// Guards stored studies: a log recorded with version 2 tables (the DFA as
/// cubes), given those tables, still replays with this build, and the old
/// tables step, advise and plan like the current ones of the same kitchen.
#[test]
fn a_log_recorded_with_version_2_tables_still_replays() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let src = std::fs::read_to_string(format!("{dir}/burger-study.tables-v2.json")).unwrap();
    let old = synthesis::Tables::from_json_as_written(&src).expect("version 2 tables load");
    assert_eq!(old.version, 2);
    assert_eq!(synthesis::Tables::from_json(&src).unwrap(), old, "and re-serialise to the same bytes");
    let now = study();
    let new = now.tables();
    assert_eq!(new.version, synthesis::tables::VERSION);
    assert_eq!((&old.advice, &old.strategy, &old.next_move), (&new.advice, &new.strategy, &new.next_move));
    assert_eq!(old.dfa.num_states(), new.dfa.num_states());
    for q in 0..new.dfa.num_states() as u32 {
        for letter in 0..1u64 << 12 {
            let l = letter.wrapping_mul(0x9e37_79b9) & ((1 << new.dfa.propositions.len()) - 1);
            assert_eq!(old.dfa.step(q, l), new.dfa.step(q, l), "state {q}, letter {l:#x}");
        }
    }
    let kitchen = std::sync::Arc::new(kitchen::Kitchen::new(old).expect("a kitchen from version 2 tables"));
    let text = std::fs::read_to_string(format!("{dir}/least-limiting-compliant.tables-v2.jsonl")).unwrap();
    let log = Log::from_jsonl(&text).unwrap();
    replay(&kitchen, &log).expect("the old log replays with its tables");
    // And not with today's tables: the hash pins the tables a log was played with.
    assert!(matches!(replay(&now, &log), Err(LogError::TablesMismatch { .. })));
}
