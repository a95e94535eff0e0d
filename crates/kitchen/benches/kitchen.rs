//! Criterion benchmarks: one simulated 120-second study session (300 steps)
//! per condition, and as a same-run baseline the bare step function driven
//! by a fixed input script (no bot, no log keeping).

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

mod group {
    //! The benchmark group (a module so that the generated function may go undocumented).
    #![allow(missing_docs)]
    use criterion::criterion_group;
    criterion_group!(benches, super::sessions);
}

criterion_main!(group::benches);
