//! Plots (plotters, SVG and PNG alike): the questionnaire as diverging
//! stacked bars per item and condition (the convention for Likert data) and
//! as box plots, violations per condition with exact Poisson 95% intervals,
//! and burgers per condition (human and robot). Text is DejaVu Sans,
//! embedded (`fonts/`), so a PNG needs no system font; legends sit outside
//! the plotted area; items are labelled by their poles ("Incompetent –
//! Competent").

mod bars;
mod likert;
mod style;

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::Data;

use self::style::{DrawResult, FAMILY, levels};
pub use self::style::{item_label, poisson_interval, quantile};

/// The embedded font (a Latin-1 subset of DejaVu Sans).
const FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans-Latin1.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is ours and valid; a failure would show as missing text, caught by the tests.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {file}: {message}")]
pub struct PlotError {
    /// The file.
    pub file: String,
    /// What went wrong.
    pub message: String,
}

/// A plot: its file name, its size, and whether the data has what it needs.
struct Plot {
    name: &'static str,
    size: (u32, u32),
    wanted: bool,
}

fn plots(data: &Data) -> Vec<Plot> {
    let items = likert::items(data).len() as u32;
    let conditions = levels(data).len() as u32;
    let tall = likert::height(items, conditions);
    vec![
        Plot { name: "likert", size: (1000, tall), wanted: items > 0 },
        Plot { name: "likert-boxplots", size: (1000, tall), wanted: items > 0 },
        Plot { name: "violations", size: (800, 560), wanted: true },
        Plot { name: "burgers", size: (800, 560), wanted: true },
    ]
}

fn draw<DB: DrawingBackend>(name: &str, root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    match name {
        "likert" => likert::diverging(root, data),
        "likert-boxplots" => likert::boxplots(root, data),
        "violations" => bars::violations(root, data),
        _ => bars::burgers(root, data),
    }
}

/// Every plot the data allows, as SVG text: (name, SVG).
pub fn svg_plots(data: &Data) -> Result<Vec<(String, String)>, PlotError> {
    register_font();
    let mut out = Vec::new();
    for p in plots(data).into_iter().filter(|p| p.wanted) {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, p.size).into_drawing_area();
            draw(p.name, &root, data)
                .map_err(|e| PlotError { file: format!("{}.svg", p.name), message: e.to_string() })?;
        }
        out.push((p.name.to_string(), svg));
    }
    Ok(out)
}

/// Write every plot the data allows as SVG and PNG into `dir`; returns the
/// files written (the questionnaire plots only with questionnaire data).
pub fn write_plots(data: &Data, dir: &Path) -> Result<Vec<String>, PlotError> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| PlotError { file: dir.display().to_string(), message: e.to_string() })?;
    let mut out = Vec::new();
    for p in plots(data).into_iter().filter(|p| p.wanted) {
        for ext in ["svg", "png"] {
            let file = dir.join(format!("{}.{ext}", p.name));
            let err =
                |e: Box<dyn std::error::Error>| PlotError { file: file.display().to_string(), message: e.to_string() };
            if ext == "svg" {
                let root = SVGBackend::new(&file, p.size).into_drawing_area();
                draw(p.name, &root, data).map_err(err)?;
            } else {
                let root = BitMapBackend::new(&file, p.size).into_drawing_area();
                draw(p.name, &root, data).map_err(err)?;
            }
            out.push(file.display().to_string());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_are_labelled_by_their_poles() {
        assert_eq!(item_label("IncompetentCompetent"), "Incompetent \u{2013} Competent");
        assert_eq!(item_label("UnrestrictiveRestrictive"), "Unrestrictive \u{2013} Restrictive");
        assert_eq!(item_label("single"), "single");
        for item in crate::data::ITEMS {
            assert_eq!(item_label(item).matches('\u{2013}').count(), 1, "{item}");
        }
    }
}
