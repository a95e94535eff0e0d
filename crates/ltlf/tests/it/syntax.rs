//! Printing and re-parsing; the parser never panics.

use ltlf::{Formula, parse};
use proptest::prelude::*;

use crate::strategies::{PROPS, config, formula};

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn parse_of_print_is_identity(f in formula(&PROPS, 6)) {
        let printed = f.to_string();
        prop_assert_eq!(parse(&printed), Ok(f), "{}", printed);
    }

    #[test]
    fn parser_never_panics_on_arbitrary_strings(s in "\\PC{0,40}") {
        let _ = parse(&s);
    }

    /// Strings made of the grammar's own tokens reach deep into the parser.
    #[test]
    fn parser_never_panics_on_token_soup(
        toks in proptest::collection::vec(
            proptest::sample::select(vec![
                "a", "b1", "true", "false", "!", "&&", "&", "||", "|", "->", "<->", "<-", "-", "X", "WX", "U",
                "R", "V", "G", "F", "(", ")", " ", "Foo", "aB", "=", "é",
            ]),
            0..30,
        )
    ) {
        let s: String = toks.concat();
        if let Err(e) = parse(&s) {
            // Errors point inside (or just past) the input, and render.
            prop_assert!(e.span.start <= s.len() && e.span.end <= s.len());
            let _ = e.render(&s);
        }
    }
}

#[test]
fn printing_minimises_parentheses_but_keeps_structure() {
    for (src, printed) in [
        ("((a))", "a"),
        ("!(a)", "!a"),
        ("!(a && b)", "!(a && b)"),
        ("(a U b) U c", "(a U b) U c"),
        ("a U (b U c)", "a U b U c"),
        ("G (F a)", "G F a"),
        ("X(a || b)", "X(a || b)"),
        ("a || b && c", "a || b && c"),
        ("(a || b) && c", "(a || b) && c"),
        ("a -> (b -> c)", "a -> b -> c"),
        ("a V b", "a R b"),
        ("a & b | c", "a && b || c"),
    ] {
        let f = parse(src).unwrap();
        assert_eq!(f.to_string(), printed, "{src}");
        assert_eq!(parse(printed).unwrap(), f);
    }
}

#[test]
fn propositions_in_first_appearance_order() {
    let f = parse("G (c -> F b) && a U c").unwrap();
    assert_eq!(f.propositions(), ["c", "b", "a"]);
    assert_eq!(Formula::and_all(vec![]), Formula::True);
}
