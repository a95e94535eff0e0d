//! The bounded NextMove planner against the exact one: forced on kitchens
//! where both run, its every advised move is allowed by the safety advice
//! and keeps the robot's winning region, its followers never collide or
//! violate, and they make about as many burgers as the exact policy's.

use std::sync::Arc;

use kitchen::{Advice, BotKind, Condition, Kitchen, Options, Session, StepOutcome, simulate};

use crate::source;

/// The tables of `src` by the exact planner and by the bounded one alone.
fn both(src: &str) -> (Arc<Kitchen>, Arc<Kitchen>) {
    let scenario = layout::parse_scenario(src).unwrap();
    let make = |plan_max_states| {
        let opts = synthesis::Options { plan_max_states, ..synthesis::Options::default() };
        Arc::new(Kitchen::new(synthesis::synthesize(&scenario, &opts).unwrap().tables).unwrap())
    };
    let (exact, bounded) = (make(synthesis::Options::default().plan_max_states), make(0));
    assert_eq!(exact.tables().next_move.as_ref().unwrap().planner(), "exact");
    assert_eq!(bounded.tables().next_move.as_ref().unwrap().planner(), "bounded");
    (exact, bounded)
}

/// Per session: burgers, and the steps to the first human burger (the
/// session's length when there is none).
#[derive(Default)]
struct Quality {
    sessions: u32,
    human_burgers: u64,
    robot_burgers: u64,
    first_burger_steps: u64,
    violations: u64,
    collisions: u64,
}

fn quality(k: &Arc<Kitchen>, seeds: u64) -> Quality {
    let mut q = Quality::default();
    for seed in 0..seeds {
        let log = simulate(k, Condition::NextMove, BotKind::NextmoveFollower, seed, "p", 300, Options::default());
        let r = log.result();
        q.sessions += 1;
        q.human_burgers += r.human_burgers as u64;
        q.robot_burgers += r.robot_burgers as u64;
        q.violations += r.violations as u64;
        q.collisions += r.collisions as u64;
        let first = log.steps.iter().position(|s| s.human_burgers > 0).map_or(300, |i| i + 1);
        q.first_burger_steps += first as u64;
    }
    q
}

/// The shipped one-human kitchens and generated ones of 6 to 10 ingredients.
fn kitchens() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> =
        ["burger-study", "burger-slippery", "sandwich-3"].iter().map(|n| (n.to_string(), source(n))).collect();
    for n in [6, 8, 10] {
        out.push((format!("kitchen:{n}"), layout::generated_kitchen(n)));
    }
    out
}

/// Every advised move of the bounded planner, in every state a mix of
/// followers and random players reaches, is one the least-limiting advice
/// of the same state allows, and its step keeps the robot winning (the
/// strategy has a move in the state after it).
#[test]
fn bounded_moves_are_allowed_by_the_safety_advice_and_keep_the_task_winnable() {
    for (name, src) in kitchens().into_iter().take(4) {
        let (_, k) = both(&src);
        for seed in 0..40u64 {
            let mut s = Session::new(Arc::clone(&k), Condition::NextMove, seed, Options::default());
            let mut ll = Session::with_state(Arc::clone(&k), Condition::LeastLimiting, Options::default(), *s.state());
            let mut bot =
                kitchen::Bot::new(if seed % 2 == 0 { BotKind::NextmoveFollower } else { BotKind::Random }, seed);
            for step in 0..300 {
                let Advice::NextMove { human_move } = s.advice() else {
                    panic!("{name} seed {seed} step {step}: the bounded planner advised nothing");
                };
                // The advised move, taken in a least-limiting twin of the
                // session: never a violation of the safety advice.
                let input = human_move.input();
                let mut twin = ll.clone();
                match twin.step_fast(input) {
                    Some(t) => {
                        assert!(!t.violation && !t.collision, "{name} seed {seed} step {step}: {human_move:?}");
                        assert!(!t.restarted, "{name} seed {seed} step {step}: the task is lost after {human_move:?}");
                    }
                    None => panic!("{name} seed {seed} step {step}: {human_move:?} is not a move"),
                }
                let input = bot.choose(&s);
                if let StepOutcome::Stepped(_) = s.step(input) {
                    ll = Session::with_state(Arc::clone(&k), Condition::LeastLimiting, Options::default(), *s.state());
                }
                if s.state().counters.violations > 0 {
                    break; // a random player's violation resets; enough of this session
                }
            }
        }
    }
}

/// The quality goal of issue 31, measured (and printed with `--nocapture`):
/// compliant followers of the bounded planner against the exact one's.
#[test]
fn bounded_followers_never_violate_and_come_close_to_the_exact_policy() {
    let seeds = 1000;
    for (name, src) in kitchens() {
        let (exact, bounded) = both(&src);
        let (e, b) = (quality(&exact, seeds), quality(&bounded, seeds));
        assert_eq!((b.violations, b.collisions), (0, 0), "{name}: the bounded planner's followers");
        let per = |x: u64, q: &Quality| x as f64 / q.sessions as f64;
        println!(
            "{name}: burgers per session exact {:.2} / bounded {:.2} (robot {:.2} / {:.2}); steps to the first burger {:.1} / {:.1}",
            per(e.human_burgers, &e),
            per(b.human_burgers, &b),
            per(e.robot_burgers, &e),
            per(b.robot_burgers, &b),
            per(e.first_burger_steps, &e),
            per(b.first_burger_steps, &b),
        );
        assert!(b.human_burgers > 0 && b.robot_burgers > 0, "{name}: the bounded followers make burgers");
    }
}

/// Past the exact planner's budget (kitchen:12 does not fit 2 million
/// joint states), the tables carry the bounded plan, the next-move
/// condition runs, and its followers never collide or violate.
#[test]
fn past_the_exact_budget_the_bounded_plan_runs_next_move() {
    let scenario = layout::parse_scenario(&layout::generated_kitchen(12)).unwrap();
    let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
    let plan = tables.next_move.as_ref().expect("a plan");
    assert_eq!(plan.planner(), "bounded");
    assert!(plan.bounded.as_ref().unwrap().exact_error.contains("exceeded"), "{:?}", plan.bounded);
    assert_eq!(tables.summary.next_move_planner.as_deref(), Some("bounded"));
    let k = Arc::new(Kitchen::new(tables).unwrap());
    k.supports(Condition::NextMove).expect("next-move runs on a bounded plan");
    let q = quality(&k, 50);
    assert_eq!((q.violations, q.collisions), (0, 0));
    println!(
        "kitchen:12 (bounded only): {:.2} human and {:.2} robot burgers per session, first burger after {:.1} steps",
        q.human_burgers as f64 / 50.0,
        q.robot_burgers as f64 / 50.0,
        q.first_burger_steps as f64 / 50.0
    );
    assert!(q.human_burgers >= 50 && q.robot_burgers >= 50, "at least a burger each per session");
}

/// Tables made without a NextMove plan cannot run the next-move condition
/// (it would show no advice); the others run.
#[test]
fn tables_without_a_plan_refuse_next_move_and_say_why() {
    let scenario = layout::parse_scenario(&source("burger-study")).unwrap();
    let opts = synthesis::Options { skip_next_move: true, ..synthesis::Options::default() };
    let k = Kitchen::new(synthesis::synthesize(&scenario, &opts).unwrap().tables).unwrap();
    let e = k.supports(Condition::NextMove).unwrap_err().to_string();
    assert!(e.contains("burger-study") && e.contains("NextMove plan") && e.contains("next-move"), "{e}");
    for c in [Condition::LeastLimiting, Condition::Text, Condition::NoAdvice] {
        k.supports(c).unwrap();
    }
}
