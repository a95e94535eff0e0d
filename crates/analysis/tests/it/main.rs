//! Integration tests of the analysis crate: distribution functions against
//! published values and closed forms, textbook datasets with documented R
//! output, and bad input.

mod bad_input;
mod distributions;
mod four;
mod own_items;
mod textbook;

/// `|a - b| <= tol`, with a message.
#[track_caller]
pub fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} vs {b} (tolerance {tol})");
}
