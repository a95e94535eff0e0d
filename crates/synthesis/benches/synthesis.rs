//! Criterion benchmarks: the study scenario end to end (scenario parse,
//! formula, DFA, product, safety, fairness, strategy, NextMove, tables JSON),
//! the same without the NextMove planner as a same-run baseline, the
//! two-human `burger-duo` (with its per-human split), a scaling
//! series of generated kitchens (`ADVISER_BENCH_MAX_N`, default 8), and the
//! kitchen family (`kitchen:N`, N = 4, 6, ..., `ADVISER_BENCH_FAMILY_MAX_N`,
//! default 16): the game's construction by the symbolic route against the
//! explicit one (its oracle, the same-run baseline, while 2^N valuations per
//! player-2 node stay affordable: N <= 10), and synthesis without NextMove.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_main};
use synthesis::{Options, synthesize};

fn end_to_end(src: &str, opts: &Options) -> usize {
    let scenario = layout::parse_scenario(src).expect("valid scenario");
    let out = synthesize(&scenario, opts).expect("synthesis");
    out.tables.to_json().len()
}

fn study(c: &mut Criterion) {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml"))
        .expect("study scenario");
    let mut g = c.benchmark_group("study");
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("end_to_end", |b| b.iter(|| end_to_end(black_box(&src), &Options::default())));
    let no_plan = Options { skip_next_move: true, ..Options::default() };
    g.bench_function("without_next_move", |b| b.iter(|| end_to_end(black_box(&src), &no_plan)));
    // Two humans in the study's kitchen: the same game size, plus the split
    // per human (against `without_next_move`, which a two-human kitchen skips too).
    let duo = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-duo.toml"))
        .expect("duo scenario");
    g.bench_function("burger_duo", |b| b.iter(|| end_to_end(black_box(&duo), &Options::default())));
    g.finish();
}

fn scaling(c: &mut Criterion) {
    let max_n: usize = std::env::var("ADVISER_BENCH_MAX_N").ok().and_then(|v| v.parse().ok()).unwrap_or(8);
    let mut g = c.benchmark_group("generated_kitchen");
    g.sample_size(10);
    for n in 3..=max_n.min(20) {
        let src = layout::generated_kitchen(n);
        g.bench_with_input(BenchmarkId::from_parameter(n), &src, |b, src| {
            b.iter(|| end_to_end(black_box(src), &Options::default()))
        });
    }
    g.finish();
}

fn family(c: &mut Criterion) {
    let max_n: usize = std::env::var("ADVISER_BENCH_FAMILY_MAX_N").ok().and_then(|v| v.parse().ok()).unwrap_or(16);
    let no_plan = Options { skip_next_move: true, ..Options::default() };
    let mut g = c.benchmark_group("kitchen_family");
    g.sample_size(10);
    for n in (4..=max_n.min(layout::family::MAX_INGREDIENTS)).step_by(2) {
        let src = layout::KitchenFamily::new(n, 1).expect("a family member").scenario();
        let out = synthesize(&layout::parse_scenario(&src).expect("valid"), &no_plan).expect("synthesis");
        let restarts: Vec<_> = out.game.roots[1..].iter().map(|r| out.game.p1[r.0 as usize].robot).collect();
        let (mdp, dfa, human) = (&out.mdp, &out.dfa, &out.game.human);
        g.bench_function(BenchmarkId::new("game_symbolic", n), |b| {
            b.iter(|| synthesis::Game::build(mdp, dfa, human, &restarts).groups.len())
        });
        if n <= 10 {
            g.bench_function(BenchmarkId::new("game_explicit", n), |b| {
                b.iter(|| synthesis::Game::build_explicit(mdp, dfa, human, &restarts).groups.len())
            });
        }
        g.bench_with_input(BenchmarkId::new("synthesis_without_next_move", n), &src, |b, src| {
            b.iter(|| end_to_end(black_box(src), &no_plan))
        });
    }
    g.finish();
}

mod group {
    //! The benchmark group (a module so that the generated function may go undocumented).
    #![allow(missing_docs)]
    use criterion::criterion_group;
    criterion_group!(benches, super::study, super::scaling, super::family);
}

criterion_main!(group::benches);
