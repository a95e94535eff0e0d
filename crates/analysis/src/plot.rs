//! Plots (plotters, SVG and PNG): Likert items by condition (box plots),
//! violations per condition with exact Poisson 95% intervals, and burgers per
//! condition (human and robot). PNG text uses the crate's own pixel font.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontTransform};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::{Data, ITEMS};

/// A bitmap backend that draws text with [`crate::font`] instead of a system font.
struct PixelText<'a>(BitMapBackend<'a>);

type Err<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for PixelText<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;
    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), Err<'a>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), Err<'a>> {
        self.0.present()
    }
    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), Err<'a>> {
        self.0.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(&mut self, a: BackendCoord, b: BackendCoord, s: &S) -> Result<(), Err<'a>> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Result<(), Err<'a>> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn draw_circle<S: BackendStyle>(&mut self, c: BackendCoord, r: u32, s: &S, fill: bool) -> Result<(), Err<'a>> {
        self.0.draw_circle(c, r, s, fill)
    }
    fn estimate_text_size<T: BackendTextStyle>(&self, text: &str, style: &T) -> Result<(u32, u32), Err<'a>> {
        let k = scale(style.size());
        let (w, h) = (crate::font::width(text, k), crate::font::height(k));
        Ok(match style.transform() {
            FontTransform::Rotate90 | FontTransform::Rotate270 => (h, w),
            _ => (w, h),
        })
    }
    fn draw_text<T: BackendTextStyle>(&mut self, text: &str, style: &T, pos: BackendCoord) -> Result<(), Err<'a>> {
        let k = scale(style.size());
        let (w, h) = (crate::font::width(text, k) as i32, crate::font::height(k) as i32);
        let a = style.anchor();
        let dx = match a.h_pos {
            HPos::Left => 0,
            HPos::Center => w / 2,
            HPos::Right => w,
        };
        let dy = match a.v_pos {
            VPos::Top => 0,
            VPos::Center => h / 2,
            VPos::Bottom => h,
        };
        let color = style.color();
        for (x, y) in crate::font::pixels(text, k) {
            let (x, y) = (x as i32 - dx, y as i32 - dy);
            let p = match style.transform() {
                FontTransform::Rotate270 => (pos.0 + y, pos.1 - x),
                FontTransform::Rotate90 => (pos.0 - y, pos.1 + x),
                _ => (pos.0 + x, pos.1 + y),
            };
            self.0.draw_pixel(p, color)?;
        }
        Ok(())
    }
}

fn scale(size: f64) -> u32 {
    ((size / 9.0).round() as u32).max(1)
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

const PALETTE: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

fn levels(data: &Data) -> Vec<String> {
    let mut l: Vec<String> = data.rows.iter().map(|r| r.condition.clone()).collect();
    l.sort();
    l.dedup();
    l
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn likert<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    let items: Vec<&str> = ITEMS.iter().copied().filter(|i| data.items.iter().any(|x| x == i)).collect();
    root.fill(&WHITE)?;
    let n = items.len().max(1);
    let mut chart = ChartBuilder::on(root)
        .caption("Questionnaire answers by condition", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(170)
        .y_label_area_size(40)
        .build_cartesian_2d(0f32..(n * (lv.len() + 1)) as f32, 0.5f32..5.5f32)?;
    chart.configure_mesh().disable_x_mesh().x_labels(0).y_labels(5).y_desc("rating (1-5)").draw()?;
    for (ii, item) in items.iter().enumerate() {
        for (ci, c) in lv.iter().enumerate() {
            let mut xs: Vec<f64> =
                data.rows.iter().filter(|r| r.condition == *c).filter_map(|r| r.items.get(*item).copied()).collect();
            if xs.is_empty() {
                continue;
            }
            xs.sort_by(f64::total_cmp);
            let (q1, med, q3) = (quantile(&xs, 0.25), quantile(&xs, 0.5), quantile(&xs, 0.75));
            let iqr = q3 - q1;
            // Whiskers to the most extreme answers within 1.5 IQR of the box (as R's boxplot).
            let lo = xs.iter().copied().find(|&v| v >= q1 - 1.5 * iqr).unwrap_or(q1);
            let hi = xs.iter().rev().copied().find(|&v| v <= q3 + 1.5 * iqr).unwrap_or(q3);
            let x = (ii * (lv.len() + 1) + ci) as f32 + 0.5;
            let color = PALETTE[ci % PALETTE.len()];
            let f = |v: f64| v as f32;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.35, f(q1)), (x + 0.35, f(q3))],
                color.mix(0.35).filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.35, f(q1)), (x + 0.35, f(q3))],
                plotters::style::Color::stroke_width(&color, 1),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - 0.35, f(med)), (x + 0.35, f(med))],
                plotters::style::Color::stroke_width(&color, 3),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, f(q3)), (x, f(hi))],
                plotters::style::Color::stroke_width(&color, 1),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, f(q1)), (x, f(lo))],
                plotters::style::Color::stroke_width(&color, 1),
            )))?;
            for v in xs.iter().filter(|&&v| v < lo || v > hi) {
                chart.draw_series(std::iter::once(Circle::new(
                    (x, f(*v)),
                    3,
                    plotters::style::Color::stroke_width(&color, 1),
                )))?;
            }
        }
        let x = (ii * (lv.len() + 1)) as f32 + lv.len() as f32 / 2.0;
        let (px, py) = chart.backend_coord(&(x, 0.5f32));
        let style = ("sans-serif", 12)
            .into_font()
            .transform(FontTransform::Rotate90)
            .color(&BLACK)
            .pos(plotters_backend::text_anchor::Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(item.to_string(), (px, py + 8), style))?;
    }
    for (ci, c) in lv.iter().enumerate() {
        let color = PALETTE[ci % PALETTE.len()];
        chart
            .draw_series(std::iter::once(Rectangle::new([(0.0, 0.5), (0.0, 0.5)], color)))?
            .label(c.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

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

/// The frame of a bar chart with one segment per condition.
type Bars<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordusize>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

fn bar_frame<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    names: &[String],
    top: f64,
) -> Result<Bars<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((0..names.len() - 1).into_segmented(), 0f64..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .y_desc(y_desc)
        .draw()?;
    Ok(chart)
}

fn violations<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    root.fill(&WHITE)?;
    let stats: Vec<(f64, (f64, f64))> = lv
        .iter()
        .map(|c| {
            let xs: Vec<f64> = data.rows.iter().filter(|r| r.condition == *c).filter_map(|r| r.violations).collect();
            let total: f64 = xs.iter().sum();
            let n = xs.len().max(1);
            (total / n as f64, poisson_interval(total, n))
        })
        .collect();
    let top = stats.iter().map(|s| s.1.1).fold(1.0, f64::max) * 1.15;
    let mut chart = bar_frame(root, "Violations per participant (mean, exact 95% CI)", "violations", &lv, top)?;
    for (i, (mean, (lo, hi))) in stats.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        chart.draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(i), 0.0), (SegmentValue::Exact(i + 1), *mean)],
            color.mix(0.6).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(SegmentValue::CenterOf(i), *lo), (SegmentValue::CenterOf(i), *hi)],
            plotters::style::Color::stroke_width(&BLACK, 2),
        )))?;
    }
    root.present()?;
    Ok(())
}

fn burgers<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    root.fill(&WHITE)?;
    let sums: Vec<(f64, f64)> = lv
        .iter()
        .map(|c| {
            let rows = data.rows.iter().filter(|r| r.condition == *c);
            rows.fold((0.0, 0.0), |(h, r), row| {
                (h + row.human_burgers.unwrap_or(0.0), r + row.robot_burgers.unwrap_or(0.0))
            })
        })
        .collect();
    let top = sums.iter().map(|s| s.0 + s.1).fold(1.0, f64::max) * 1.15;
    let mut chart = bar_frame(root, "Burgers per condition (human + robot)", "burgers", &lv, top)?;
    let human = RGBColor(31, 119, 180);
    let robot = RGBColor(255, 127, 14);
    for (i, (h, r)) in sums.iter().enumerate() {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(i), 0.0), (SegmentValue::Exact(i + 1), *h)],
            human.filled(),
        )))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(i), *h), (SegmentValue::Exact(i + 1), h + r)],
            robot.filled(),
        )))?;
    }
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(0), 0.0), (SegmentValue::Exact(0), 0.0)],
            human,
        )))?
        .label("human")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], human.filled()));
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(0), 0.0), (SegmentValue::Exact(0), 0.0)],
            robot,
        )))?
        .label("robot")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], robot.filled()));
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

/// Write `likert`, `violations` and `burgers` as SVG and PNG into `dir`;
/// returns the files written (the Likert plot only with questionnaire data).
pub fn write_plots(data: &Data, dir: &Path) -> Result<Vec<String>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError { file: dir.display().to_string(), message: e.to_string() })?;
    let mut out = Vec::new();
    type Plot<'a> = (&'a str, (u32, u32), bool);
    let plots: [Plot; 3] = [
        ("likert", (1400, 700), !data.items.is_empty()),
        ("violations", (800, 600), true),
        ("burgers", (800, 600), true),
    ];
    for (name, size, wanted) in plots {
        if !wanted {
            continue;
        }
        for ext in ["svg", "png"] {
            let file = dir.join(format!("{name}.{ext}"));
            let err =
                |e: Box<dyn std::error::Error>| PlotError { file: file.display().to_string(), message: e.to_string() };
            let run = |f: &dyn Fn() -> DrawResult| f().map_err(err);
            if ext == "svg" {
                let draw = || -> DrawResult {
                    let root = SVGBackend::new(&file, size).into_drawing_area();
                    match name {
                        "likert" => likert(&root, data),
                        "violations" => violations(&root, data),
                        _ => burgers(&root, data),
                    }
                };
                run(&draw)?;
            } else {
                let draw = || -> DrawResult {
                    let root = PixelText(BitMapBackend::new(&file, size)).into_drawing_area();
                    match name {
                        "likert" => likert(&root, data),
                        "violations" => violations(&root, data),
                        _ => burgers(&root, data),
                    }
                };
                run(&draw)?;
            }
            out.push(file.display().to_string());
        }
    }
    Ok(out)
}
