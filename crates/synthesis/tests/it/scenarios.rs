//! Scenario-level errors (formula, ownership, unrealizable), and the tables:
//! deterministic bytes, round trip with hash check, tamper detection, and
//! the tables' DFA diagram against the automaton.

use layout::{line_column, parse_scenario};
use synthesis::{Options, SynthError, Tables, synthesize};

use crate::{Rng, scenario_path, shipped};

const KITCHEN: &str = r##"[kitchen]
map = ["hH#", "...", "#S#", "...", "rR#"]
trays = [{ symbol = "S", ingredient = "salt" }]
"##;

fn synth_err(formula: &str) -> (SynthError, String) {
    let src = format!("id = \"t\"\nformula = \"{formula}\"\n{KITCHEN}");
    let e = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap_err();
    (e, src)
}

#[test]
fn formula_syntax_error_points_into_the_scenario_file() {
    let (e, src) = synth_err("F (salt_r && )");
    let at = e.offset().expect("an offset");
    assert_eq!(line_column(&src, at), (2, 25));
    assert!(matches!(e, SynthError::Formula { .. }));
}

#[test]
fn unowned_proposition_is_named_with_its_position() {
    let (e, src) = synth_err("F salt_r && G !pepper_h");
    let SynthError::UnknownProposition { ref name, .. } = e else { panic!("{e:?}") };
    assert_eq!(name, "pepper_h");
    assert_eq!(line_column(&src, e.offset().unwrap()), (2, 27));
    assert!(e.to_string().contains("salt_h"), "{e}");
}

#[test]
fn unrealizable_and_trivial_tasks_are_reported() {
    // The robot can never take salt while the human must be... it can: but never both reach and not reach.
    let (e, _) = synth_err("F salt_r && G !salt_r");
    assert_eq!(e, SynthError::Unrealizable);
    let src = format!("id = \"t\"\nformula = \"F salt_r\"\n{KITCHEN}");
    let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
    assert!(out.tables.summary.robot_wins_alone);
    assert_eq!((out.tables.summary.safety_edges, out.tables.summary.fairness_edges), (0, 0));
    assert!(out.tables.advice.is_empty());
}

#[test]
fn tables_are_byte_identical_and_round_trip_with_their_hash() {
    for (name, src) in shipped() {
        let a = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap().tables.to_json();
        let b = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap().tables.to_json();
        assert_eq!(a, b, "{name}");
        let t = Tables::from_json(&a).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(t.to_json(), a, "{name}: re-serialised tables differ");
        // Any change to the content is detected.
        let tampered = a.replacen("\"action\":0", "\"action\":1", 1);
        assert_ne!(tampered, a);
        assert!(Tables::from_json(&tampered).is_err(), "{name}");
        // The text check (the browser's) agrees: it accepts what `to_json`
        // wrote and rejects any change, a reformatting included.
        assert_eq!(Tables::from_json_as_written(&a).unwrap_or_else(|e| panic!("{name}: {e}")), t, "{name}");
        assert!(matches!(Tables::from_json_as_written(&tampered), Err(synthesis::tables::TablesError::Hash { .. })));
        let pretty = serde_json::to_string_pretty(&t).unwrap();
        assert!(Tables::from_json(&pretty).is_ok() && Tables::from_json_as_written(&pretty).is_err(), "{name}");
        let old = a.replacen(&format!("\"version\":{}", t.version), "\"version\":1", 1);
        assert!(matches!(Tables::from_json_as_written(&old), Err(synthesis::tables::TablesError::Version(..))));
    }
}

#[test]
fn study_tables_golden_summary() {
    let src = std::fs::read_to_string(scenario_path("burger-study.toml")).unwrap();
    let t = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap().tables;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/burger-study.summary.json");
    let now = serde_json::to_string_pretty(&t.summary).unwrap();
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(path, format!("{now}\n")).unwrap();
    }
    let golden = std::fs::read_to_string(path).unwrap();
    assert_eq!(now.trim(), golden.trim(), "summary changed; if intended, update tests/data/burger-study.summary.json");
    assert!(t.to_json().len() < 100_000, "tables should stay small");
}

/// Random letters over `n` propositions, the all-false and all-true ones first.
fn letters(rng: &mut Rng, n: usize, k: usize) -> Vec<u64> {
    let full = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
    [0, full].into_iter().chain((0..k).map(|_| rng.bits() & full)).collect()
}

#[test]
fn the_tables_dfa_diagram_steps_like_the_dfa() {
    let mut rng = Rng(0xd1a9);
    let mut cases: Vec<(String, String)> = shipped();
    for n in [3, 6, 9] {
        cases.push((format!("generated {n}"), layout::generated_kitchen(n)));
    }
    let no_plan = Options { skip_next_move: true, ..Options::default() };
    for (name, src) in cases {
        let out = synthesize(&parse_scenario(&src).unwrap(), &no_plan).unwrap();
        let t = &out.tables.dfa;
        t.check().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(t.num_states(), out.dfa.num_states(), "{name}");
        assert!(t.states.is_empty() && t.roots.len() == out.dfa.num_states(), "{name}: version 3 writes the diagram");
        assert!(t.nodes.len() <= out.dfa.num_diagram_nodes(), "{name}: only reachable nodes");
        for q in out.dfa.states() {
            for l in letters(&mut rng, t.propositions.len(), 200) {
                assert_eq!(t.step(q.0, l), Some(out.dfa.step(q, l).0), "{name}: state {}, letter {l:#x}", q.0);
            }
        }
    }
}

#[test]
fn malformed_dfa_diagrams_are_refused_not_looped_on() {
    let src = std::fs::read_to_string(scenario_path("burger-study.toml")).unwrap();
    let t = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap().tables.dfa;
    let mut cyclic = t.clone();
    let last = cyclic.nodes.len() as u32 - 1;
    cyclic.nodes[0][1] = last; // a node pointing forward could loop
    assert!(cyclic.check().unwrap_err().contains("node 0"));
    let mut stray = t.clone();
    stray.roots[0] = ltlf::Diagram::LEAF | 999;
    assert!(stray.check().is_err());
    let mut both = t.clone();
    both.states = vec![Vec::new(); both.roots.len()];
    assert!(both.check().unwrap_err().contains("both"));
}

/// An explicit courier with `k` human propositions: the robot needs `h1`
/// at the door and must not meet any other `h` there.
fn many_humans(k: usize) -> String {
    let hs: Vec<String> = (1..=k).map(|i| format!("h{i}")).collect();
    let safety: Vec<String> = hs[1..].iter().map(|h| format!("G !(door_r && {h})")).collect();
    let list = hs.iter().map(|h| format!("\"{h}\"")).collect::<Vec<_>>().join(", ");
    format!(
        "id = \"many\"\nformula = \"F (door_r && h1) && {}\"\n[mdp]\ninitial = \"hall\"\nrobot_propositions = [\"door_r\"]\nhuman_propositions = [{list}]\n\
         [[mdp.states]]\nname = \"hall\"\nactions = [{{ name = \"go\", outcomes = {{ door = 1 }} }}]\n\
         [[mdp.states]]\nname = \"door\"\nlabels = [\"door_r\"]\nactions = [{{ name = \"wait\", outcomes = {{ door = 1 }} }}, {{ name = \"back\", outcomes = {{ hall = 1 }} }}]\n",
        safety.join(" && ")
    )
}

/// Guards the 32-proposition limit: two humans in a 16-ingredient kitchen
/// have 32 propositions, and nothing may list their 2^32 valuations.
#[test]
fn thirty_two_human_propositions_work_without_listing_valuations() {
    let out = synthesize(&parse_scenario(&many_humans(32)).unwrap(), &Options::default()).unwrap();
    assert_eq!(out.game.human.len(), 32);
    assert_eq!(out.game.valuations(), 1 << 32);
    // Every class size is counted exactly, up to 2^32.
    for u in 0..out.game.p2.len() {
        let total: u64 = out.game.groups_of(synthesis::P2Id(u as u32)).map(|e| out.game.groups[e as usize].size).sum();
        assert_eq!(total, 1 << 32, "player-2 node {u}");
    }
    let t = &out.tables;
    assert!(!t.summary.robot_wins_alone);
    // At the door: never any of h2..h32 (one literal each), and h1 encouraged.
    let at_door = t.advice.iter().find(|a| !a.forbidden.is_empty()).expect("safety advice");
    assert_eq!(at_door.forbidden.len(), 31, "{:?}", at_door.forbidden);
    assert!(at_door.forbidden.iter().all(|c| c.pos.len() == 1 && c.neg.is_empty()));
    let enc: Vec<&synthesis::NamedCube> = t.advice.iter().flat_map(|a| &a.encouraged).collect();
    assert!(enc.iter().any(|c| c.pos == ["h1"]), "{enc:?}");
    let too_many = synthesize(&parse_scenario(&many_humans(33)).unwrap(), &Options::default()).unwrap_err();
    assert_eq!(too_many, SynthError::TooManyHumanPropositions(33));
}
