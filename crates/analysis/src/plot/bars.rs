//! Bar charts over conditions: violations per participant with exact
//! Poisson 95% intervals, and burgers (human and robot, stacked) with the
//! legend below the plotted area.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{DrawResult, FAMILY, PALETTE, legend, levels, poisson_interval};
use crate::data::Data;

/// The frame of a bar chart with one segment per condition.
type Bars<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordusize>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

fn frame<'a, DB: DrawingBackend>(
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
        .caption(caption, (FAMILY, 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((0..names.len().max(1) - 1).into_segmented(), 0f64..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 15))
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .y_desc(y_desc)
        .draw()?;
    Ok(chart)
}

pub(super) fn violations<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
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
    let mut chart = frame(root, "Violations per participant (mean, exact 95% CI)", "Violations", &lv, top)?;
    for (i, (mean, (lo, hi))) in stats.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        chart.draw_series(std::iter::once(Rectangle::new(
            [(SegmentValue::Exact(i), 0.0), (SegmentValue::Exact(i + 1), *mean)],
            color.mix(0.7).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(SegmentValue::CenterOf(i), *lo), (SegmentValue::CenterOf(i), *hi)],
            BLACK.stroke_width(2),
        )))?;
    }
    root.present()?;
    Ok(())
}

pub(super) fn burgers<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    root.fill(&WHITE)?;
    let (_, h) = root.dim_in_pixel();
    let (plot, strip) = root.split_vertically(h as i32 - 44);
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
    let mut chart = frame(&plot, "Burgers per condition (human + robot)", "Burgers", &lv, top)?;
    let human = RGBColor(0, 114, 178);
    let robot = RGBColor(230, 159, 0);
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
    legend(&strip, (80, 18), &[("Human".to_string(), human), ("Robot".to_string(), robot)])?;
    root.present()?;
    Ok(())
}
