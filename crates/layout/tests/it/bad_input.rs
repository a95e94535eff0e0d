//! Every class of scenario error, with the line and column it reports.

use layout::parse_scenario;

const GOOD_KITCHEN: &str = r##"[kitchen]
map = ["hH#", "...", "#S#", "...", "rR#"]
trays = [{ symbol = "S", ingredient = "salt" }]
"##;

/// Parse `src` and return (line, column, message) of the error.
fn err(src: &str) -> (usize, usize, String) {
    let e = parse_scenario(src).expect_err("must be rejected");
    let (l, c) = e.line_column(src);
    (l, c, e.message)
}

fn with_head(body: &str) -> String {
    format!("id = \"t\"\nformula = \"F salt_r\"\n{body}")
}

#[test]
fn the_good_base_parses() {
    parse_scenario(&with_head(GOOD_KITCHEN)).unwrap();
}

#[test]
fn unknown_map_symbol_points_at_the_character() {
    let src = with_head(&GOOD_KITCHEN.replace("\"#S#\"", "\"#SX\""));
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (4, 25), "{m}");
    assert!(m.contains("unknown map symbol `X`"), "{m}");
}

#[test]
fn unreachable_tray_is_reported_at_its_definition() {
    let src = with_head(
        "[kitchen]\nmap = [\"hH#\", \"...\", \"#S#\", \"...\", \"rR#\", \"T##\"]\ntrays = [{ symbol = \"S\", ingredient = \"salt\" },\n  { symbol = \"T\", ingredient = \"thyme\" }]\n",
    );
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (6, 3), "{m}");
    assert!(m.contains("tray `thyme`") && m.contains("cannot be reached"), "{m}");
}

#[test]
fn malformed_number_is_a_toml_error_with_position() {
    let src = with_head(&format!("{GOOD_KITCHEN}[robot]\nmove = {{ moved = 0.9.1, stayed = 0.1 }}\n"));
    let (l, c, _) = err(&src);
    assert_eq!(l, 7);
    assert!(c > 10, "{c}");
}

#[test]
fn probabilities_must_sum_to_one() {
    let src = with_head(&format!("{GOOD_KITCHEN}[robot]\nmove = {{ moved = 0.9, stayed = 0.2 }}\n"));
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (7, 8), "{m}");
    assert!(m.contains("sum to"), "{m}");
}

#[test]
fn probability_out_of_range_and_wrong_type() {
    let src = with_head(&format!("{GOOD_KITCHEN}[robot]\nmove = {{ moved = 1.5, stayed = -0.5 }}\n"));
    assert!(err(&src).2.contains("not between 0 and 1"));
    let src = with_head(&format!("{GOOD_KITCHEN}[robot]\nmove = {{ moved = \"most\" }}\n"));
    let (l, _, m) = err(&src);
    assert_eq!(l, 7, "{m}");
}

#[test]
fn unknown_outcome_name() {
    let src = with_head(&format!("{GOOD_KITCHEN}[robot]\nmove = {{ moved = 0.9, slipped = 0.1 }}\n"));
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (7, 23), "{m}");
    assert!(m.contains("unknown move outcome `slipped`"), "{m}");
}

#[test]
fn ragged_map_and_missing_start() {
    let src = with_head(&GOOD_KITCHEN.replace("\"...\", \"#S#\"", "\"....\", \"#S#\""));
    assert!(err(&src).2.contains("cells, the first row has 3"));
    let src = with_head(&GOOD_KITCHEN.replace("rR#", "r.#"));
    assert!(err(&src).2.contains("no robot start cell"));
}

#[test]
fn connected_floors_and_ambiguous_robot_cells() {
    let src = with_head(&GOOD_KITCHEN.replace("\"#S#\"", "\".S#\""));
    assert!(err(&src).2.contains("are connected"));
    let src = with_head(
        "[kitchen]\nmap = [\"hH#\", \"...\", \"#S#\", \"...\", \"#rR\"]\ntrays = [{ symbol = \"S\", ingredient = \"salt\" }]\n",
    );
    // (1,1) is next to the tray above and the plate below.
    assert!(err(&src).2.contains("could reach"), "{}", err(&src).2);
}

#[test]
fn unknown_fields_tables_and_explicit_mdp_errors() {
    let src = with_head(&format!("{GOOD_KITCHEN}colour = \"red\"\n"));
    assert!(err(&src).2.contains("unknown field"), "{}", err(&src).2);
    let mdp = "[mdp]\ninitial = \"a\"\nhuman_propositions = [\"x_h\"]\n[[mdp.states]]\nname = \"a\"\nactions = [{ name = \"go\", outcomes = { b = 1.0 } }]\n";
    let (l, c, m) = err(&with_head(mdp));
    assert_eq!((l, c), (8, 40), "{m}");
    assert!(m.contains("unknown state `b`"), "{m}");
    let mdp2 =
        mdp.replace("outcomes = { b = 1.0 }", "outcomes = { a = 1.0 }").replace("initial = \"a\"", "initial = \"z\"");
    assert!(err(&with_head(&mdp2)).2.contains("unknown initial state `z`"));
    assert!(err("id = \"t\"\nformula = \"a\"\n").2.contains("needs a `[kitchen]` or an `[mdp]`"));
}

#[test]
fn render_shows_file_line_column_and_caret() {
    let src = with_head(&GOOD_KITCHEN.replace("\"#S#\"", "\"#SX\""));
    let e = parse_scenario(&src).unwrap_err();
    let text = e.render("k.toml", &src);
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("k.toml:4:25: error: unknown map symbol"));
    assert_eq!(lines.next().unwrap(), "map = [\"hH#\", \"...\", \"#SX\", \"...\", \"rR#\"]");
    assert_eq!(lines.next().unwrap(), format!("{}^", " ".repeat(24)));
}

#[test]
fn arbitrary_text_never_panics() {
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(
        proptest::test_runner::Config { cases: 512, ..Default::default() },
        proptest::test_runner::TestRng::deterministic_rng(proptest::test_runner::RngAlgorithm::ChaCha),
    );
    let base = with_head(GOOD_KITCHEN);
    runner
        .run(&(0..base.len(), "[ -~\n]{0,8}"), |(at, insert)| {
            let at = base.floor_char_boundary(at);
            let src = format!("{}{}{}", &base[..at], insert, &base[at..]);
            if let Err(e) = parse_scenario(&src) {
                let _ = e.render("f.toml", &src);
            }
            Ok(())
        })
        .unwrap();
}
