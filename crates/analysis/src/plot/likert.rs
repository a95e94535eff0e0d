//! The questionnaire: diverging stacked bars (the shares of each answer,
//! disagreement left of the centre, agreement right, the neutral answer
//! split across it, as R's `likert` package draws them) and box plots, one
//! row per condition under each item's poles.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, Pos, VPos};

use super::style::{DrawResult, FAMILY, PALETTE, item_label, legend, levels, quantile};
use crate::data::{Data, ITEMS};

const TOP: i32 = 64;
const LEFT: i32 = 170;
const RIGHT: i32 = 70;
const ROW: i32 = 20;
const HEAD: i32 = 26;
const GAP: i32 = 12;
const BOTTOM: i32 = 96;

/// The answers' colours, 1 to 5 (ColorBrewer BrBG; a grey neutral).
const ANSWERS: [RGBColor; 5] = [
    RGBColor(166, 97, 26),
    RGBColor(223, 194, 125),
    RGBColor(200, 200, 200),
    RGBColor(128, 205, 193),
    RGBColor(1, 133, 113),
];

/// The questionnaire items present in the data, in Table I order.
pub(super) fn items(data: &Data) -> Vec<&'static str> {
    ITEMS.iter().copied().filter(|i| data.items.iter().any(|x| x == i)).collect()
}

/// The height of a questionnaire plot for `items` items and `conditions` conditions.
pub(super) fn height(items: u32, conditions: u32) -> u32 {
    (TOP + items as i32 * (HEAD + conditions as i32 * ROW + GAP) + BOTTOM) as u32
}

fn text(size: u32, h: HPos) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK).pos(Pos::new(h, VPos::Center))
}

/// The answers of one condition to one item.
fn answers(data: &Data, item: &str, condition: &str) -> Vec<f64> {
    data.rows.iter().filter(|r| r.condition == condition).filter_map(|r| r.items.get(item).copied()).collect()
}

/// Walks the rows: calls `row(y, condition index, condition, item)` for each
/// condition under each item's heading; returns the y below the last row.
fn layout<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &Data,
    mut row: impl FnMut(i32, usize, &str, &str) -> DrawResult,
) -> Result<i32, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    let mut y = TOP;
    for item in items(data) {
        root.draw(&Text::new(item_label(item), (LEFT, y + HEAD / 2), text(16, HPos::Left)))?;
        y += HEAD;
        for (ci, c) in lv.iter().enumerate() {
            root.draw(&Text::new(c.clone(), (LEFT - 10, y + ROW / 2), text(14, HPos::Right)))?;
            row(y, ci, c, item)?;
            y += ROW;
        }
        y += GAP;
    }
    Ok(y)
}

fn caption<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, note: &str) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.draw(&Text::new(title.to_string(), (LEFT, 22), text(22, HPos::Left)))?;
    root.draw(&Text::new(note.to_string(), (LEFT, 46), text(14, HPos::Left).color(&BLACK.mix(0.7))))?;
    Ok(())
}

/// Diverging stacked bars of the shares of each answer.
pub(super) fn diverging<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let (x0, x1) = (LEFT + 40, w as i32 - RIGHT - 40);
    let mid = (x0 + x1) / 2;
    let half = f64::from(x1 - x0) / 2.0;
    let px = |share: f64| mid + (share * half).round() as i32;
    caption(
        root,
        "Questionnaire answers by condition",
        "Share of each answer; 1 leans to the left pole, 5 to the right; the neutral 3 is split across the centre.",
    )?;
    let bottom = layout(root, data, |y, _, c, item| {
        let xs = answers(data, item, c);
        let n = xs.len() as f64;
        if xs.is_empty() {
            root.draw(&Text::new("no answers".to_string(), (mid, y + ROW / 2), text(12, HPos::Center)))?;
            return Ok(());
        }
        let share = |k: f64| xs.iter().filter(|&&v| v == k).count() as f64 / n;
        let p: Vec<f64> = (1..=5).map(|k| share(f64::from(k))).collect();
        // From the centre outwards: half the neutral, then 2 then 1 leftwards, 4 then 5 rightwards.
        let mut left = -p[2] / 2.0;
        let mut right = p[2] / 2.0;
        let (top, bot) = (y + 2, y + ROW - 2);
        root.draw(&Rectangle::new([(px(left), top), (px(right), bot)], ANSWERS[2].filled()))?;
        for (k, s) in [(1, p[1]), (0, p[0])] {
            root.draw(&Rectangle::new([(px(left - s), top), (px(left), bot)], ANSWERS[k].filled()))?;
            left -= s;
        }
        for (k, s) in [(3, p[3]), (4, p[4])] {
            root.draw(&Rectangle::new([(px(right), top), (px(right + s), bot)], ANSWERS[k].filled()))?;
            right += s;
        }
        let pct = |s: f64| format!("{:.0}%", s * 100.0);
        root.draw(&Text::new(pct(p[0] + p[1]), (px(left) - 6, y + ROW / 2), text(12, HPos::Right)))?;
        root.draw(&Text::new(pct(p[3] + p[4]), (px(right) + 6, y + ROW / 2), text(12, HPos::Left)))?;
        root.draw(&Text::new(format!("n = {n}"), (w as i32 - 8, y + ROW / 2), text(12, HPos::Right)))?;
        Ok(())
    })?;
    // The centre line and the axis.
    root.draw(&PathElement::new(vec![(mid, TOP + HEAD), (mid, bottom)], BLACK.stroke_width(1)))?;
    root.draw(&PathElement::new(vec![(x0, bottom), (x1, bottom)], BLACK.mix(0.6).stroke_width(1)))?;
    for (s, label) in [(-1.0, "100%"), (-0.5, "50%"), (0.0, "0"), (0.5, "50%"), (1.0, "100%")] {
        let x = px(s);
        root.draw(&PathElement::new(vec![(x, bottom), (x, bottom + 5)], BLACK.stroke_width(1)))?;
        root.draw(&Text::new(label.to_string(), (x, bottom + 16), text(12, HPos::Center)))?;
    }
    let entries: Vec<(String, RGBColor)> =
        ["1", "2", "3 (neutral)", "4", "5"].iter().zip(ANSWERS).map(|(l, c)| (l.to_string(), c)).collect();
    legend(root, (LEFT, bottom + 52), &entries)?;
    root.present()?;
    Ok(())
}

/// Box plots of the answers (R's boxplot: whiskers to the most extreme
/// answers within 1.5 IQR, others as points).
pub(super) fn boxplots<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &Data) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let (x0, x1) = (LEFT + 40, w as i32 - RIGHT - 40);
    let px = |v: f64| x0 + ((v - 1.0) / 4.0 * f64::from(x1 - x0)).round() as i32;
    caption(root, "Questionnaire answers by condition (box plots)", "Rating from 1 (left pole) to 5 (right pole).")?;
    let lv = levels(data);
    let bottom = layout(root, data, |y, ci, c, item| {
        let mut xs = answers(data, item, c);
        if xs.is_empty() {
            return Ok(());
        }
        xs.sort_by(f64::total_cmp);
        let (q1, med, q3) = (quantile(&xs, 0.25), quantile(&xs, 0.5), quantile(&xs, 0.75));
        let iqr = q3 - q1;
        let lo = xs.iter().copied().find(|&v| v >= q1 - 1.5 * iqr).unwrap_or(q1);
        let hi = xs.iter().rev().copied().find(|&v| v <= q3 + 1.5 * iqr).unwrap_or(q3);
        let color = PALETTE[ci % PALETTE.len()];
        let (top, bot, cy) = (y + 3, y + ROW - 3, y + ROW / 2);
        root.draw(&PathElement::new(vec![(px(lo), cy), (px(q1), cy)], color.stroke_width(1)))?;
        root.draw(&PathElement::new(vec![(px(q3), cy), (px(hi), cy)], color.stroke_width(1)))?;
        root.draw(&Rectangle::new([(px(q1), top), (px(q3).max(px(q1) + 1), bot)], color.mix(0.3).filled()))?;
        root.draw(&Rectangle::new([(px(q1), top), (px(q3).max(px(q1) + 1), bot)], color.stroke_width(1)))?;
        root.draw(&PathElement::new(vec![(px(med), top - 1), (px(med), bot + 1)], color.stroke_width(3)))?;
        for v in xs.iter().filter(|&&v| v < lo || v > hi) {
            root.draw(&Circle::new((px(*v), cy), 3, color.stroke_width(1)))?;
        }
        Ok(())
    })?;
    for k in 1..=5 {
        let x = px(f64::from(k));
        root.draw(&PathElement::new(vec![(x, TOP + HEAD), (x, bottom)], BLACK.mix(0.12).stroke_width(1)))?;
        root.draw(&Text::new(k.to_string(), (x, bottom + 16), text(12, HPos::Center)))?;
    }
    let entries: Vec<(String, RGBColor)> =
        lv.iter().enumerate().map(|(i, c)| (c.clone(), PALETTE[i % PALETTE.len()])).collect();
    legend(root, (LEFT, bottom + 52), &entries)?;
    root.present()?;
    Ok(())
}
