//! The LTLf abstract syntax tree and its precedence-aware pretty-printer.

use std::fmt;

/// An LTLf formula as written by a user.
///
/// `And` and `Or` are n-ary (at least two operands): `a && b && c` parses to
/// one `And` with three operands, while `a && (b && c)` nests. Printing keeps
/// that distinction, so `parse(&f.to_string()) == Ok(f)` for every formula
/// whose propositions are valid identifiers.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Formula {
    /// `true`
    True,
    /// `false`
    False,
    /// An atomic proposition, `[a-z][a-z0-9_]*`.
    Prop(String),
    /// `!f`
    Not(Box<Formula>),
    /// `f1 && f2 && ...` (two or more operands).
    And(Vec<Formula>),
    /// `f1 || f2 || ...` (two or more operands).
    Or(Vec<Formula>),
    /// `f -> g` (right-associative).
    Implies(Box<Formula>, Box<Formula>),
    /// `f <-> g` (left-associative).
    Iff(Box<Formula>, Box<Formula>),
    /// `X f`: strong next, false at the last position.
    Next(Box<Formula>),
    /// `WX f`: weak next, true at the last position.
    WeakNext(Box<Formula>),
    /// `f U g` (right-associative).
    Until(Box<Formula>, Box<Formula>),
    /// `f R g` (also written `V`; right-associative).
    Release(Box<Formula>, Box<Formula>),
    /// `F f`: eventually.
    Eventually(Box<Formula>),
    /// `G f`: always.
    Always(Box<Formula>),
}

impl Formula {
    /// A proposition.
    pub fn prop(name: impl Into<String>) -> Formula {
        Formula::Prop(name.into())
    }

    /// `!self`
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> Formula {
        Formula::Not(Box::new(self))
    }

    /// The conjunction of `parts`: `true` when empty, the part itself when
    /// there is one, an n-ary `And` otherwise.
    pub fn and_all(parts: impl IntoIterator<Item = Formula>) -> Formula {
        let mut v: Vec<Formula> = parts.into_iter().collect();
        match v.len() {
            0 => Formula::True,
            1 => v.pop().unwrap_or(Formula::True),
            _ => Formula::And(v),
        }
    }

    /// The disjunction of `parts`: `false` when empty (see [`Formula::and_all`]).
    pub fn or_all(parts: impl IntoIterator<Item = Formula>) -> Formula {
        let mut v: Vec<Formula> = parts.into_iter().collect();
        match v.len() {
            0 => Formula::False,
            1 => v.pop().unwrap_or(Formula::False),
            _ => Formula::Or(v),
        }
    }

    /// `F self`
    pub fn eventually(self) -> Formula {
        Formula::Eventually(Box::new(self))
    }

    /// `G self`
    pub fn always(self) -> Formula {
        Formula::Always(Box::new(self))
    }

    /// `X self`
    pub fn next(self) -> Formula {
        Formula::Next(Box::new(self))
    }

    /// `self U other`
    pub fn until(self, other: Formula) -> Formula {
        Formula::Until(Box::new(self), Box::new(other))
    }

    /// The direct sub-formulas, left to right.
    pub fn children(&self) -> Vec<&Formula> {
        match self {
            Formula::True | Formula::False | Formula::Prop(_) => Vec::new(),
            Formula::Not(f) | Formula::Next(f) | Formula::WeakNext(f) | Formula::Eventually(f) | Formula::Always(f) => {
                vec![f]
            }
            Formula::And(fs) | Formula::Or(fs) => fs.iter().collect(),
            Formula::Implies(a, b) | Formula::Iff(a, b) | Formula::Until(a, b) | Formula::Release(a, b) => vec![a, b],
        }
    }

    /// The propositions of the formula, each once, in order of first
    /// appearance (left to right).
    pub fn propositions(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let mut seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
        let mut stack = vec![self];
        while let Some(f) = stack.pop() {
            if let Formula::Prop(p) = f
                && seen.insert(p.as_str())
            {
                out.push(p.clone());
            }
            // Push right-to-left so that the leftmost child is visited first.
            stack.extend(f.children().into_iter().rev());
        }
        out
    }

    /// Nesting depth: 1 for an atom. Iterative, so any depth is safe.
    pub fn depth(&self) -> usize {
        let mut max = 0;
        let mut stack = vec![(self, 1usize)];
        while let Some((f, d)) = stack.pop() {
            max = max.max(d);
            stack.extend(f.children().into_iter().map(|c| (c, d + 1)));
        }
        max
    }

    /// Whether the formula uses no temporal operator.
    pub fn is_propositional(&self) -> bool {
        match self {
            Formula::Next(_)
            | Formula::WeakNext(_)
            | Formula::Until(..)
            | Formula::Release(..)
            | Formula::Eventually(_)
            | Formula::Always(_) => false,
            f => f.children().iter().all(|c| c.is_propositional()),
        }
    }

    /// Binding strength used by the printer and mirrored by the parser:
    /// higher binds tighter.
    fn precedence(&self) -> u8 {
        match self {
            Formula::Iff(..) => 1,
            Formula::Implies(..) => 2,
            Formula::Or(_) => 3,
            Formula::And(_) => 4,
            Formula::Until(..) | Formula::Release(..) => 5,
            Formula::Not(_) | Formula::Next(_) | Formula::WeakNext(_) | Formula::Eventually(_) | Formula::Always(_) => {
                6
            }
            Formula::True | Formula::False | Formula::Prop(_) => 7,
        }
    }
}

/// Writes `f`, parenthesised when `paren` holds.
fn write_operand(out: &mut fmt::Formatter<'_>, f: &Formula, paren: bool) -> fmt::Result {
    if paren { write!(out, "({f})") } else { write!(out, "{f}") }
}

impl fmt::Display for Formula {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.precedence();
        match self {
            Formula::True => out.write_str("true"),
            Formula::False => out.write_str("false"),
            Formula::Prop(name) => out.write_str(name),
            Formula::Not(f) => {
                out.write_str("!")?;
                write_operand(out, f, f.precedence() < 6)
            }
            Formula::Next(f) | Formula::WeakNext(f) | Formula::Eventually(f) | Formula::Always(f) => {
                let kw = match self {
                    Formula::Next(_) => "X",
                    Formula::WeakNext(_) => "WX",
                    Formula::Eventually(_) => "F",
                    _ => "G",
                };
                if f.precedence() < 6 { write!(out, "{kw}({f})") } else { write!(out, "{kw} {f}") }
            }
            Formula::And(fs) | Formula::Or(fs) => {
                let sep = if matches!(self, Formula::And(_)) { " && " } else { " || " };
                for (i, f) in fs.iter().enumerate() {
                    if i > 0 {
                        out.write_str(sep)?;
                    }
                    // A nested operand of the same kind needs parentheses,
                    // or it would flatten into this one on re-parsing.
                    write_operand(out, f, f.precedence() <= p)?;
                }
                Ok(())
            }
            // Right-associative: the left operand needs parentheses at equal
            // precedence, the right one only below it.
            Formula::Implies(a, b) | Formula::Until(a, b) | Formula::Release(a, b) => {
                let op = match self {
                    Formula::Implies(..) => " -> ",
                    Formula::Until(..) => " U ",
                    _ => " R ",
                };
                write_operand(out, a, a.precedence() <= p)?;
                out.write_str(op)?;
                write_operand(out, b, b.precedence() < p)
            }
            // Left-associative.
            Formula::Iff(a, b) => {
                write_operand(out, a, a.precedence() < p)?;
                out.write_str(" <-> ")?;
                write_operand(out, b, b.precedence() <= p)
            }
        }
    }
}
