//! Criterion benchmarks: one simulated 120-second study session (300 steps)
//! per condition, and as a same-run baseline the bare step function driven
//! by a fixed input script (no bot, no log keeping); and two humans in
//! `burger-duo`: a 300-step session with its log, without it (what
//! `adviser simulate` runs without `--logs`), and the one-human study
//! session run as a crowd of one (the same steps as `Session`, a same-run
//! baseline of the crowd's overhead); and NextMove sessions on the exact
//! and the bounded planner's tables, kitchen:4 to kitchen:12.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_main};
use kitchen::{BotKind, Condition, Kitchen, Options, Session, simulate};
use layout::{Dir, HumanInput};

fn kitchen() -> Arc<Kitchen> {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml"))
        .expect("study scenario");
    let scenario = layout::parse_scenario(&src).expect("valid");
    Arc::new(
        Kitchen::new(synthesis::synthesize(&scenario, &synthesis::Options::default()).expect("synth").tables)
            .expect("kitchen"),
    )
}

fn sessions(c: &mut Criterion) {
    let k = kitchen();
    let mut g = c.benchmark_group("session_300_steps");
    for (cond, bot) in [
        (Condition::LeastLimiting, BotKind::Compliant),
        (Condition::NextMove, BotKind::NextmoveFollower),
        (Condition::NoAdvice, BotKind::Ignorer),
    ] {
        let mut seed = 0u64;
        g.bench_function(format!("{cond}/{bot}"), |b| {
            b.iter(|| {
                seed += 1;
                simulate(&k, cond, bot, black_box(seed), "1", 300, Options::default()).steps.len()
            })
        });
    }
    let script = [HumanInput::Key(Dir::Down), HumanInput::Key(Dir::Down), HumanInput::None, HumanInput::Key(Dir::Left)];
    g.bench_function("bare_steps", |b| {
        b.iter(|| {
            let mut s = Session::new(k.clone(), Condition::LeastLimiting, 1, Options::default());
            let mut n = 0;
            for i in 0..300 {
                if let kitchen::StepOutcome::Stepped(r) = s.step(black_box(script[i % script.len()])) {
                    n += r.index;
                }
            }
            n
        })
    });
    g.finish();
}

fn crowd_of(name: &str, one: bool) -> Arc<kitchen::Crowd> {
    let path = format!("{}/../../assets/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let scenario = layout::parse_scenario(&std::fs::read_to_string(path).expect("scenario")).expect("valid");
    let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).expect("synth").tables;
    assert_eq!(tables.humans.is_none(), one);
    Arc::new(kitchen::Crowd::new(Arc::new(Kitchen::with_humans(tables).expect("kitchen"))).expect("crowd"))
}

fn crowds(c: &mut Criterion) {
    use kitchen::crowd::{CrowdOptions, Priority, simulate_crowd, simulate_crowd_results};
    let duo = crowd_of("burger-duo", false);
    let study = crowd_of("burger-study", true);
    let ids = vec!["1".to_string(), "2".to_string()];
    let opts = CrowdOptions { priority: Priority::Nearest, ..CrowdOptions::default() };
    let mut g = c.benchmark_group("crowd_300_steps");
    let mut seed = 0u64;
    g.bench_function("duo/compliant/log", |b| {
        b.iter(|| {
            seed += 1;
            let log = simulate_crowd(
                &duo,
                Condition::LeastLimiting,
                &[BotKind::Compliant],
                black_box(seed),
                "s",
                &ids,
                300,
                opts,
            );
            log.expect("session").steps.len()
        })
    });
    // Without records; next moves for two humans plan the walks together at every step.
    for (name, condition, bot) in [
        ("duo/compliant/results", Condition::LeastLimiting, BotKind::Compliant),
        ("duo/nextmove-follower/results", Condition::NextMove, BotKind::NextmoveFollower),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                seed += 1;
                let r = simulate_crowd_results(&duo, condition, &[bot], black_box(seed), "s", &ids, 300, opts);
                r.expect("session").len()
            })
        });
    }
    g.bench_function("study_as_a_crowd_of_one/compliant/log", |b| {
        b.iter(|| {
            seed += 1;
            let log = simulate_crowd(
                &study,
                Condition::LeastLimiting,
                &[BotKind::Compliant],
                black_box(seed),
                "s",
                &ids[..1],
                300,
                CrowdOptions::default(),
            );
            log.expect("session").steps.len()
        })
    });
    g.finish();
}

/// NextMove followers' 300-step sessions on the exact policy's tables and
/// on the bounded planner's (which decides each move as the session steps),
/// over generated kitchens of 4 to 10 ingredients, and 12 (bounded only:
/// past the exact budget).
fn planners(c: &mut Criterion) {
    let mut g = c.benchmark_group("next_move_planner_300_steps");
    for n in [4, 6, 8, 10, 12] {
        let scenario = layout::parse_scenario(&layout::generated_kitchen(n)).expect("valid");
        for (name, budget) in [("exact", synthesis::Options::default().plan_max_states), ("bounded", 0)] {
            let opts = synthesis::Options { plan_max_states: budget, ..synthesis::Options::default() };
            let tables = synthesis::synthesize(&scenario, &opts).expect("synth").tables;
            if tables.next_move.as_ref().map(|p| p.planner()) != Some(name) {
                continue; // kitchen:12 has no exact plan within the budget
            }
            let k = Arc::new(Kitchen::new(tables).expect("kitchen"));
            let mut seed = 0u64;
            g.bench_function(format!("{name}/kitchen:{n}"), |b| {
                b.iter(|| {
                    seed += 1;
                    let log = simulate(
                        &k,
                        Condition::NextMove,
                        BotKind::NextmoveFollower,
                        seed,
                        "1",
                        300,
                        Options::default(),
                    );
                    log.steps.len()
                })
            });
        }
    }
    g.finish();
}

mod group {
    //! The benchmark group (a module so that the generated function may go undocumented).
    #![allow(missing_docs)]
    use criterion::criterion_group;
    criterion_group!(benches, super::sessions, super::crowds, super::planners);
}

criterion_main!(group::benches);
