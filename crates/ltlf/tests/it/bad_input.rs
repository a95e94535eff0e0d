//! Malformed formulas: each gives the expected error at the expected byte.

use ltlf::{ParseErrorKind as K, parse};

/// What kind of error is expected.
#[derive(Debug)]
enum Expect {
    Formula,
    CloseParen,
    Operator,
    Char(char),
    UnknownOp,
    BadProp,
}

fn matches(kind: &K, e: &Expect) -> bool {
    match (kind, e) {
        (K::ExpectedFormula { .. }, Expect::Formula)
        | (K::ExpectedCloseParen { .. }, Expect::CloseParen)
        | (K::ExpectedOperator { .. }, Expect::Operator)
        | (K::UnknownOperator(_), Expect::UnknownOp)
        | (K::BadProposition(_), Expect::BadProp) => true,
        (K::UnexpectedChar(c), Expect::Char(d)) => c == d,
        _ => false,
    }
}

#[test]
fn malformed_formulas_report_the_fault_position() {
    use Expect::*;
    let cases: &[(&str, usize, Expect)] = &[
        ("", 0, Formula),
        ("   ", 3, Formula),
        ("a &&", 4, Formula),
        ("F (a && b", 9, CloseParen),
        ("(a || b", 7, CloseParen),
        ("a b", 2, Operator),
        ("a)", 1, Operator),
        (")", 0, Formula),
        ("F", 1, Formula),
        ("a U", 3, Formula),
        ("A", 0, UnknownOp),
        ("Foo && a", 0, UnknownOp),
        ("WXa", 0, UnknownOp),
        ("aB", 0, BadProp),
        ("a = b", 2, Char('=')),
        ("a - b", 2, Char('-')),
        ("a <- b", 2, Char('<')),
        ("1a", 0, Char('1')),
        ("_a", 0, Char('_')),
        ("a && é", 5, Char('é')),
        ("G !(a && b))", 11, Operator),
        ("()", 1, Formula),
        ("a && && b", 5, Formula),
        ("!(", 2, Formula),
        ("a -> ", 5, Formula),
        ("x U (y R)", 8, Formula),
        ("X X", 3, Formula),
        ("a &&& b", 4, Formula),
        ("a U b U", 7, Formula),
        ("F a1 && G !(a1 && b1) && F (c || )", 33, Formula),
        ("G (a -> F b) (c)", 13, Operator),
        ("F (a && (b || c)", 16, CloseParen),
    ];
    assert!(cases.len() >= 20);
    for (src, pos, expect) in cases {
        let err = parse(src).expect_err(src);
        assert_eq!(err.span.start, *pos, "{src:?}: {err}");
        assert!(matches(&err.kind, expect), "{src:?}: expected {expect:?}, got {:?}", err.kind);
        // The message names the position, and the rendering puts the caret
        // under it.
        assert!(err.to_string().ends_with(&format!(" at {pos}")), "{err}");
        let rendered = err.render(src);
        let caret_line = rendered.lines().last().unwrap();
        let column = src[..*pos].chars().count();
        assert_eq!(caret_line.find('^'), Some(2 + column), "{rendered}");
    }
}

#[test]
fn the_issue_example_message() {
    let err = parse("F (a && b) && (c").unwrap_err();
    assert_eq!(err.to_string(), "expected ')', found end of input at 16");
    let err = parse("F (a && b) && (c d").unwrap_err();
    assert_eq!(err.to_string(), "expected ')', found 'd' at 17");
}

#[test]
fn multi_line_input_reports_line_and_column() {
    let src = "F a &&\n  G (b ||\n  )";
    let err = parse(src).unwrap_err();
    let r = err.render(src);
    assert!(r.contains("(line 3, column 3)"), "{r}");
    assert!(r.ends_with("  )\n    ^"), "{r}");
}
