//! Reading a scenario file: errors that point into the source (a byte
//! span, rendered as `FILE:LINE:COL` with a caret), and the readers every
//! part of a scenario shares (probabilities as written, distributions,
//! names, where a string's text starts).

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};
use toml::Spanned;

/// A scenario error: a message and the byte range it is about.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    /// What is wrong.
    pub message: String,
    /// Where, as a byte range of the source; `None` for the whole file.
    pub span: Option<Range<usize>>,
}

impl ScenarioError {
    /// An error about `span`.
    pub fn at(span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError { message: message.into(), span: Some(span) }
    }

    /// An error about the whole file.
    pub fn whole(message: impl Into<String>) -> ScenarioError {
        ScenarioError { message: message.into(), span: None }
    }

    /// 1-based line and column of the error start in `src` (columns count characters).
    pub fn line_column(&self, src: &str) -> (usize, usize) {
        line_column(src, self.span.as_ref().map_or(0, |s| s.start))
    }

    /// `FILE:LINE:COL: error: MESSAGE`, then the source line with a caret.
    pub fn render(&self, file: &str, src: &str) -> String {
        let (line, col) = self.line_column(src);
        let text = src.lines().nth(line - 1).unwrap_or("");
        let width = self.span.as_ref().map_or(1, |s| src.get(s.clone()).map_or(1, |t| t.chars().count().clamp(1, 60)));
        let width = width.min(text.chars().count().saturating_sub(col - 1).max(1));
        format!("{file}:{line}:{col}: error: {}\n{text}\n{}{}", self.message, " ".repeat(col - 1), "^".repeat(width))
    }
}

/// 1-based (line, column) of byte `offset` in `src`.
pub fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..src.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// A probability as written: integer or float.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Num(pub(crate) f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Num, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
                Ok(Num(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

/// Tolerance for probabilities summing to one.
const SUM_TOLERANCE: f64 = 1e-9;

/// Where the text of a string value starts inside its span (after the quotes),
/// when the source holds it verbatim.
pub(crate) fn text_offset(src: &str, span: &Range<usize>, text: &str) -> usize {
    src.get(span.clone()).and_then(|raw| raw.find(text)).map_or(span.start, |i| span.start + i)
}

pub(crate) fn check_distribution(
    dist: &Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>,
    allowed: &[&str],
    what: &str,
) -> Result<BTreeMap<String, f64>, ScenarioError> {
    let mut out = BTreeMap::new();
    let mut sum = 0.0;
    for (k, v) in dist.get_ref() {
        if !allowed.is_empty() && !allowed.contains(&k.get_ref().as_str()) {
            return Err(ScenarioError::at(
                k.span(),
                format!("unknown {what} outcome `{}`; expected one of: {}", k.get_ref(), allowed.join(", ")),
            ));
        }
        let p = v.get_ref().0;
        if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
            return Err(ScenarioError::at(v.span(), format!("probability {p} is not between 0 and 1")));
        }
        sum += p;
        out.insert(k.get_ref().clone(), p);
    }
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        return Err(ScenarioError::at(dist.span(), format!("{what} probabilities sum to {sum}, not 1")));
    }
    Ok(out)
}

pub(crate) fn check_name(s: &Spanned<String>, what: &str) -> Result<(), ScenarioError> {
    let name = s.get_ref();
    let ok = !name.is_empty()
        && name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(ScenarioError::at(
            s.span(),
            format!("{what} `{name}` must be letters, digits and `_`, starting with a letter"),
        ))
    }
}
