//! `adviser dfa`.

use crate::{adviser, study_spec};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

#[test]
fn study_formula_json_reports_33_states() {
    let o = adviser(&["dfa", "--file", &study_spec(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["states"], 33);
    assert_eq!(v["accepting"].as_array().unwrap().len(), 1);
    let props: Vec<&str> = v["propositions"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
    assert_eq!(props.len(), 10);
    assert!(props.contains(&"ketchup_h"));
    // One JSON object, one line.
    assert_eq!(stdout(&o).lines().count(), 1);
}

#[test]
fn formula_argument_and_text_output() {
    let o = adviser(&["dfa", "G !(a && b)"]);
    assert!(o.status.success());
    let out = stdout(&o);
    assert!(out.contains("states: 2\n"), "{out}");
    assert!(out.contains("accepting: 0\n"), "{out}");
    assert!(out.contains("propositions: a b\n"), "{out}");
}

#[test]
fn bad_formula_exits_2_with_caret() {
    let o = adviser(&["dfa", "F (a && b) && (c"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("expected ')', found end of input at 16"), "{err}");
    assert!(err.contains("  F (a && b) && (c\n                  ^"), "{err}");
    assert!(stdout(&o).is_empty());
}

#[test]
fn bad_formula_file_names_file_line_and_column() {
    let dir = std::env::temp_dir().join(format!("adviser-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.ltlf");
    std::fs::write(&path, "F a &&\n  G (b ||\n  )\n").unwrap();
    let o = adviser(&["dfa", "--file", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.starts_with(&format!("{}:3:3: expected a formula, found ')'", path.display())), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dot_and_export_files_are_written_and_deterministic() {
    let dir = std::env::temp_dir().join(format!("adviser-cli-dot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (dot, export) = (dir.join("a.dot"), dir.join("a.json"));
    let run = || {
        let o = adviser(&[
            "dfa",
            "--file",
            &study_spec(),
            "--dot",
            dot.to_str().unwrap(),
            "--export",
            export.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        (stdout(&o), std::fs::read(&dot).unwrap(), std::fs::read(&export).unwrap())
    };
    let first = run();
    assert_eq!(first, run());
    let dot_text = String::from_utf8(first.1).unwrap();
    assert!(dot_text.starts_with("digraph dfa {"));
    let v: serde_json::Value = serde_json::from_slice(&first.2).unwrap();
    assert_eq!(v["states"].as_array().unwrap().len(), 33);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn explicit_order_is_used_and_checked() {
    let o = adviser(&["dfa", "F a && F b", "--order", "b,a", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["propositions"], serde_json::json!(["b", "a"]));
    let o = adviser(&["dfa", "F a && F b", "--order", "a"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("proposition 'b' of the formula is missing"), "{}", stderr(&o));
}

#[test]
fn node_budget_failure_is_a_clear_error() {
    let o = adviser(&["dfa", "F a && F b && F c && F d && F e && F f", "--max-nodes", "10"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("automaton too large"), "{}", stderr(&o));
}

#[test]
fn missing_formula_is_a_usage_error() {
    let o = adviser(&["dfa"]);
    assert_eq!(o.status.code(), Some(2));
}
