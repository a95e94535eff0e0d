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
