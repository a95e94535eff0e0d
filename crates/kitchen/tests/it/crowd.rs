//! Several humans: a crowd of one steps exactly like the one-human session
//! (the oracle of the lockstep rules, the split advice and the counting),
//! and two-human sessions are deterministic, replay, respect their advice
//! and refuse what they cannot run.

use std::sync::{Arc, OnceLock};

use kitchen::crowd::{
    Crowd, CrowdBot, CrowdOptions, CrowdOutcome, CrowdSession, Duty, Priority, replay_crowd, simulate_central,
    simulate_crowd, simulate_crowd_results,
};
use kitchen::{Advice, Bot, BotKind, Condition, CrowdLog, Kitchen, Session, StepOutcome};

use crate::{sandwich, slippery, study};

fn crowd_of(k: &Arc<Kitchen>) -> Arc<Crowd> {
    let tables = k.tables().clone();
    Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap())
}

/// The two-human kitchen, synthesized once per test binary.
fn duo() -> Arc<Crowd> {
    static K: OnceLock<Arc<Crowd>> = OnceLock::new();
    K.get_or_init(|| {
        let src = crate::source("burger-duo");
        let tables = synthesis::synthesize(&layout::parse_scenario(&src).unwrap(), &synthesis::Options::default())
            .unwrap()
            .tables;
        assert!(Kitchen::new(tables.clone()).is_err(), "a one-human kitchen refuses two humans");
        Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap())
    })
    .clone()
}

#[test]
fn a_crowd_of_one_steps_exactly_like_the_one_human_session() {
    let bots = [BotKind::Compliant, BotKind::Random, BotKind::Ignorer, BotKind::Compliance(0.5)];
    let mut compared = 0;
    for (name, k) in [("study", study()), ("slippery", slippery()), ("sandwich", sandwich())] {
        let crowd = crowd_of(&k);
        for condition in
            [Condition::NoAdvice, Condition::LeastLimiting, Condition::Text, Condition::Light, Condition::Sound]
        {
            for &kind in &bots {
                for seed in 0..4u64 {
                    let what = format!("{name} {condition:?} {kind} seed {seed}");
                    let mut one = Session::new(k.clone(), condition, seed, kitchen::Options::default());
                    let mut bot = Bot::new(kind, seed);
                    let mut many = CrowdSession::new(crowd.clone(), condition, seed, CrowdOptions::default()).unwrap();
                    let mut cbot = CrowdBot::new(kind, 0, seed);
                    for step in 0..300 {
                        let input = bot.choose(&one);
                        assert_eq!(cbot.choose(&many), input, "{what}: step {step}: the bots choose alike");
                        let a = match one.step(input) {
                            StepOutcome::Stepped(r) => r,
                            StepOutcome::Ignored => {
                                assert_eq!(many.step(&[input]), CrowdOutcome::Ignored, "{what}");
                                continue;
                            }
                        };
                        let CrowdOutcome::Stepped(b) = many.step(&[input]) else { panic!("{what}: step {step}") };
                        let at = format!("{what}: step {step}");
                        assert_eq!(b.human_moves, vec![a.human_move], "{at}");
                        assert_eq!(b.humans, vec![a.human], "{at}");
                        assert_eq!(
                            (b.robot, b.robot_pose, &b.robot_move),
                            (a.robot, a.robot_pose, &a.robot_move),
                            "{at}"
                        );
                        assert_eq!((&b.valuation, b.dfa), (&a.valuation, a.dfa), "{at}");
                        assert_eq!(b.advice, vec![a.advice.clone()], "{at}");
                        assert_eq!(b.followed, vec![a.followed], "{at}");
                        assert_eq!(
                            (b.collisions[0], b.violations[0], b.reset),
                            (a.collision, a.violation, a.reset),
                            "{at}"
                        );
                        assert_eq!(b.human_inventories, vec![a.human_inventory.clone()], "{at}");
                        assert_eq!(b.robot_inventory, a.robot_inventory, "{at}");
                        assert_eq!((b.human_burgers[0], b.robot_burgers), (a.human_burgers, a.robot_burgers), "{at}");
                        let (s, t) = (one.state(), many.state());
                        assert_eq!((s.rng, s.phase, s.fading), (t.rng, t.phase, t.fading), "{at}");
                        compared += 1;
                    }
                }
            }
        }
    }
    assert!(compared > 40_000, "{compared}");
}

#[test]
fn two_compliant_humans_never_violate_and_both_make_burgers() {
    let crowd = duo();
    for condition in [Condition::LeastLimiting, Condition::Text] {
        for priority in
            [Priority::Fixed { order: 0 }, Priority::Fixed { order: 1 }, Priority::Alternate, Priority::Nearest]
        {
            for duty in [Duty::Every, Duty::Nearest] {
                let opts = CrowdOptions { priority, duty, ..CrowdOptions::default() };
                for seed in 0..6 {
                    let ids = vec!["100001".to_string(), "100002".to_string()];
                    let log =
                        simulate_crowd(&crowd, condition, &[BotKind::Compliant], seed, "s1", &ids, 300, opts).unwrap();
                    let what = format!("{condition:?} {priority:?} {duty:?} seed {seed}");
                    let results = replay_crowd(&crowd, &log).unwrap_or_else(|e| panic!("{what}: {e}"));
                    assert_eq!(results.len(), 2);
                    for r in &results {
                        assert_eq!((r.violations, r.collisions), (0, 0), "{what}: {r:?}");
                    }
                    // A fixed priority keeps the second human out of the
                    // lettuce for good (the cost of that split); rotating or
                    // nearest-first priorities let both make burgers.
                    match priority {
                        Priority::Fixed { order } => {
                            let first = if order == 0 { 0 } else { 1 };
                            assert!(results[first].burgers > 0, "{what}: {results:?}");
                            assert_eq!(results[1 - first].burgers, 0, "{what}: {results:?}");
                        }
                        _ => assert!(results.iter().all(|r| r.burgers > 0), "{what}: {results:?}"),
                    }
                    assert!(results[0].robot_burgers > 0, "{what}");
                    assert!(log.steps.iter().all(|s| s.advice.len() == 2));
                }
            }
        }
    }
}

#[test]
fn a_two_human_log_is_deterministic_replays_and_catches_tampering() {
    let crowd = duo();
    let ids = vec!["100001".to_string(), "100002".to_string()];
    let bots = [BotKind::Compliant, BotKind::Random];
    let a =
        simulate_crowd(&crowd, Condition::LeastLimiting, &bots, 9, "s9", &ids, 300, CrowdOptions::default()).unwrap();
    let b =
        simulate_crowd(&crowd, Condition::LeastLimiting, &bots, 9, "s9", &ids, 300, CrowdOptions::default()).unwrap();
    let text = a.to_jsonl();
    assert_eq!(text, b.to_jsonl(), "same input, byte-identical log");
    let back = CrowdLog::from_jsonl(&text).unwrap();
    assert_eq!(back, a);
    assert!(CrowdLog::is_crowd_log(&text));
    let results = replay_crowd(&crowd, &back).unwrap();
    // The random human violates and collides now and then; violations reset everyone.
    assert!(results[1].violations > 0 && a.steps.iter().any(|s| s.reset), "{results:?}");
    // Some step shows the humans different advice (the split is per human).
    assert!(a.steps.iter().any(|s| s.advice[0] != s.advice[1]));
    // A changed input or record is caught, naming the field.
    let line = text.lines().nth(5).unwrap();
    let changed = line.replacen("\"robot_burgers\":", "\"robot_burgers\":1", 1);
    let tampered = text.replacen(line, &changed, 1);
    let err = replay_crowd(&crowd, &CrowdLog::from_jsonl(&tampered).unwrap()).unwrap_err();
    assert!(err.to_string().contains("robot_burgers"), "{err}");
}

#[test]
fn the_split_orders_show_the_lettuce_to_different_humans() {
    let crowd = duo();
    let mut seen = [false; 2];
    for order in 0..2u32 {
        let opts = CrowdOptions { priority: Priority::Fixed { order }, ..CrowdOptions::default() };
        let s = CrowdSession::new(crowd.clone(), Condition::LeastLimiting, 1, opts).unwrap();
        let advice = s.advice();
        // At the start (robot idle at its plate) only the lettuce is contested:
        // the human second in the order is told to keep out of it.
        let lettuce = |a: &Advice| matches!(a, Advice::LeastLimiting { forbidden, .. } if forbidden.contains(&"lettuce".to_string()));
        let second = 1 - order as usize;
        if lettuce(&advice[second]) && !lettuce(&advice[order as usize]) {
            seen[order as usize] = true;
        }
    }
    assert_eq!(seen, [true, true]);
}

#[test]
fn sessions_refuse_what_they_cannot_run() {
    let crowd = duo();
    // Tables made without a NextMove plan run no next-move session, and an
    // exact one-human policy runs in a one-human session only.
    let src = crate::source("burger-duo");
    let opts = synthesis::Options { skip_next_move: true, ..synthesis::Options::default() };
    let tables = synthesis::synthesize(&layout::parse_scenario(&src).unwrap(), &opts).unwrap().tables;
    let bare = Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap());
    let err = CrowdSession::new(bare, Condition::NextMove, 1, CrowdOptions::default()).unwrap_err();
    assert!(err.to_string().contains("burger-duo") && err.to_string().contains("skipped"), "{err}");
    let err = CrowdSession::new(crowd_of(&study()), Condition::NextMove, 1, CrowdOptions::default()).unwrap_err();
    assert!(err.to_string().contains("one-human session"), "{err}");
    let bad = CrowdOptions { priority: Priority::Fixed { order: 7 }, ..CrowdOptions::default() };
    let err = CrowdSession::new(crowd.clone(), Condition::LeastLimiting, 1, bad).unwrap_err();
    assert!(err.to_string().contains("order 7"), "{err}");
    // A wrong number of inputs is no step.
    let mut s = CrowdSession::new(crowd, Condition::LeastLimiting, 1, CrowdOptions::default()).unwrap();
    assert_eq!(s.step(&[layout::HumanInput::Wait]), CrowdOutcome::Ignored);
    assert_eq!(s.state().steps, 0);
}

#[test]
fn results_without_a_log_equal_the_results_of_the_log() {
    let crowd = duo();
    let ids = vec!["100001".to_string(), "100002".to_string()];
    for condition in
        [Condition::NoAdvice, Condition::LeastLimiting, Condition::Text, Condition::Light, Condition::Sound]
    {
        for bots in
            [vec![BotKind::Compliant], vec![BotKind::Compliant, BotKind::Random], vec![BotKind::Compliance(0.7)]]
        {
            for priority in [Priority::Fixed { order: 0 }, Priority::Nearest] {
                let opts = CrowdOptions { priority, ..CrowdOptions::default() };
                for seed in 0..3 {
                    let log = simulate_crowd(&crowd, condition, &bots, seed, "s", &ids, 300, opts).unwrap();
                    let quiet = simulate_crowd_results(&crowd, condition, &bots, seed, "s", &ids, 300, opts).unwrap();
                    assert_eq!(log.results(), quiet, "{condition:?} {bots:?} {priority:?} {seed}");
                }
            }
        }
    }
}

#[test]
fn the_central_baseline_never_breaks_the_joint_assumption() {
    let crowd = duo();
    let ids = vec!["100001".to_string(), "100002".to_string()];
    for seed in 0..8 {
        let log =
            simulate_central(&crowd, &[BotKind::Compliant], seed, "c", &ids, 300, CrowdOptions::default()).unwrap();
        let results = replay_crowd(&crowd, &log).unwrap();
        assert!(results.iter().all(|r| r.violations == 0 && r.collisions == 0 && r.burgers > 0), "{results:?}");
    }
}
