//! The guarantee as the paper states it, on counts over many seeds with the
//! study's session length (300 steps of 400 ms in 120 s).

use kitchen::{BotKind, Condition, Options, simulate};

use crate::{sandwich, slippery, study, very_slippery};

const SEEDS: u64 = 1000;

#[test]
fn compliant_participants_never_violate_under_least_limiting_and_the_robot_delivers() {
    let opts = Options::default();
    for (name, k) in [("study", study()), ("slippery", slippery()), ("sandwich", sandwich())] {
        let (mut robot, mut human, mut helped) = (0u64, 0u64, 0u64);
        for seed in 0..SEEDS {
            let log = simulate(&k, Condition::LeastLimiting, BotKind::Compliant, seed, "p", opts.max_steps(), opts);
            let r = log.result();
            assert_eq!(r.steps_taken, 300, "{name} seed {seed}");
            assert_eq!(r.violations, 0, "{name} seed {seed}");
            assert_eq!(r.collisions, 0, "{name} seed {seed}");
            assert!(r.robot_burgers >= 2, "{name} seed {seed}: robot made {} burgers", r.robot_burgers);
            robot += r.robot_burgers as u64;
            human += r.human_burgers as u64;
            helped += log.steps.iter().filter(|s| matches!(&s.advice, kitchen::Advice::LeastLimiting { encouraged, .. } if !encouraged.is_empty())).count() as u64;
        }
        assert!(human > 0 && helped > 0, "{name}: {human} human burgers, {helped} help requests");
        let _ = robot;
    }
}

#[test]
fn next_move_followers_never_violate_in_any_kitchen_and_both_make_burgers() {
    let opts = Options::default();
    let kitchens = [
        ("study", study(), 12.0),
        ("slippery", slippery(), 10.0),
        ("sandwich", sandwich(), 12.0),
        ("very slippery", very_slippery(), 4.0),
    ];
    for (name, k, min_rate) in kitchens {
        let (mut human, mut robot, mut fewest, mut most) = (0u64, 0u64, u32::MAX, 0);
        for seed in 0..SEEDS {
            let r = simulate(&k, Condition::NextMove, BotKind::NextmoveFollower, seed, "p", 300, opts).result();
            assert_eq!((r.violations, r.collisions), (0, 0), "{name} seed {seed}");
            // The policy advises in every state a follower reaches, whatever the robot's outcomes.
            assert_eq!((r.advice_shown, r.advice_followed), (r.steps_taken, r.steps_taken), "{name} seed {seed}");
            assert!(r.human_burgers >= 1 && r.robot_burgers >= 1, "{name} seed {seed}: {r:?}");
            human += r.human_burgers as u64;
            robot += r.robot_burgers as u64;
            fewest = fewest.min(r.human_burgers);
            most = most.max(r.human_burgers);
        }
        // Burgers per 300-step session, human and robot (reported by `cargo test -- --nocapture`).
        let (h, r) = (human as f64 / SEEDS as f64, robot as f64 / SEEDS as f64);
        println!(
            "{name}: NextMove follower makes {h:.2} human ({fewest} to {most}) and {r:.2} robot burgers per 300 steps"
        );
        assert!(h >= min_rate && r >= min_rate, "{name}: {h} human, {r} robot burgers per session");
    }
}

#[test]
fn ignorers_without_advice_do_collide() {
    let opts = Options::default();
    let mut total = 0;
    let mut sessions_with = 0;
    for seed in 0..SEEDS {
        let r = simulate(&study(), Condition::NoAdvice, BotKind::Ignorer, seed, "p", 300, opts).result();
        assert_eq!(r.violations, r.collisions, "no-advice counts collisions");
        assert_eq!(r.advice_shown, 0);
        total += r.violations;
        sessions_with += u32::from(r.violations > 0);
    }
    assert!(total > SEEDS as u32 && sessions_with > SEEDS as u32 / 2, "{total} violations in {sessions_with} sessions");
}

#[test]
fn partial_compliance_sits_between() {
    let opts = Options::default();
    let v = |bot| -> u32 {
        (0..200)
            .map(|seed| simulate(&study(), Condition::LeastLimiting, bot, seed, "p", 300, opts).result().violations)
            .sum()
    };
    let (full, half, none) = (v(BotKind::Compliance(1.0)), v(BotKind::Compliance(0.5)), v(BotKind::Ignorer));
    assert_eq!(full, 0);
    assert!(half > 0 && half < none, "{full} {half} {none}");
}

#[test]
fn random_participants_run_and_are_deterministic() {
    let opts = Options::default();
    for c in Condition::ALL {
        let a = simulate(&study(), c, BotKind::Random, 42, "p", 300, opts);
        let b = simulate(&study(), c, BotKind::Random, 42, "p", 300, opts);
        assert_eq!(a.to_jsonl(), b.to_jsonl());
        assert_eq!(a.steps.len(), 300);
    }
}

#[test]
fn text_is_least_limiting_in_words_at_the_same_moments_and_counted_the_same() {
    let opts = Options::default();
    for (name, k) in [("study", study()), ("slippery", slippery()), ("sandwich", sandwich())] {
        let mut sentences = std::collections::BTreeSet::new();
        for seed in 0..200 {
            for bot in [BotKind::Compliant, BotKind::Compliance(0.5), BotKind::Ignorer] {
                let ll = simulate(&k, Condition::LeastLimiting, bot, seed, "p", 300, opts);
                let tx = simulate(&k, Condition::Text, bot, seed, "p", 300, opts);
                let (a, b) = (ll.result(), tx.result());
                assert_eq!(
                    (a.violations, a.collisions, a.advice_shown, a.advice_followed, a.human_burgers, a.robot_burgers),
                    (b.violations, b.collisions, b.advice_shown, b.advice_followed, b.human_burgers, b.robot_burgers),
                    "{name} seed {seed} {bot}"
                );
                for (x, y) in ll.steps.iter().zip(&tx.steps) {
                    assert_eq!(
                        (x.violation, x.followed, x.human, x.robot),
                        (y.violation, y.followed, y.human, y.robot)
                    );
                    match (&x.advice, &y.advice) {
                        (kitchen::Advice::None, kitchen::Advice::None) => {}
                        (
                            kitchen::Advice::LeastLimiting { forbidden, encouraged },
                            kitchen::Advice::Text { forbidden: f2, encouraged: e2, sentence },
                        ) => {
                            assert_eq!((forbidden, encouraged), (f2, e2));
                            assert!(!sentence.is_empty());
                            sentences.insert(sentence.clone());
                        }
                        other => panic!("{name}: {other:?}"),
                    }
                }
            }
        }
        let layout = k.layout();
        // Every sentence names the ingredients of its advice.
        for t in &layout.trays {
            let help = format!("Please come and help me with the {}.", t.ingredient);
            let dont = format!("Please don't reach into the {} tray now.", t.ingredient);
            if t.needs_help {
                assert!(sentences.contains(&help), "{name}: {sentences:?}");
            } else {
                assert!(sentences.contains(&dont), "{name}: {sentences:?}");
            }
        }
    }
}

#[test]
fn text_sentences_come_from_the_cubes_also_for_covers_of_several_trays() {
    // Near the bread the robot also forbids the cheese tray: a cover of two cubes.
    let src = crate::source("sandwich-3").replace(
        "G !(bread_r && bread_h) && G !(ham_r && ham_h)",
        "G !(bread_r && bread_h) && G !(ham_r && ham_h) && G !(bread_r && cheese_h)",
    );
    assert!(src.contains("G !(bread_r && cheese_h)"));
    let k = crate::build_from(&src);
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..50 {
        let log = simulate(&k, Condition::Text, BotKind::Compliant, seed, "p", 300, Options::default());
        assert_eq!(log.result().violations, 0);
        for s in &log.steps {
            if let kitchen::Advice::Text { sentence, .. } = &s.advice {
                seen.insert(sentence.clone());
            }
        }
    }
    assert!(seen.contains("Please don't reach into the bread tray or the cheese tray now."), "{seen:?}");
}
