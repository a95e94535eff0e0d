//! `adviser synth`.

use crate::adviser;

fn scenario(name: &str) -> String {
    format!("{}/../../assets/scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

#[test]
fn study_json_summary_has_the_keys_scripts_use() {
    let o = adviser(&["synth", &scenario("burger-study.toml"), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["dfa_states"], 33);
    for p in ["player1", "player2", "random"] {
        assert!(v["states"][p].as_u64().unwrap() > 0);
        assert!(v["states_after_safety"][p].as_u64().unwrap() > 0);
    }
    for k in ["player2_edges", "safety_edges", "safety_states", "fairness_edges", "next_move_cycle_steps"] {
        assert!(v[k].as_u64().is_some(), "{k}");
    }
    assert_eq!(v["robot_wins_alone"], false);
    assert_eq!(v["next_move_cycle_steps"], 24);
    for phase in ["parse", "dfa", "product", "safety", "fairness", "strategy", "next_move", "tables", "total"] {
        assert!(v["timings_ms"][phase].as_f64().is_some(), "{phase}");
    }
}

#[test]
fn tables_are_byte_identical_across_runs() {
    let dir = std::env::temp_dir().join(format!("adviser-synth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    for out in [&a, &b] {
        let o = adviser(&["synth", &scenario("burger-study.toml"), "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(x, y);
    assert!(x.len() < 100_000, "{} bytes", x.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_scenarios_exit_2_with_file_line_and_column() {
    let dir = std::env::temp_dir().join(format!("adviser-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let study = std::fs::read_to_string(scenario("burger-study.toml")).unwrap();
    let cases = [
        // unknown ingredient symbol in the map
        (study.replace("\"PBTKL\"", "\"PBTKZ\""), "unknown map symbol `Z`"),
        // a formula proposition nobody owns
        (study.replace("F tomato_r", "F onion_r"), "proposition `onion_r`"),
        // a formula syntax error
        (study.replace("F tomato_r &&", "F tomato_r && &&"), "in the formula"),
        // probabilities that do not sum to one
        (
            study.replace(
                "# [robot]\n# move = { moved = 0.9, stayed = 0.1 }",
                "[robot]\nmove = { moved = 0.9, stayed = 0.2 }",
            ),
            "sum to",
        ),
    ];
    for (i, (src, expect)) in cases.iter().enumerate() {
        assert_ne!(src, &study, "case {i} must change the file");
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, src).unwrap();
        let o = adviser(&["synth", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        let first = err.lines().next().unwrap();
        let prefix = format!("{}:", path.display());
        assert!(first.starts_with(&prefix), "case {i}: {first}");
        let rest: Vec<&str> = first[prefix.len()..].splitn(3, ':').collect();
        assert!(rest[0].parse::<usize>().unwrap() > 1 && rest[1].parse::<usize>().unwrap() >= 1, "case {i}: {first}");
        assert!(err.contains(expect), "case {i}: {err}");
        assert!(err.lines().nth(2).unwrap().trim_start().starts_with('^'), "case {i}: caret\n{err}");
    }
    // Unrealizable: a clear message, exit 2.
    let path = dir.join("unrealizable.toml");
    std::fs::write(&path, study.replace("F tomato_r &&", "F tomato_r && G !tomato_r &&")).unwrap();
    let o = adviser(&["synth", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("even if the human fully cooperates"), "{}", text(&o.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn generated_kitchens_and_explicit_mdps() {
    let o = adviser(&["synth", "--generated", "4", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["dfa_states"], 17);
    let o = adviser(&["synth", &scenario("door-mdp.toml")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("NextMove plan         none"), "{}", text(&o.stdout));
}

#[test]
fn the_kitchen_family_and_its_bad_names() {
    let o = adviser(&["synth", "--family", "kitchen:6", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["scenario"], "kitchen-6");
    assert_eq!(v["dfa_states"], 65);
    assert_eq!(v["valuation_classes"], v["player2_edges"]);
    assert!(v["valuation_cubes"].as_u64().unwrap() >= v["valuation_classes"].as_u64().unwrap());
    assert_eq!(v["fairness_edges"], 1, "help with the middle tray");
    // With two humans: the split per human and per order.
    let o = adviser(&["synth", "--family", "kitchen:6:2", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["scenario"], "kitchen-6-2");
    let h = &v["humans"];
    assert_eq!(h["per_human"].as_array().unwrap().len(), 2);
    assert_eq!(h["per_human"][1]["human"], "h2");
    assert!(h["per_human"][0]["restricted_states"].as_u64().unwrap() > 0);
    assert_eq!(h["orders"].as_array().unwrap().len(), 2);
    assert_eq!(h["orders"][0]["order"], serde_json::json!(["h1", "h2"]));
    assert!(h["orders"][0]["lost_valuations"].as_u64().unwrap() > 0);
    assert_eq!(h["mixed_sound"], true);
    for (name, says) in
        [("kitchen:30", "3 to 24 ingredients"), ("kitchen:8:5", "1 to 4 humans"), ("kitchens:8", "expected kitchen:N")]
    {
        let o = adviser(&["synth", "--family", name]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(text(&o.stderr).contains(says), "{name}: {}", text(&o.stderr));
    }
}

/// Guards the memory limit: a game past `--max-states` stops with the size
/// it reached and exit 1, not with an abort by the allocator.
#[test]
fn a_game_past_max_states_is_a_clear_error() {
    let o = adviser(&["synth", "--family", "kitchen:8", "--max-states", "5000"]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("the game reached 5") && err.contains("over the limit of 5000"), "{err}");
    assert!(err.contains("--max-states"), "{err}");
}
