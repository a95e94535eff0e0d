//! What every plot shares: the font's family, the conditions' colours and
//! order, item labels, the legend row, quantiles and Poisson intervals.

use plotters::coord::Shift;
use plotters::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::data::Data;

/// The family every plot names.
pub(crate) const FAMILY: &str = "sans-serif";

/// One colour per condition, in level order (colour-blind safe: Okabe-Ito).
pub(crate) const PALETTE: [RGBColor; 4] =
    [RGBColor(0, 114, 178), RGBColor(213, 94, 0), RGBColor(0, 158, 115), RGBColor(204, 121, 167)];

/// The conditions present, in the analysis's (sorted) order.
pub(crate) fn levels(data: &Data) -> Vec<String> {
    let mut l: Vec<String> = data.rows.iter().map(|r| r.condition.clone()).collect();
    l.sort();
    l.dedup();
    l
}

/// An item's label by its poles: `IncompetentCompetent` -> `Incompetent – Competent`.
pub fn item_label(item: &str) -> String {
    let split = item.char_indices().skip(1).find(|(_, c)| c.is_ascii_uppercase()).map(|(i, _)| i);
    match split {
        Some(i) => format!("{} \u{2013} {}", &item[..i], &item[i..]),
        None => item.to_string(),
    }
}

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The `p` quantile of sorted `xs` (R's default, type 7).
pub fn quantile(xs: &[f64], p: f64) -> f64 {
    let h = (xs.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    xs[lo] + (h - lo as f64) * (xs[hi] - xs[lo])
}

/// Exact (Garwood) 95% interval of a Poisson mean from `total` counts over `n` units.
pub fn poisson_interval(total: f64, n: usize) -> (f64, f64) {
    let lo = if total > 0.0 { ChiSquared::new(2.0 * total).expect("df").inverse_cdf(0.025) / 2.0 } else { 0.0 };
    let hi = ChiSquared::new(2.0 * total + 2.0).expect("df").inverse_cdf(0.975) / 2.0;
    (lo / n as f64, hi / n as f64)
}

/// A legend row of colour swatches and labels, drawn left to right from
/// `(x, y)` (outside any plotted area).
pub(crate) fn legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    entries: &[(String, RGBColor)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let font = (FAMILY, 15).into_font().color(&BLACK);
    let mut at = x;
    for (label, color) in entries {
        root.draw(&Rectangle::new([(at, y - 7), (at + 14, y + 7)], color.filled()))?;
        root.draw(&Rectangle::new([(at, y - 7), (at + 14, y + 7)], BLACK.mix(0.5).stroke_width(1)))?;
        let (w, _) = root.estimate_text_size(label, &font)?;
        root.draw(&Text::new(
            label.clone(),
            (at + 20, y),
            font.clone().pos(plotters_backend::text_anchor::Pos::new(
                plotters_backend::text_anchor::HPos::Left,
                plotters_backend::text_anchor::VPos::Center,
            )),
        ))?;
        at += 20 + w as i32 + 24;
    }
    Ok(())
}
