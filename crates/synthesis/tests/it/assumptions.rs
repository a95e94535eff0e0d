//! Assumptions re-solved: the safety set is exactly the edges leaving the
//! cooperative region, the assumptions together are sufficient, and every
//! fairness edge is necessary; on random explicit-MDP scenarios and on every
//! shipped scenario.

use layout::parse_scenario;
use synthesis::assume::sufficient;
use synthesis::{GroupId, Options, SynthError, Synthesis, synthesize};

use crate::{Rng, shipped};

const PIECES: [&str; 9] = [
    "F a_r",
    "F b_r",
    "F (a_r && x_h)",
    "F (b_r && y_h)",
    "G !(a_r && y_h)",
    "G !(b_r && x_h)",
    "(!b_r U (a_r && x_h))",
    "F (a_r && X b_r)",
    "G (x_h -> !a_r)",
];

pub fn random_scenario(rng: &mut Rng) -> String {
    let n = 2 + rng.below(3);
    let mut pieces = Vec::new();
    for _ in 0..2 + rng.below(3) {
        pieces.push(PIECES[rng.below(PIECES.len() as u64) as usize]);
    }
    random_mdp(rng, n, &pieces, &["x_h", "y_h"])
}

/// A scenario with `formula_pieces` as its task, robot propositions `a_r`,
/// `b_r`, the human propositions `human`, and a random explicit MDP of `n` states.
pub fn random_mdp(rng: &mut Rng, n: u64, formula_pieces: &[&str], human: &[&str]) -> String {
    let human: Vec<String> = human.iter().map(|h| format!("\"{h}\"")).collect();
    let mut src = format!(
        "id = \"random\"\nformula = \"{}\"\n[mdp]\ninitial = \"s0\"\nrobot_propositions = [\"a_r\", \"b_r\"]\nhuman_propositions = [{}]\n",
        formula_pieces.join(" && "),
        human.join(", ")
    );
    for s in 0..n {
        let labels: Vec<&str> = ["a_r", "b_r"].into_iter().filter(|_| rng.below(3) == 0).collect();
        src.push_str(&format!(
            "[[mdp.states]]\nname = \"s{s}\"\nlabels = [{}]\nactions = [\n",
            labels.iter().map(|l| format!("\"{l}\"")).collect::<Vec<_>>().join(", ")
        ));
        for a in 0..1 + rng.below(3) {
            let t1 = rng.below(n);
            let t2 = rng.below(n);
            let outcomes = if t1 == t2 || rng.below(2) == 0 {
                format!("s{t1} = 1.0")
            } else {
                format!("s{t1} = 0.5, s{t2} = 0.5")
            };
            src.push_str(&format!("  {{ name = \"a{a}\", outcomes = {{ {outcomes} }} }},\n"));
        }
        src.push_str("]\n");
    }
    src
}

fn check(out: &Synthesis, what: &str) {
    let game = &out.game;
    let coop = &out.safety.coop;
    let removed = &out.safety.removed;
    let summary = &out.tables.summary;
    // Safety is exactly the edges from cooperatively winning player-2 nodes
    // into cooperatively losing nodes: each one, if taken, loses cooperative
    // winning; every other edge from such a node keeps it. At a node with an
    // accepting DFA state (a goal, where the game goes on) they are the edges
    // that may lead out of the cooperative region, when the node has another.
    // When the robot wins alone, only the latter remain.
    let stays = |e: u32| game.successors(GroupId(e)).iter().all(|&(t, _)| coop.win[t.0 as usize]);
    for (e, grp) in game.groups.iter().enumerate() {
        let src_win = coop.win[game.node_of_p2(grp.p2) as usize];
        let accepting = game.accepting[game.p2[grp.p2.0 as usize].p1.0 as usize];
        let want = if accepting {
            src_win && !stays(e as u32) && game.groups_of(grp.p2).any(stays)
        } else {
            let dst_win = coop.win[game.node_of_group(GroupId(e as u32)) as usize];
            !summary.robot_wins_alone && src_win && !dst_win
        };
        assert_eq!(removed[e], want, "{what}: safety edge {e}");
        if removed[e] {
            assert!(!stays(e as u32), "{what}: safety edge {e} must lead out of the cooperative region");
        }
    }
    if summary.robot_wins_alone {
        assert!(out.fairness.edges.is_empty(), "{what}: no fairness when alone");
        let none = vec![false; game.groups.len()];
        assert!(sufficient(game, coop, &none, &none), "{what}: robot wins alone");
        return;
    }
    // Sufficient together.
    let mut live = vec![false; game.groups.len()];
    for e in &out.fairness.edges {
        live[e.0 as usize] = true;
    }
    assert!(sufficient(game, coop, removed, &live), "{what}: assumptions must be sufficient");
    assert!(out.assumed.win[game.roots[0].0 as usize], "{what}: the strategy's region contains the root");
    // Each fairness edge is necessary.
    for e in &out.fairness.edges {
        let mut fewer = live.clone();
        fewer[e.0 as usize] = false;
        assert!(!sufficient(game, coop, removed, &fewer), "{what}: fairness edge {e:?} is not necessary");
    }
}

#[test]
fn random_explicit_scenarios_have_sufficient_and_necessary_assumptions() {
    let mut rng = Rng(0xa55u64);
    let (mut solved, mut unrealizable, mut alone, mut with_fairness) = (0, 0, 0, 0);
    for i in 0..400 {
        let src = random_scenario(&mut rng);
        let scenario = parse_scenario(&src).unwrap_or_else(|e| panic!("{e}\n{src}"));
        match synthesize(&scenario, &Options::default()) {
            Ok(out) => {
                solved += 1;
                alone += usize::from(out.tables.summary.robot_wins_alone);
                with_fairness += usize::from(!out.fairness.edges.is_empty());
                check(&out, &format!("case {i}:\n{src}"));
            }
            Err(SynthError::Unrealizable) => unrealizable += 1,
            Err(e) => panic!("case {i}: {e}\n{src}"),
        }
    }
    // The generator must exercise every outcome.
    assert!(
        solved > 100 && unrealizable > 10 && alone > 10 && with_fairness > 10,
        "{solved} {unrealizable} {alone} {with_fairness}"
    );
}

#[test]
fn exact_fairness_is_no_larger_and_still_sufficient() {
    let mut rng = Rng(0xe8ac7);
    let mut proven = 0;
    for i in 0..150 {
        let src = random_scenario(&mut rng);
        let scenario = parse_scenario(&src).unwrap();
        let Ok(greedy) = synthesize(&scenario, &Options::default()) else { continue };
        let mut opts = Options::default();
        opts.fairness.exact = true;
        opts.fairness.exact_budget = 5_000;
        let exact = synthesize(&scenario, &opts).unwrap();
        assert!(exact.fairness.edges.len() <= greedy.fairness.edges.len(), "case {i}");
        check(&exact, &format!("exact case {i}:\n{src}"));
        proven += usize::from(exact.fairness.proven_minimum == Some(true));
    }
    assert!(proven > 50, "{proven}");
}

#[test]
fn shipped_scenarios_have_sufficient_and_necessary_assumptions() {
    for (name, src) in shipped() {
        let scenario = parse_scenario(&src).unwrap();
        let out = synthesize(&scenario, &Options::default()).unwrap();
        check(&out, &name);
        assert!(!out.tables.summary.robot_wins_alone, "{name}");
    }
}

#[test]
fn every_reach_into_a_non_help_tray_forbids_that_tray_also_after_acceptance() {
    for (name, src) in shipped() {
        let scenario = parse_scenario(&src).unwrap();
        let layout::RobotModel::Grid(grid) = &scenario.robot else { continue };
        let out = synthesize(&scenario, &Options::default()).unwrap();
        let (game, t) = (&out.game, &out.tables);
        let layout = &grid.layout;
        let (mut checked, mut accepting) = (0, 0);
        for (ui, u) in game.p2.iter().enumerate() {
            if !out.safety.coop.win[game.node_of_p2(synthesis::P2Id(ui as u32)) as usize] {
                continue;
            }
            let p1 = game.p1[u.p1.0 as usize];
            let action = &t.robot.states[p1.robot.0 as usize].actions[u.action as usize];
            for &(s2, _) in &action.outcomes {
                let Some(layout::Target::Tray(tray)) = t.robot.states[s2.0 as usize].pose.and_then(|p| p.reach) else {
                    continue;
                };
                if layout.trays[tray.0 as usize].needs_help {
                    continue;
                }
                let prop = layout.human_proposition(layout::Target::Tray(tray));
                if !game.human.contains(&prop) {
                    continue;
                }
                let entry = t.advice.iter().find(|a| (a.robot, a.action, a.dfa) == (p1.robot.0, u.action, p1.q.0));
                let forbids = entry.is_some_and(|a| a.forbidden.iter().any(|c| c.holds(|p| p == prop)));
                assert!(
                    forbids,
                    "{name}: robot {} action {} DFA {} (accepting: {}) reaches into {prop:?} unforbidden",
                    p1.robot.0, action.name, p1.q.0, game.accepting[u.p1.0 as usize]
                );
                checked += 1;
                accepting += usize::from(game.accepting[u.p1.0 as usize]);
            }
        }
        assert!(checked > 0 && accepting > 0, "{name}: {checked} checked, {accepting} accepting");
    }
}

#[test]
fn study_kitchen_needs_one_fairness_edge_asking_for_ketchup_help() {
    let src = std::fs::read_to_string(crate::scenario_path("burger-study.toml")).unwrap();
    let mut opts = Options::default();
    opts.fairness.exact = true;
    let out = synthesize(&parse_scenario(&src).unwrap(), &opts).unwrap();
    let s = &out.tables.summary;
    assert_eq!((s.dfa_states, s.robot_states, s.robot_actions), (33, 12, 34));
    assert_eq!(s.fairness_edges, 1);
    assert_eq!(s.fairness_proven_minimum, Some(true));
    let fair: Vec<_> = out.tables.advice.iter().filter(|a| !a.encouraged.is_empty()).collect();
    assert_eq!(fair.len(), 1);
    assert_eq!(fair[0].encouraged[0].display(), "ketchup_h");
    // Every safety advice forbids exactly one tray: the one the robot reaches into.
    for a in &out.tables.advice {
        for c in &a.forbidden {
            assert!(c.pos.len() == 1 && c.neg.is_empty(), "{:?}", a);
            let robot = &out.tables.robot.states[a.robot as usize];
            let action = &robot.actions[a.action as usize];
            let reach_after: Vec<String> = action
                .outcomes
                .iter()
                .filter_map(|&(t, _)| out.tables.robot.states[t.0 as usize].pose.and_then(|p| p.reach))
                .map(|t| out.tables.kitchen.as_ref().unwrap().layout.human_proposition(t))
                .collect();
            assert!(reach_after.contains(&c.pos[0]), "{} forbidden while the robot {:?}", c.pos[0], action.name);
        }
    }
}

/// The fairness search's checks (undetermined nodes only, the fair nodes in
/// place, each solve started below a superset's region) find exactly the
/// region of the fair game solved on the whole graph, and its in-place solve
/// of the whole graph the same ranks, on decreasing chains of live sets.
fn checker_matches_the_fair_game(out: &Synthesis, rng: &mut Rng, what: &str) -> usize {
    let game = &out.game;
    let (coop, removed, alone) = (&out.safety.coop, &out.safety.removed, &out.alone);
    if out.tables.summary.robot_wins_alone {
        return 0;
    }
    let cand: Vec<GroupId> = (0..game.groups.len() as u32)
        .map(GroupId)
        .filter(|&e| {
            let u = game.node_of_p2(game.groups[e.0 as usize].p2) as usize;
            !removed[e.0 as usize] && coop.win[u] && !alone.win[u]
        })
        .collect();
    let mut chains: Vec<Vec<Vec<GroupId>>> = Vec::new();
    let mut chain = vec![cand.clone()];
    for _ in 0..3 {
        let keep = 1 + rng.below(3);
        let next: Vec<GroupId> = chain.last().unwrap().iter().copied().filter(|_| rng.below(4) < keep).collect();
        chain.push(next);
    }
    chain.push(Vec::new());
    chains.push(chain);
    // The robot's own region, solved below the cooperative one, is the one solved from scratch.
    let below = synthesis::assume::robot_alone_below(game, removed, Some(coop));
    let scratch = synthesis::assume::robot_alone(game, removed);
    assert!(below.win == scratch.win && below.rank == scratch.rank, "{what}: the robot's own region below coop");
    assert!(below.win == alone.win, "{what}: the synthesis's own region");
    // The search's own region of its result starts the strategy's solve:
    // it is the fair game's, and the strategy the one solved from scratch.
    let (f, region) =
        synthesis::assume::fairness_with_region(game, &out.safety, alone, synthesis::FairnessOptions::default())
            .unwrap();
    assert_eq!(f, out.fairness, "{what}");
    let from_scratch = synthesis::assume::strategy(game, coop, removed, &f.edges);
    if let Some(region) = &region {
        let mut mask = vec![false; game.groups.len()];
        for e in &f.edges {
            mask[e.0 as usize] = true;
        }
        let (g, target) = game.graph(Some(removed), Some(&mask));
        let want = synthesis::solve::almost_sure(&g, &target, synthesis::Mode::Adversarial).win;
        assert!(region[..] == want[..game.num_nodes()], "{what}: the search's region of its result");
        let below = synthesis::assume::strategy_below(game, coop, removed, &f.edges, Some(region));
        let same =
            below.0 == from_scratch.0 && below.1.win == from_scratch.1.win && below.1.rank == from_scratch.1.rank;
        assert!(same, "{what}: the strategy solved below the region differs");
        assert!(below.1.iterations <= from_scratch.1.iterations, "{what}: more rounds below the region");
    }
    let fair = out.fairness.edges.clone();
    let mut fewer = fair.clone();
    fewer.pop();
    chains.push(vec![fair, fewer]);
    let mut compared = 0;
    for chain in chains {
        let got = synthesis::assume::fair_regions_by_checker(game, coop, removed, alone, &chain);
        for (live, got) in chain.iter().zip(got) {
            let mut mask = vec![false; game.groups.len()];
            for e in live {
                mask[e.0 as usize] = true;
            }
            let (g, target) = game.graph(Some(removed), Some(&mask));
            let sol = synthesis::solve::almost_sure(&g, &target, synthesis::Mode::Adversarial);
            let (mut want, mut want_rank) = (sol.win, sol.rank);
            want.truncate(game.num_nodes());
            want_rank.truncate(game.num_nodes());
            assert!(got == want, "{what}: the checker's region differs with {} live groups", live.len());
            let (win, rank) = synthesis::assume::fair_ranks_in_place(game, removed, live);
            assert!(
                win == want && rank == want_rank,
                "{what}: in place, the region or ranks differ with {} live groups",
                live.len()
            );
            compared += 1;
        }
    }
    compared
}

#[test]
fn fairness_checks_find_the_fair_games_region_and_ranks_on_random_and_shipped_scenarios() {
    let mut rng = Rng(0xfa1c);
    let mut compared = 0;
    for i in 0..300 {
        let src = random_scenario(&mut rng);
        let scenario = parse_scenario(&src).unwrap();
        let Ok(out) = synthesize(&scenario, &Options::default()) else { continue };
        compared += checker_matches_the_fair_game(&out, &mut rng, &format!("case {i}:\n{src}"));
    }
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
        compared += checker_matches_the_fair_game(&out, &mut rng, &name);
    }
    assert!(compared > 300, "{compared} regions compared");
}
