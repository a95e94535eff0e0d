//! Lexer and recursive-descent parser for the ltlf2dfa/MONA-style LTLf syntax.
//!
//! Grammar, loosest binding first (unary operators bind tightest):
//!
//! ```text
//! iff     := implies ( "<->" implies )*          left-assoc
//! implies := or ( "->" implies )?                right-assoc
//! or      := and ( ("||" | "|") and )*           n-ary
//! and     := until ( ("&&" | "&") until )*       n-ary
//! until   := unary ( ("U" | "R" | "V") until )?  right-assoc
//! unary   := ("!" | "X" | "WX" | "G" | "F") unary | atom
//! atom    := "true" | "false" | prop | "(" iff ")"
//! prop    := [a-z][a-z0-9_]*
//! ```

use std::fmt;
use std::ops::Range;

use crate::syntax::Formula;

/// How deeply a formula may nest (parentheses, unary chains, `U`/`->`
/// chains). Deeper input is rejected with [`ParseErrorKind::TooDeep`] so that
/// no input can exhaust the stack of the parser or of later passes.
pub const MAX_DEPTH: usize = 256;

/// What went wrong while parsing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParseErrorKind {
    /// A character that starts no token.
    UnexpectedChar(char),
    /// An upper-case word that is not an operator (`X WX U R V G F`).
    UnknownOperator(String),
    /// A word that starts lower-case but has upper-case letters in it.
    BadProposition(String),
    /// A formula was expected (start of input, after an operator, after `(`).
    ExpectedFormula {
        /// What was found instead (`end of input` at the end).
        found: String,
    },
    /// A closing parenthesis was expected.
    ExpectedCloseParen {
        /// What was found instead.
        found: String,
    },
    /// A complete formula was followed by something that does not continue it.
    ExpectedOperator {
        /// What was found.
        found: String,
    },
    /// The formula nests deeper than [`MAX_DEPTH`].
    TooDeep,
}

/// A parse error with the byte span of the offending input.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{kind} at {}", span.start)]
pub struct ParseError {
    /// Byte range of the fault in the input (empty at end of input).
    pub span: Range<usize>,
    /// What went wrong.
    pub kind: ParseErrorKind,
}

impl fmt::Display for ParseErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParseErrorKind::UnexpectedChar(c) => write!(f, "unexpected character {c:?}"),
            ParseErrorKind::UnknownOperator(w) => {
                write!(f, "unknown operator '{w}' (operators are X, WX, U, R, V, G, F; propositions are lower-case)")
            }
            ParseErrorKind::BadProposition(w) => {
                write!(f, "invalid proposition '{w}' (propositions match [a-z][a-z0-9_]*)")
            }
            ParseErrorKind::ExpectedFormula { found } => write!(f, "expected a formula, found {found}"),
            ParseErrorKind::ExpectedCloseParen { found } => write!(f, "expected ')', found {found}"),
            ParseErrorKind::ExpectedOperator { found } => {
                write!(f, "expected an operator or end of input, found {found}")
            }
            ParseErrorKind::TooDeep => write!(f, "formula nested more than {MAX_DEPTH} levels deep"),
        }
    }
}

impl ParseError {
    /// The message followed by the line of `src` that holds the fault and a
    /// caret under it, e.g.
    ///
    /// ```text
    /// expected ')', found end of input at 9
    ///   F (a && b
    ///            ^
    /// ```
    pub fn render(&self, src: &str) -> String {
        let pos = self.span.start.min(src.len());
        let line_start = src[..pos].rfind('\n').map_or(0, |i| i + 1);
        let line_end = src[pos..].find('\n').map_or(src.len(), |i| pos + i);
        let line = &src[line_start..line_end];
        let (line_no, column) = self.line_column(src);
        let width = src[pos..self.span.end.clamp(pos, line_end)].chars().count().max(1);
        let mut out = format!("{self}\n");
        if line_no > 1 {
            out.push_str(&format!("  (line {line_no}, column {column})\n"));
        }
        out.push_str(&format!("  {line}\n  {}{}", " ".repeat(column - 1), "^".repeat(width)));
        out
    }

    /// The 1-based line and column (in characters) of the fault in `src`.
    ///
    /// ```
    /// let src = "F a &&\n  G (b ||\n  )";
    /// assert_eq!(ltlf::parse(src).unwrap_err().line_column(src), (3, 3));
    /// ```
    pub fn line_column(&self, src: &str) -> (usize, usize) {
        let pos = self.span.start.min(src.len());
        let line_start = src[..pos].rfind('\n').map_or(0, |i| i + 1);
        (src[..line_start].matches('\n').count() + 1, src[line_start..pos].chars().count() + 1)
    }
}

/// Parses an LTLf formula.
///
/// ```
/// let f = ltlf::parse("F a && G !(a && b)").unwrap();
/// assert_eq!(f.to_string(), "F a && G !(a && b)");
/// let err = ltlf::parse("F (a && b").unwrap_err();
/// assert_eq!(err.to_string(), "expected ')', found end of input at 9");
/// ```
pub fn parse(src: &str) -> Result<Formula, ParseError> {
    let tokens = lex(src)?;
    let mut p = Parser { tokens, pos: 0, depth: 0, src_len: src.len() };
    let f = p.iff()?;
    match p.peek() {
        None => Ok(f),
        Some(t) => Err(p.error_at(t.span.clone(), ParseErrorKind::ExpectedOperator { found: t.describe() })),
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Tok {
    True,
    False,
    Prop(String),
    Not,
    And,
    Or,
    Implies,
    Iff,
    Next,
    WeakNext,
    Until,
    Release,
    Eventually,
    Always,
    LParen,
    RParen,
}

#[derive(Clone, Debug)]
struct Token {
    tok: Tok,
    span: Range<usize>,
    text: String,
}

impl Token {
    fn describe(&self) -> String {
        format!("'{}'", self.text)
    }
}

fn lex(src: &str) -> Result<Vec<Token>, ParseError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        let two = if i + 1 < bytes.len() { &bytes[i..i + 2] } else { &bytes[i..i + 1] };
        let (tok, len) = match c {
            b'(' => (Tok::LParen, 1),
            b')' => (Tok::RParen, 1),
            b'!' => (Tok::Not, 1),
            b'&' if two == b"&&" => (Tok::And, 2),
            b'&' => (Tok::And, 1),
            b'|' if two == b"||" => (Tok::Or, 2),
            b'|' => (Tok::Or, 1),
            b'-' if two == b"->" => (Tok::Implies, 2),
            b'<' if bytes[i..].starts_with(b"<->") => (Tok::Iff, 3),
            c if c.is_ascii_alphabetic() => {
                let mut j = i;
                while j < bytes.len() && (bytes[j].is_ascii_alphanumeric() || bytes[j] == b'_') {
                    j += 1;
                }
                let word = &src[i..j];
                let tok = if c.is_ascii_uppercase() {
                    match word {
                        "X" => Tok::Next,
                        "WX" => Tok::WeakNext,
                        "U" => Tok::Until,
                        "R" | "V" => Tok::Release,
                        "G" => Tok::Always,
                        "F" => Tok::Eventually,
                        _ => {
                            return Err(ParseError {
                                span: i..j,
                                kind: ParseErrorKind::UnknownOperator(word.to_string()),
                            });
                        }
                    }
                } else if word.bytes().any(|b| b.is_ascii_uppercase()) {
                    return Err(ParseError { span: i..j, kind: ParseErrorKind::BadProposition(word.to_string()) });
                } else {
                    match word {
                        "true" => Tok::True,
                        "false" => Tok::False,
                        _ => Tok::Prop(word.to_string()),
                    }
                };
                (tok, j - i)
            }
            _ => {
                // Report the whole (possibly multi-byte) character.
                let ch = src[i..].chars().next().unwrap_or('\u{fffd}');
                return Err(ParseError { span: i..i + ch.len_utf8(), kind: ParseErrorKind::UnexpectedChar(ch) });
            }
        };
        i += len;
        out.push(Token { tok, span: start..i, text: src[start..i].to_string() });
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<Token>,
    pos: usize,
    depth: usize,
    src_len: usize,
}

impl Parser {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.pos)
    }

    fn peek_tok(&self) -> Option<&Tok> {
        self.peek().map(|t| &t.tok)
    }

    fn error_at(&self, span: Range<usize>, kind: ParseErrorKind) -> ParseError {
        ParseError { span, kind }
    }

    /// Span and description of the current token, or of the end of input.
    fn here(&self) -> (Range<usize>, String) {
        match self.peek() {
            Some(t) => (t.span.clone(), t.describe()),
            None => (self.src_len..self.src_len, "end of input".to_string()),
        }
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let (span, _) = self.here();
            return Err(self.error_at(span, ParseErrorKind::TooDeep));
        }
        Ok(())
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    fn iff(&mut self) -> Result<Formula, ParseError> {
        let mut left = self.implies()?;
        let mut chain = 0;
        while self.peek_tok() == Some(&Tok::Iff) {
            self.pos += 1;
            let right = self.implies()?;
            // A left-associative chain nests to the left: count its depth.
            chain += 1;
            if chain > MAX_DEPTH {
                let (span, _) = self.here();
                return Err(self.error_at(span, ParseErrorKind::TooDeep));
            }
            left = Formula::Iff(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn implies(&mut self) -> Result<Formula, ParseError> {
        let left = self.or()?;
        if self.peek_tok() == Some(&Tok::Implies) {
            self.pos += 1;
            self.enter()?;
            let right = self.implies()?;
            self.leave();
            return Ok(Formula::Implies(Box::new(left), Box::new(right)));
        }
        Ok(left)
    }

    fn or(&mut self) -> Result<Formula, ParseError> {
        let first = self.and()?;
        let mut parts = vec![first];
        while self.peek_tok() == Some(&Tok::Or) {
            self.pos += 1;
            parts.push(self.and()?);
        }
        Ok(Formula::or_all(parts))
    }

    fn and(&mut self) -> Result<Formula, ParseError> {
        let first = self.until()?;
        let mut parts = vec![first];
        while self.peek_tok() == Some(&Tok::And) {
            self.pos += 1;
            parts.push(self.until()?);
        }
        Ok(Formula::and_all(parts))
    }

    fn until(&mut self) -> Result<Formula, ParseError> {
        let left = self.unary()?;
        let op = match self.peek_tok() {
            Some(Tok::Until) => Tok::Until,
            Some(Tok::Release) => Tok::Release,
            _ => return Ok(left),
        };
        self.pos += 1;
        self.enter()?;
        let right = self.until()?;
        self.leave();
        Ok(match op {
            Tok::Until => Formula::Until(Box::new(left), Box::new(right)),
            _ => Formula::Release(Box::new(left), Box::new(right)),
        })
    }

    fn unary(&mut self) -> Result<Formula, ParseError> {
        let make: fn(Box<Formula>) -> Formula = match self.peek_tok() {
            Some(Tok::Not) => Formula::Not,
            Some(Tok::Next) => Formula::Next,
            Some(Tok::WeakNext) => Formula::WeakNext,
            Some(Tok::Always) => Formula::Always,
            Some(Tok::Eventually) => Formula::Eventually,
            _ => return self.atom(),
        };
        self.pos += 1;
        self.enter()?;
        let inner = self.unary()?;
        self.leave();
        Ok(make(Box::new(inner)))
    }

    fn atom(&mut self) -> Result<Formula, ParseError> {
        let (span, found) = self.here();
        let Some(tok) = self.peek_tok().cloned() else {
            return Err(self.error_at(span, ParseErrorKind::ExpectedFormula { found }));
        };
        match tok {
            Tok::True => {
                self.pos += 1;
                Ok(Formula::True)
            }
            Tok::False => {
                self.pos += 1;
                Ok(Formula::False)
            }
            Tok::Prop(name) => {
                self.pos += 1;
                Ok(Formula::Prop(name))
            }
            Tok::LParen => {
                self.pos += 1;
                self.enter()?;
                let inner = self.iff()?;
                self.leave();
                if self.peek_tok() == Some(&Tok::RParen) {
                    self.pos += 1;
                    Ok(inner)
                } else {
                    let (span, found) = self.here();
                    Err(self.error_at(span, ParseErrorKind::ExpectedCloseParen { found }))
                }
            }
            _ => Err(self.error_at(span, ParseErrorKind::ExpectedFormula { found })),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_unary_binds_tightest() {
        let f = parse("G a U b").unwrap();
        assert_eq!(f, Formula::Until(Box::new(Formula::prop("a").always()), Box::new(Formula::prop("b"))));
    }

    #[test]
    fn implies_is_right_associative_and_iff_left() {
        assert_eq!(parse("a -> b -> c").unwrap().to_string(), "a -> b -> c");
        assert_eq!(parse("(a -> b) -> c").unwrap().to_string(), "(a -> b) -> c");
        assert_eq!(parse("a <-> b <-> c").unwrap().to_string(), "a <-> b <-> c");
        assert_eq!(parse("a <-> (b <-> c)").unwrap().to_string(), "a <-> (b <-> c)");
    }

    #[test]
    fn nested_and_keeps_its_parentheses() {
        let f = parse("a && (b && c)").unwrap();
        assert_eq!(f.to_string(), "a && (b && c)");
        assert_ne!(f, parse("a && b && c").unwrap());
    }

    #[test]
    fn single_ampersand_and_v_are_synonyms() {
        assert_eq!(parse("a & b | c").unwrap(), parse("a && b || c").unwrap());
        assert_eq!(parse("a V b").unwrap(), parse("a R b").unwrap());
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let src = "(".repeat(100_000);
        assert_eq!(parse(&src).unwrap_err().kind, ParseErrorKind::TooDeep);
        let src = "!".repeat(100_000) + "a";
        assert_eq!(parse(&src).unwrap_err().kind, ParseErrorKind::TooDeep);
        let src = vec!["a"; 100_000].join(" <-> ");
        assert_eq!(parse(&src).unwrap_err().kind, ParseErrorKind::TooDeep);
    }

    #[test]
    fn long_flat_conjunctions_are_fine() {
        let src = (0..10_000).map(|i| format!("F p{i}")).collect::<Vec<_>>().join(" && ");
        let f = parse(&src).unwrap();
        assert_eq!(f.depth(), 3);
    }

    #[test]
    fn render_puts_caret_under_fault() {
        let src = "F (a && b";
        let e = parse(src).unwrap_err();
        assert_eq!(e.render(src), "expected ')', found end of input at 9\n  F (a && b\n           ^");
    }

    #[test]
    fn render_counts_characters_not_bytes() {
        let src = "a && é";
        let e = parse(src).unwrap_err();
        assert_eq!(e.span, 5..7);
        assert_eq!(e.render(src), "unexpected character 'é' at 5\n  a && é\n       ^");
    }
}
