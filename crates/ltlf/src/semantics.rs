//! Reference finite-trace semantics (De Giacomo & Vardi 2013), the oracle the
//! DFA construction is tested against.
//!
//! This module is a direct transcription of the definitions, position by
//! position, and shares no code with the automaton construction.
//!
//! On a non-empty trace `w = w_0 ... w_{n-1}` and a position `0 <= i < n`:
//! `X f` holds iff `i + 1 < n` and `f` holds at `i + 1`; `WX f` holds iff
//! `i + 1 = n` or `f` holds at `i + 1`; `f U g` holds iff some `j >= i` has
//! `g` at `j` and `f` at every `k` in `i..j`; `f R g` iff `!(!f U !g)`;
//! `F f` iff `true U f`; `G f` iff `!F !f`. A trace satisfies a formula when
//! the formula holds at position 0.
//!
//! The empty trace follows the rule of MONA's LTLf translation: propositions,
//! `X`, `F` and `U` are false there, `WX`, `G` and `R` true, and the Boolean
//! connectives are as usual.

use crate::syntax::Formula;

/// A letter of a trace: bit `i` is the truth value of the `i`-th proposition
/// of the list the evaluator was given.
pub type Letter = u64;

/// Whether `trace` satisfies `f`. `props` maps bit positions of the letters to
/// proposition names (at most 64); a proposition of `f` that is not in
/// `props` is false everywhere.
///
/// ```
/// use ltlf::{parse, semantics::satisfies};
/// let f = parse("a U b").unwrap();
/// assert!(satisfies(&f, &["a", "b"], &[0b01, 0b01, 0b10]));
/// assert!(!satisfies(&f, &["a", "b"], &[0b01, 0b00, 0b10]));
/// assert!(!satisfies(&f, &["a", "b"], &[])); // U is false on the empty trace
/// ```
pub fn satisfies(f: &Formula, props: &[&str], trace: &[Letter]) -> bool {
    if trace.is_empty() {
        return holds_on_empty(f);
    }
    let table = truth(f, props, trace);
    table[0]
}

/// The truth value of `f` on the empty trace (MONA's rule, see module docs).
pub fn holds_on_empty(f: &Formula) -> bool {
    match f {
        Formula::True => true,
        Formula::False | Formula::Prop(_) => false,
        Formula::Not(g) => !holds_on_empty(g),
        Formula::And(gs) => gs.iter().all(holds_on_empty),
        Formula::Or(gs) => gs.iter().any(holds_on_empty),
        Formula::Implies(a, b) => !holds_on_empty(a) || holds_on_empty(b),
        Formula::Iff(a, b) => holds_on_empty(a) == holds_on_empty(b),
        Formula::Next(_) | Formula::Eventually(_) | Formula::Until(..) => false,
        Formula::WeakNext(_) | Formula::Always(_) | Formula::Release(..) => true,
    }
}

/// The truth value of `f` at every position of a non-empty trace.
fn truth(f: &Formula, props: &[&str], w: &[Letter]) -> Vec<bool> {
    let n = w.len();
    match f {
        Formula::True => vec![true; n],
        Formula::False => vec![false; n],
        Formula::Prop(p) => match props.iter().position(|q| q == p) {
            Some(bit) if bit < 64 => w.iter().map(|l| l >> bit & 1 == 1).collect(),
            _ => vec![false; n],
        },
        Formula::Not(g) => truth(g, props, w).into_iter().map(|b| !b).collect(),
        Formula::And(gs) => {
            let tables: Vec<Vec<bool>> = gs.iter().map(|g| truth(g, props, w)).collect();
            (0..n).map(|i| tables.iter().all(|t| t[i])).collect()
        }
        Formula::Or(gs) => {
            let tables: Vec<Vec<bool>> = gs.iter().map(|g| truth(g, props, w)).collect();
            (0..n).map(|i| tables.iter().any(|t| t[i])).collect()
        }
        Formula::Implies(a, b) => {
            let (ta, tb) = (truth(a, props, w), truth(b, props, w));
            (0..n).map(|i| !ta[i] || tb[i]).collect()
        }
        Formula::Iff(a, b) => {
            let (ta, tb) = (truth(a, props, w), truth(b, props, w));
            (0..n).map(|i| ta[i] == tb[i]).collect()
        }
        Formula::Next(g) => {
            let t = truth(g, props, w);
            (0..n).map(|i| i + 1 < n && t[i + 1]).collect()
        }
        Formula::WeakNext(g) => {
            let t = truth(g, props, w);
            (0..n).map(|i| i + 1 == n || t[i + 1]).collect()
        }
        Formula::Until(a, b) => {
            let (ta, tb) = (truth(a, props, w), truth(b, props, w));
            (0..n).map(|i| (i..n).any(|j| tb[j] && (i..j).all(|k| ta[k]))).collect()
        }
        Formula::Release(a, b) => {
            // f R g: g holds up to and including the first position where f
            // holds, or everywhere if f never holds.
            let (ta, tb) = (truth(a, props, w), truth(b, props, w));
            (0..n).map(|i| (i..n).all(|j| tb[j] || (i..j).any(|k| ta[k]))).collect()
        }
        Formula::Eventually(g) => {
            let t = truth(g, props, w);
            (0..n).map(|i| (i..n).any(|j| t[j])).collect()
        }
        Formula::Always(g) => {
            let t = truth(g, props, w);
            (0..n).map(|i| (i..n).all(|j| t[j])).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse;

    fn sat(src: &str, trace: &[Letter]) -> bool {
        satisfies(&parse(src).unwrap(), &["a", "b"], trace)
    }

    #[test]
    fn next_is_strong_and_weak_next_is_weak() {
        assert!(!sat("X a", &[0b01]));
        assert!(sat("WX a", &[0b00]));
        assert!(sat("X a", &[0b00, 0b01]));
        assert!(!sat("WX a", &[0b00, 0b00]));
    }

    #[test]
    fn empty_trace_follows_mona() {
        for (src, expected) in [
            ("G a", true),
            ("!a", true),
            ("F a", false),
            ("a", false),
            ("X a", false),
            ("WX a", true),
            ("a U b", false),
            ("a R b", true),
            ("!(F a)", true),
        ] {
            assert_eq!(sat(src, &[]), expected, "{src}");
        }
    }

    #[test]
    fn release_is_dual_of_until() {
        for trace in [&[0b00u64, 0b10][..], &[0b10, 0b11, 0b00], &[0b10, 0b10], &[0b01]] {
            assert_eq!(sat("a R b", trace), sat("!(!a U !b)", trace), "{trace:?}");
        }
    }
}
