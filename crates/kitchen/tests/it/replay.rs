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
