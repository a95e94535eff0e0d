//! Several humans: the per-human split checked against enumeration (every
//! product lies inside the allowed set, is maximal, and is exact exactly
//! where the allowed set is a product), and the re-solve checked by play
//! (humans who each follow only their own advice let the robot finish).

use layout::parse_scenario;
use synthesis::cover::BitCube;
use synthesis::split::{Product, rotations, split};
use synthesis::{GroupId, HumanId, Humans, Options, P1Id, P2Id, SynthError, Synthesis, synthesize};

use crate::Rng;

/// The valuations over `n` bits in none of `forbidden`.
fn allowed_set(forbidden: &[BitCube], n: u32) -> Vec<u32> {
    (0..1u32 << n).filter(|&v| !forbidden.iter().any(|c| c.contains(v))).collect()
}

/// Human `i`'s own valuations (its bits of the joint word) in the product.
fn factor(p: &Product, humans: &Humans, i: HumanId) -> Vec<u32> {
    let m = humans.mask(i);
    (0..=m).filter(|&v| v & !m == 0).filter(|&v| !p.avoid[i.0 as usize].iter().any(|c| c.contains(v))).collect()
}

fn random_partition(rng: &mut Rng, n: u32, k: usize) -> Humans {
    // Every human gets at least one bit.
    let mut masks = vec![0u32; k];
    for b in 0..n {
        let i = if (b as usize) < k { b as usize } else { rng.below(k as u64) as usize };
        masks[i] |= 1 << b;
    }
    Humans { masks }
}

fn random_cube(rng: &mut Rng, n: u32) -> BitCube {
    let care = (rng.bits() as u32) & ((1 << n) - 1) & (rng.bits() as u32 | rng.bits() as u32);
    BitCube { care, value: rng.bits() as u32 & care }
}

#[test]
fn every_split_is_a_maximal_product_inside_the_allowed_set_and_exact_where_that_is_a_product() {
    let mut rng = Rng(0x5b117);
    let (mut exact, mut restricted, mut none) = (0, 0, 0);
    for case in 0..3000 {
        let k = 2 + rng.below(2) as usize;
        let n = k as u32 + rng.below(5) as u32;
        let humans = random_partition(&mut rng, n, k);
        let forbidden: Vec<BitCube> = (0..rng.below(5)).map(|_| random_cube(&mut rng, n)).collect();
        let a = allowed_set(&forbidden, n);
        let is_product = {
            // A is a product iff it equals the product of its projections.
            let proj: Vec<Vec<u32>> = humans
                .ids()
                .map(|i| {
                    let mut p: Vec<u32> = a.iter().map(|v| v & humans.mask(i)).collect();
                    p.sort_unstable();
                    p.dedup();
                    p
                })
                .collect();
            let size: usize = proj.iter().map(|p| p.len()).product();
            size == a.len()
        };
        for order in rotations(k) {
            let what =
                format!("case {case}: n {n}, masks {:?}, forbidden {forbidden:?}, order {order:?}", humans.masks);
            let Some(p) = split(&forbidden, n, &humans, &order) else {
                assert!(a.is_empty(), "{what}: a split exists when something is allowed");
                none += 1;
                continue;
            };
            let inside: Vec<u32> = (0..1u32 << n).filter(|&v| p.contains(&humans, v)).collect();
            assert!(inside.iter().all(|v| a.contains(v)), "{what}: the product leaves the allowed set");
            assert!(p.contains(&humans, p.seed) && a.first() == Some(&p.seed), "{what}: the seed");
            assert_eq!(p.lost as usize, a.len() - inside.len(), "{what}: lost valuations");
            assert_eq!(p.size(&humans, n) as usize, inside.len(), "{what}: size");
            assert_eq!(p.lost == 0, is_product, "{what}: exact exactly where the allowed set is a product");
            if p.lost == 0 {
                exact += 1
            } else {
                restricted += 1
            }
            // Maximal: adding any valuation to any factor leaves the allowed set.
            let factors: Vec<Vec<u32>> = humans.ids().map(|i| factor(&p, &humans, i)).collect();
            for i in humans.ids() {
                let m = humans.mask(i);
                for v in (0..=m).filter(|&v| v & !m == 0 && !factors[i.0 as usize].contains(&v)) {
                    // Some combination with the other factors is forbidden.
                    let mut combos = vec![v];
                    for j in humans.ids().filter(|&j| j != i) {
                        combos =
                            combos.iter().flat_map(|&c| factors[j.0 as usize].iter().map(move |&w| c | w)).collect();
                    }
                    assert!(combos.iter().any(|c| !a.contains(c)), "{what}: human {i} could also take {v:#b}");
                }
            }
        }
    }
    assert!(exact > 1000 && restricted > 1000 && none > 10, "{exact} {restricted} {none}");
}

const PIECES: [&str; 12] = [
    "F a_r",
    "F b_r",
    "F (a_r && x_h1)",
    "F (b_r && (y_h1 || y_h2))",
    "G !(a_r && y_h2)",
    "G !(b_r && x_h1)",
    "G !(x_h1 && x_h2)",
    "G !(y_h1 && y_h2 && a_r)",
    "(!b_r U (a_r && x_h2))",
    "F (a_r && X b_r)",
    "G (x_h2 -> !a_r)",
    "G !(x_h1 && z_h3)",
];

fn random_scenario(rng: &mut Rng, k: usize) -> String {
    let n = 2 + rng.below(3);
    let mut pieces = Vec::new();
    for _ in 0..2 + rng.below(3) {
        let p = PIECES[rng.below(PIECES.len() as u64) as usize];
        if k == 2 && p.contains("_h3") {
            continue;
        }
        pieces.push(p);
    }
    if pieces.is_empty() {
        pieces.push("F a_r");
    }
    let human: &[&str] =
        if k == 2 { &["x_h1", "y_h1", "x_h2", "y_h2"] } else { &["x_h1", "y_h1", "x_h2", "y_h2", "z_h3"] };
    crate::assumptions::random_mdp(rng, n, &pieces, human)
}

/// Play with humans who each pick, independently, a valuation of their own
/// factor of order `o` (and now and then a duty's); the robot steps to
/// acceptance, or `None` past `bound`. Panics if a joint valuation leaves
/// the joint assumption.
fn play(out: &Synthesis, o: usize, rng: &mut Rng, start: P1Id, bound: usize) -> Option<usize> {
    let g = &out.game;
    let sp = out.split.as_ref().unwrap();
    let humans = &out.humans;
    let n = g.human.len() as u32;
    let mut v = start;
    for step in 0..bound {
        if g.accepting[v.0 as usize] {
            return Some(step);
        }
        let u = P2Id(g.actions(v).start + out.strategy.action[v.0 as usize]);
        let node = sp.nodes.iter().find(|s| s.p2 == u);
        let mut val = 0u32;
        let duty = node.and_then(|s| {
            let opts: Vec<_> = s.duties.iter().flatten().collect();
            (!opts.is_empty() && rng.below(2) == 0).then(|| opts[rng.below(opts.len() as u64) as usize].cube)
        });
        for i in humans.ids() {
            let m = humans.mask(i);
            let mut mine: Vec<u32> = match node {
                Some(s) => factor(&s.products[o], humans, i),
                None => (0..=m).filter(|&w| w & !m == 0).collect(),
            };
            if let Some(d) = duty {
                let keep: Vec<u32> = mine.iter().copied().filter(|&w| w & d.care & m == d.value & d.care & m).collect();
                if !keep.is_empty() {
                    mine = keep;
                }
            }
            val |= mine[rng.below(mine.len() as u64) as usize];
        }
        let e = g
            .groups_of(u)
            .find(|&e| g.valuations_of(GroupId(e), &out.mdp, &out.dfa).contains(&val))
            .expect("every valuation is in a group");
        assert!(!out.safety.removed[e as usize], "valuation {val:#b} of {n} bits leaves the joint assumption");
        v = crate::sample(rng, g.successors(GroupId(e)));
    }
    None
}

#[test]
fn split_assumptions_re_solve_and_humans_following_their_own_advice_let_the_robot_finish() {
    for (seed, opts) in [("duty", Options::default()), ("smallest", smallest_seed())] {
        re_solve_and_play(seed, &opts);
    }
}

fn re_solve_and_play(seed: &str, opts: &Options) {
    let mut rng = Rng(0x2b0d);
    let (mut solved, mut restricted, mut refused_orders) = (0, 0, 0);
    for case in 0..300 {
        let k = 2 + (case % 2);
        let src = random_scenario(&mut rng, k);
        let scenario = parse_scenario(&src).unwrap_or_else(|e| panic!("{e}\n{src}"));
        let out = match synthesize(&scenario, opts) {
            Ok(out) => out,
            Err(SynthError::Unrealizable) => continue,
            Err(SynthError::SplitUnsound { reason: why, .. }) => {
                assert!(why.contains("fairness edge"), "case {case}: {why}");
                refused_orders += k;
                continue;
            }
            Err(e) => panic!("case {case}: {e}\n{src}"),
        };
        solved += 1;
        let sp = out.split.as_ref().expect("several humans are split");
        assert_eq!(out.humans.len(), k);
        let t = out.tables.humans.as_ref().unwrap();
        assert_eq!(t.orders.len() + t.refused.len(), k, "case {case}");
        restricted += sp.nodes.iter().filter(|s| !s.exact()).count();
        for (o, check) in sp.checks.iter().enumerate() {
            if !check.sound {
                refused_orders += 1;
                assert!(!check.blocked.is_empty(), "case {case}: a refusal names what the split blocked");
                continue;
            }
            for &root in &out.game.roots {
                if !out.safety.coop.win[root.0 as usize] {
                    continue;
                }
                for run in 0..40 {
                    let steps = play(&out, o, &mut rng, root, 5_000);
                    assert!(steps.is_some(), "case {case}: order {o}, run {run} did not finish\n{src}");
                }
            }
        }
    }
    eprintln!(
        "split re-solve, {seed} seed: {solved} solved, {restricted} restricted nodes, {refused_orders} refused orders"
    );
    assert!(solved > 100 && restricted > 20, "{solved} {restricted} {refused_orders}");
    // Seeded at "everyone waits", some random splits block a duty.
    assert!(seed == "duty" || refused_orders > 0, "{solved} {restricted} {refused_orders}");
}

fn duty_scenario(formula: &str) -> layout::Scenario {
    let src = format!(
        r#"
id = "duty"
formula = "{formula}"
[mdp]
initial = "a"
robot_propositions = ["s_r", "p_r"]
human_propositions = ["s_h1", "p_h1", "s_h2", "p_h2"]
[[mdp.states]]
name = "a"
actions = [{{ name = "salt", outcomes = {{ s = 1.0 }} }}, {{ name = "pepper", outcomes = {{ p = 1.0 }} }}]
[[mdp.states]]
name = "s"
labels = ["s_r"]
actions = [{{ name = "stay", outcomes = {{ s = 1.0 }} }}, {{ name = "back", outcomes = {{ a = 1.0 }} }}]
[[mdp.states]]
name = "p"
labels = ["p_r"]
actions = [{{ name = "stay", outcomes = {{ p = 1.0 }} }}, {{ name = "back", outcomes = {{ a = 1.0 }} }}]
"#
    );
    parse_scenario(&src).unwrap()
}

fn smallest_seed() -> Options {
    Options { split_seed: synthesis::split::Seed::Smallest, ..Options::default() }
}

#[test]
fn a_split_that_blocks_a_duty_is_refused_and_the_other_order_kept() {
    // The robot needs human 2 in the salt tray, and the humans may not both
    // be in it. Seeded at "everyone waits", human 1 first forbids human 2 the
    // salt: that order is refused, human 2 first is kept.
    let s = duty_scenario("F (s_r && s_h2) && G !(s_h1 && s_h2)");
    let out = synthesize(&s, &smallest_seed()).unwrap();
    let t = out.tables.humans.as_ref().unwrap();
    assert_eq!(t.orders, vec![vec![1, 0]]);
    assert_eq!(t.refused.len(), 1);
    let why = &t.refused[0].reason;
    assert!(why.contains("h1, h2 choosing first") && why.contains("fairness edge") && why.contains("s_h2"), "{why}");
    assert_eq!(out.tables.version, synthesis::tables::VERSION_HUMANS);
    // Tables with humans round-trip with their hash.
    let back = synthesis::Tables::from_json(&out.tables.to_json()).unwrap();
    assert_eq!(back, out.tables);
    // Seeded at the duty (the default), human 2 may help in either order.
    let out = synthesize(&s, &Options::default()).unwrap();
    let t = out.tables.humans.as_ref().unwrap();
    assert_eq!(t.orders, vec![vec![0, 1], vec![1, 0]]);
    assert!(t.refused.is_empty() && t.mixed_sound);
    let entry = t.advice.iter().find(|a| !a.duties.is_empty()).unwrap();
    assert_eq!(entry.duties[0][0].humans, vec![1]);
    // Human 1 is the one kept out of the salt while human 2 helps.
    let h1 = t.forbidden(entry, 0, 0);
    assert_eq!(h1.len(), 1);
    assert_eq!(h1[0].pos, vec!["s_h1".to_string()]);
    assert!(t.forbidden(entry, 0, 1).is_empty());
    t.check().unwrap();
}

#[test]
fn a_split_no_order_can_make_sound_is_an_error_that_says_why() {
    // Human 2 must help with salt and human 1 with pepper, and neither tray
    // takes both humans: human 1 first blocks the salt duty, human 2 first
    // the pepper duty.
    let s = duty_scenario("F (s_r && s_h2) && F (p_r && p_h1) && G !(s_h1 && s_h2) && G !(p_h1 && p_h2)");
    match synthesize(&s, &smallest_seed()) {
        Err(e @ SynthError::SplitUnsound { .. }) => {
            let why = e.to_string();
            assert!(why.contains("cannot be split") && why.contains("fairness edge"), "{why}");
        }
        other => panic!("{:?}", other.map(|o| o.tables.humans)),
    }
    // Seeded at the duties, both orders are sound.
    let out = synthesize(&s, &Options::default()).unwrap();
    assert_eq!(out.tables.humans.as_ref().unwrap().orders.len(), 2);
}

#[test]
fn a_duty_over_two_humans_is_met_together() {
    let s = duty_scenario("F (s_r && s_h1 && p_h2) && G !(s_h1 && p_h2 && !s_r)");
    let out = synthesize(&s, &smallest_seed()).unwrap();
    let t = out.tables.humans.as_ref().unwrap();
    assert!(t.refused.is_empty(), "{:?}", t.refused);
    let duties: Vec<_> = t.advice.iter().flat_map(|a| a.duties.iter().flatten()).collect();
    assert!(duties.iter().any(|d| d.humans == vec![0, 1]), "{duties:?}");
}

#[test]
fn one_human_tables_have_no_humans_section_and_keep_version_3() {
    let src = std::fs::read_to_string(crate::scenario_path("burger-study.toml")).unwrap();
    let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
    assert_eq!(out.tables.version, 3);
    assert!(out.tables.humans.is_none() && out.split.is_none());
    assert!(!out.tables.to_json().contains("\"humans\""));
}

#[test]
fn burger_duo_splits_exactly_where_the_robot_is_concerned_and_reports_per_human() {
    let src = std::fs::read_to_string(crate::scenario_path("burger-duo.toml")).unwrap();
    let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
    let t = out.tables.humans.as_ref().unwrap();
    assert_eq!(t.propositions.len(), 2);
    assert!(
        t.propositions[0].iter().all(|p| p.ends_with("_h1")) && t.propositions[1].iter().all(|p| p.ends_with("_h2"))
    );
    assert_eq!(t.orders, vec![vec![0, 1], vec![1, 0]]);
    assert!(t.refused.is_empty() && t.mixed_sound);
    // Both kinds of split occur: exact (only the robot's tray is forbidden,
    // a product) and restricted (the lettuce for one human at a time).
    let exact = t.advice.iter().filter(|a| a.exact()).count();
    let restricted = t.advice.len() - exact;
    assert!(exact > 0 && restricted > 0, "{exact} {restricted}");
    // The order's cost adds up its restricted entries.
    let total: u64 = t.advice.iter().filter(|a| !a.exact()).map(|a| a.lost[0]).sum();
    assert_eq!(t.costs[0].lost_valuations, total);
    assert!(t.report[1].lost_valuations > 0);
    // Every exact entry forbids each human exactly its part of the joint cover.
    for a in t.advice.iter().filter(|a| a.exact()) {
        let joint =
            out.tables.advice.iter().find(|j| (j.robot, j.action, j.dfa) == (a.robot, a.action, a.dfa)).unwrap();
        let mut parts: Vec<String> =
            (0..2).flat_map(|h| t.forbidden(a, 0, h).iter().flat_map(|c| c.pos.clone())).collect();
        let mut whole: Vec<String> = joint.forbidden.iter().flat_map(|c| c.pos.clone()).collect();
        parts.sort();
        whole.sort();
        assert_eq!(parts, whole, "{},{},{}", a.robot, a.action, a.dfa);
    }
}

#[test]
fn a_proposition_of_a_human_that_does_not_exist_is_named_with_its_position() {
    let src = std::fs::read_to_string(crate::scenario_path("burger-duo.toml")).unwrap();
    let bad = src.replacen("G !(lettuce_h1 && lettuce_h2)", "G !(lettuce_h1 && lettuce_h3)", 1);
    let scenario = parse_scenario(&bad).unwrap();
    let e = synthesize(&scenario, &Options::default()).expect_err("refused");
    assert!(matches!(&e, SynthError::UnknownProposition { name, .. } if name == "lettuce_h3"), "{e}");
    let at = e.offset().unwrap();
    assert_eq!(&bad[at..at + 10], "lettuce_h3");
}
