//! The questionnaire: diverging stacked bars (the shares of each answer,
//! disagreement left of the centre, agreement right, the neutral answer
//! split across it, as R's `likert` package draws them) and box plots, one
//! row per condition under each item's poles.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, Pos, VPos};

use super::style::{DrawResult, FAMILY, PALETTE, legend, levels, quantile};
use crate::data::{Data, Scale};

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

/// The rating items present in the data, in the questionnaire's order.
pub(super) fn items(data: &Data) -> &[Scale] {
    &data.scales
}

/// The points all the items share, if they share them.
fn common_points(data: &Data) -> Option<u8> {
    let first = data.scales.first()?.points;
    data.scales.iter().all(|s| s.points == first).then_some(first)
}

/// The colour of answer `k` (0-based) of `points`: the five anchors
/// (brown, tan, grey, teal, green) at five points, blended between them
/// at other numbers of points.
fn answer_colour(k: usize, points: u8) -> RGBColor {
    let t = k as f64 / f64::from(points - 1) * 4.0;
    let (i, f) = ((t.floor() as usize).min(3), t - (t.floor()).min(3.0));
    let (a, b) = (ANSWERS[i], ANSWERS[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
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
    mut row: impl FnMut(i32, usize, &str, &Scale) -> DrawResult,
) -> Result<i32, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let lv = levels(data);
    let mut y = TOP;
    for item in items(data) {
        root.draw(&Text::new(item.label(), (LEFT, y + HEAD / 2), text(16, HPos::Left)))?;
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
    let note = match common_points(data) {
        Some(n) if n % 2 == 1 => format!(
            "Share of each answer; 1 leans to the left pole, {n} to the right; the neutral {} is split across the centre.",
            n / 2 + 1
        ),
        Some(n) => format!("Share of each answer; 1 leans to the left pole, {n} to the right."),
        None => "Share of each answer, from the left pole to the right; a neutral middle is split across the centre."
            .to_string(),
    };
    caption(root, "Questionnaire answers by condition", &note)?;
    let bottom = layout(root, data, |y, _, c, scale| {
        let xs = answers(data, &scale.id, c);
        let n = xs.len() as f64;
        if xs.is_empty() {
            root.draw(&Text::new("no answers".to_string(), (mid, y + ROW / 2), text(12, HPos::Center)))?;
            return Ok(());
        }
        let points = usize::from(scale.points);
        let share = |k: usize| xs.iter().filter(|&&v| v == k as f64).count() as f64 / n;
        let p: Vec<f64> = (1..=points).map(share).collect();
        // From the centre outwards: half the neutral (with an odd number of
        // points), then the lower answers leftwards, the higher rightwards.
        let half_way = points / 2;
        let neutral = if points % 2 == 1 { p[half_way] } else { 0.0 };
        let mut left = -neutral / 2.0;
        let mut right = neutral / 2.0;
        let (top, bot) = (y + 2, y + ROW - 2);
        if points % 2 == 1 {
            root.draw(&Rectangle::new(
                [(px(left), top), (px(right), bot)],
                answer_colour(half_way, scale.points).filled(),
            ))?;
        }
        for k in (0..half_way).rev() {
            let c = answer_colour(k, scale.points);
            root.draw(&Rectangle::new([(px(left - p[k]), top), (px(left), bot)], c.filled()))?;
            left -= p[k];
        }
        for (k, &s) in p.iter().enumerate().skip(points - half_way) {
            let c = answer_colour(k, scale.points);
            root.draw(&Rectangle::new([(px(right), top), (px(right + s), bot)], c.filled()))?;
            right += s;
        }
        let pct = |s: f64| format!("{:.0}%", s * 100.0);
        let lower: f64 = p[..half_way].iter().sum();
        let higher: f64 = p[points - half_way..].iter().sum();
        root.draw(&Text::new(pct(lower), (px(left) - 6, y + ROW / 2), text(12, HPos::Right)))?;
        root.draw(&Text::new(pct(higher), (px(right) + 6, y + ROW / 2), text(12, HPos::Left)))?;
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
    let entries: Vec<(String, RGBColor)> = match common_points(data) {
        Some(n) => (0..usize::from(n))
            .map(|k| {
                let neutral = n % 2 == 1 && k == usize::from(n / 2);
                (if neutral { format!("{} (neutral)", k + 1) } else { (k + 1).to_string() }, answer_colour(k, n))
            })
            .collect(),
        None => ["left pole", "", "neutral", "", "right pole"]
            .iter()
            .zip(ANSWERS)
            .map(|(l, c)| (l.to_string(), c))
            .collect(),
    };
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
    // Each item on its own scale, the poles at the ends.
    let at = |v: f64, points: u8| x0 + ((v - 1.0) / f64::from(points - 1) * f64::from(x1 - x0)).round() as i32;
    let note = match common_points(data) {
        Some(n) => format!("Rating from 1 (left pole) to {n} (right pole)."),
        None => "Rating from the left pole to the right pole (each item on its own points).".to_string(),
    };
    caption(root, "Questionnaire answers by condition (box plots)", &note)?;
    let lv = levels(data);
    let bottom = layout(root, data, |y, ci, c, scale| {
        let px = |v: f64| at(v, scale.points);
        let mut xs = answers(data, &scale.id, c);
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
    let ticks: Vec<(f64, String)> = match common_points(data) {
        Some(n) => (1..=n).map(|k| (f64::from(k), k.to_string())).collect(),
        None => vec![(1.0, "left pole".into()), (2.0, "right pole".into())],
    };
    let top_points = common_points(data).unwrap_or(2);
    for (k, label) in ticks {
        let x = at(k, top_points);
        root.draw(&PathElement::new(vec![(x, TOP + HEAD), (x, bottom)], BLACK.mix(0.12).stroke_width(1)))?;
        root.draw(&Text::new(label, (x, bottom + 16), text(12, HPos::Center)))?;
    }
    let entries: Vec<(String, RGBColor)> =
        lv.iter().enumerate().map(|(i, c)| (c.clone(), PALETTE[i % PALETTE.len()])).collect();
    legend(root, (LEFT, bottom + 52), &entries)?;
    root.present()?;
    Ok(())
}
