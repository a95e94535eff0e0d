//! Criterion benchmarks of LTLf -> minimal DFA on the families of
//! `ltlf::families`: `F a1 && ... && F an`, the study shape
//! `F a1 && ... && F an && G!(a1 && b1) && ... && G!(an && bn)`, and the
//! SYNTCOMP-style arbiter with n clients, with and without its assumption.
//!
//! `ADVISER_BENCH_MAX_N` caps n for a quick run (default: the full ranges,
//! n = 4..20, 2..16 and 2..12). The plain groups measure the default builder
//! (independent groups halved from 12 on, heavy dependent groups taken apart
//! and combined by minimised products); the `*_direct` groups force the
//! direct construction, the baseline of the same run; the `*_via_product`
//! groups multiply the per-conjunct DFAs one by one in textual order, a
//! naive compositional baseline.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_main};
use ltlf::{BoolOp, DfaBuilder, Formula, families};

fn f_family(n: usize) -> Vec<Formula> {
    conjuncts(families::f_family(n))
}

fn study_shape(n: usize) -> Vec<Formula> {
    conjuncts(families::study_shape(n))
}

fn arbiter(n: usize) -> Vec<Formula> {
    vec![families::arbiter(n, false)]
}

fn arbiter_assume(n: usize) -> Vec<Formula> {
    vec![families::arbiter(n, true)]
}

fn conjuncts(f: Formula) -> Vec<Formula> {
    match f {
        Formula::And(parts) => parts,
        other => vec![other],
    }
}

fn max_n(default: usize) -> usize {
    std::env::var("ADVISER_BENCH_MAX_N").ok().and_then(|s| s.parse().ok()).unwrap_or(default).min(default)
}

fn family(
    c: &mut Criterion,
    name: &str,
    builder: DfaBuilder,
    make: fn(usize) -> Vec<Formula>,
    range: std::ops::RangeInclusive<usize>,
) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).sampling_mode(SamplingMode::Flat);
    for n in *range.start()..=max_n(*range.end()) {
        let f = Formula::and_all(make(n));
        let expected = builder.build(&f).expect("builds").num_states();
        group.bench_with_input(BenchmarkId::from_parameter(n), &f, |b, f| {
            b.iter(|| {
                let d = builder.build(f).expect("builds");
                assert_eq!(d.num_states(), expected);
                d
            })
        });
    }
    group.finish();
}

/// The same automata as the product of the conjuncts' automata.
fn via_product(c: &mut Criterion, name: &str, make: fn(usize) -> Vec<Formula>, range: std::ops::RangeInclusive<usize>) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).sampling_mode(SamplingMode::Flat);
    for n in *range.start()..=max_n(*range.end()) {
        let parts = make(n);
        let order = ltlf::default_order(&Formula::and_all(parts.clone()));
        group.bench_with_input(BenchmarkId::from_parameter(n), &parts, |b, parts| {
            b.iter(|| {
                let builder = DfaBuilder::new().proposition_order(order.clone());
                let mut acc = builder.build(&parts[0]).expect("builds");
                for p in &parts[1..] {
                    acc = acc.product(&builder.build(p).expect("builds"), BoolOp::And).expect("same order");
                }
                acc
            })
        });
    }
    group.finish();
}

/// The published formulas of `tests/data`, by the default builder.
fn published(c: &mut Criterion) {
    let mut group = c.benchmark_group("benchmark");
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).sampling_mode(SamplingMode::Flat);
    for (name, src) in [
        ("arbiter-515", include_str!("../tests/data/arbiter-515.ltlf")),
        ("arbiter-valid", include_str!("../tests/data/arbiter-valid.ltlf")),
        ("lisa-3375", include_str!("../tests/data/lisa-3375.ltlf")),
    ] {
        let f = ltlf::parse(src).expect("parses");
        group.bench_with_input(BenchmarkId::from_parameter(name), &f, |b, f| {
            b.iter(|| DfaBuilder::new().build(f).expect("builds"))
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    published(c);
    family(c, "f_family", DfaBuilder::new(), f_family, 4..=20);
    family(c, "study_shape", DfaBuilder::new(), study_shape, 2..=16);
    family(c, "f_family_direct", DfaBuilder::new().compositional(false), f_family, 4..=16);
    family(c, "study_shape_direct", DfaBuilder::new().compositional(false), study_shape, 2..=12);
    via_product(c, "f_family_via_product", f_family, 4..=14);
    via_product(c, "study_shape_via_product", study_shape, 2..=10);
    family(c, "arbiter", DfaBuilder::new(), arbiter, 2..=12);
    family(c, "arbiter_assume", DfaBuilder::new(), arbiter_assume, 2..=12);
    family(c, "arbiter_direct", DfaBuilder::new().compositional(false), arbiter, 2..=7);
    family(c, "arbiter_assume_direct", DfaBuilder::new().compositional(false), arbiter_assume, 2..=7);
}

mod harness {
    #![allow(missing_docs)]
    use super::benches;
    use criterion::criterion_group;
    criterion_group!(dfa, benches);
}

criterion_main!(harness::dfa);
