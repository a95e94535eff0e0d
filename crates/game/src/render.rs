//! Drawing: reads the app and the session view, never changes them. All art
//! is drawn with `gfx` primitives (no images).

use crate::gfx::*;
use kitchen::{Advice, Arrow, Condition, Kitchen, View};
use layout::{Cell, HumanMove, Layout, Pos, Pose};

use crate::app::{App, Screen};
use crate::signal::{self, Lit};
use crate::text::Words;
use crate::web;

pub(crate) const INK: Color = Color::new(0.12, 0.12, 0.14, 1.0);
pub(crate) const PAPER: Color = Color::new(0.97, 0.96, 0.93, 1.0);
pub(crate) const RED: Color = Color::new(0.85, 0.1, 0.1, 1.0);
pub(crate) const GREEN: Color = Color::new(0.1, 0.62, 0.2, 1.0);

fn colour(c: kitchen::glyphs::Colour) -> Color {
    Color::new(c[0], c[1], c[2], c[3])
}

/// Draw `kitchen::glyphs` shapes around `c`, one cell `s` pixels wide.
fn draw_shapes(shapes: &[kitchen::glyphs::Shape], c: Vec2, s: f32) {
    use kitchen::glyphs::Shape;
    let p = |q: [f32; 2]| vec2(c.x + q[0] * s, c.y + q[1] * s);
    for shape in shapes {
        match *shape {
            Shape::Disc { at, r, colour: k } => draw_circle(p(at).x, p(at).y, r * s, colour(k)),
            Shape::Ring { at, r, thickness, colour: k } => {
                draw_circle_lines(p(at).x, p(at).y, r * s, thickness * s, colour(k))
            }
            Shape::Rect { at, size, colour: k } => {
                draw_rectangle(p(at).x, p(at).y, size[0] * s, size[1] * s, colour(k))
            }
            Shape::Line { from, to, thickness, colour: k } => {
                draw_line(p(from).x, p(from).y, p(to).x, p(to).y, thickness * s, colour(k))
            }
            Shape::Triangle { corners: [a, b, d], colour: k } => draw_triangle(p(a), p(b), p(d), colour(k)),
        }
    }
}

/// Where the board goes: top-left corner and cell size.
pub(crate) struct Board {
    pub(crate) x: f32,
    pub(crate) y: f32,
    pub(crate) cell: f32,
    h: u8,
}

impl Board {
    pub(crate) fn new(layout: &Layout) -> Board {
        let (w, h) = (screen_width(), screen_height());
        let cell = (w * 0.56 / layout.width as f32).min(h * 0.86 / layout.height as f32);
        let bw = cell * layout.width as f32;
        Board { x: (w - bw) / 2.0, y: (h - cell * layout.height as f32) / 2.0, cell, h: layout.height }
    }

    /// Centre of a cell on screen.
    pub(crate) fn centre(&self, p: Pos) -> Vec2 {
        vec2(self.x + (p.x as f32 + 0.5) * self.cell, self.y + ((self.h - 1 - p.y) as f32 + 0.5) * self.cell)
    }
}

pub(crate) fn txt(text: &str, x: f32, y: f32, size: f32, color: Color) {
    draw_text(text, x, y, size, color);
}

pub(crate) fn measure(text: &str, size: f32) -> TextDimensions {
    measure_text(text, size)
}

pub(crate) fn text_centered(text: &str, x: f32, y: f32, size: f32, color: Color) {
    let d = measure(text, size);
    txt(text, x - d.width / 2.0, y, size, color);
}

/// `text` broken into lines no wider than `width` at `size`.
pub(crate) fn wrap_lines(text: &str, width: f32, size: f32) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let trial = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
        if measure(&trial, size).width > width && !line.is_empty() {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        } else {
            line = trial;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

pub(crate) fn wrap(text: &str, x: f32, mut y: f32, width: f32, size: f32, color: Color) -> f32 {
    for line in wrap_lines(text, width, size) {
        txt(&line, x, y, size, color);
        y += size * 1.25;
    }
    y
}

/// An ingredient icon of size `s` centred at `c`.
pub(crate) fn ingredient(name: &str, c: Vec2, s: f32) {
    draw_shapes(&kitchen::glyphs::ingredient(name), c, s);
}

pub(crate) fn person(c: Vec2, s: f32, col: Color) {
    draw_shapes(&kitchen::glyphs::person([col.r, col.g, col.b, col.a]), c, s);
}

pub(crate) fn robot(c: Vec2, s: f32) {
    let body = Color::new(0.35, 0.45, 0.6, 1.0);
    draw_rectangle(c.x - s * 0.32, c.y - s * 0.3, s * 0.64, s * 0.6, body);
    draw_line(c.x, c.y - s * 0.3, c.x, c.y - s * 0.45, 3.0, body);
    draw_circle(c.x, c.y - s * 0.47, s * 0.05, RED);
    draw_circle(c.x - s * 0.13, c.y - s * 0.08, s * 0.07, WHITE);
    draw_circle(c.x + s * 0.13, c.y - s * 0.08, s * 0.07, WHITE);
    draw_rectangle(c.x - s * 0.15, c.y + s * 0.1, s * 0.3, s * 0.06, WHITE);
}

pub(crate) fn cross(c: Vec2, s: f32) {
    draw_shapes(&kitchen::glyphs::cross(), c, s);
}

/// An arrow pointing along `dir` (unit vector, screen coordinates).
pub(crate) fn arrow(c: Vec2, s: f32, dir: Vec2, col: Color) {
    draw_shapes(&kitchen::glyphs::arrow([dir.x, dir.y], [col.r, col.g, col.b, col.a]), c, s);
}

pub(crate) fn idle_symbol(c: Vec2, s: f32) {
    draw_shapes(&kitchen::glyphs::wait(), c, s);
}

pub(crate) fn arrow_dir(a: Arrow) -> Option<Vec2> {
    match a {
        Arrow::Up => Some(vec2(0.0, -1.0)),
        Arrow::Down => Some(vec2(0.0, 1.0)),
        Arrow::Left => Some(vec2(-1.0, 0.0)),
        Arrow::Right => Some(vec2(1.0, 0.0)),
        Arrow::Idle => None,
    }
}

pub(crate) fn button_rect(y_frac: f32) -> Rect {
    let (w, h) = (screen_width(), screen_height());
    let bw = (w * 0.22).max(220.0);
    Rect::new((w - bw) / 2.0, h * y_frac, bw, (h * 0.08).max(48.0))
}

pub(crate) fn button(r: Rect, label: &str) {
    let hover = r.contains(mouse_position());
    draw_rectangle(r.x, r.y, r.w, r.h, if hover { Color::new(0.2, 0.5, 0.25, 1.0) } else { GREEN });
    text_centered(label, r.x + r.w / 2.0, r.y + r.h * 0.66, r.h * 0.5, WHITE);
}

fn clicked(r: Rect) -> bool {
    is_mouse_button_pressed(MouseButton::Left) && r.contains(mouse_position())
}

pub(crate) const START_BUTTON: f32 = 0.88;
pub(crate) const DOWNLOAD_BUTTON: f32 = 0.62;

/// The Start button was clicked this frame.
pub fn start_clicked() -> bool {
    clicked(button_rect(START_BUTTON))
}

/// The download button was clicked this frame.
pub fn download_clicked() -> bool {
    clicked(button_rect(DOWNLOAD_BUTTON))
}

/// Draw the whole frame.
pub fn draw(app: &App, kitchen: Option<&Kitchen>) {
    clear_background(PAPER);
    match (&app.screen, kitchen) {
        (Screen::Error(msg), _) => draw_error(msg, &app.words),
        (Screen::Start, k) => draw_start(app, k),
        (Screen::Playing, Some(k)) => {
            draw_game(app, k);
            if app.paused.is_some() {
                let (w, h) = (screen_width(), screen_height());
                draw_rectangle(0.0, 0.0, w, h, Color::new(0.0, 0.0, 0.0, 0.55));
                text_centered(app.words.get("paused"), w / 2.0, h / 2.0, (h / 16.0).max(28.0), WHITE);
            }
        }
        (Screen::End, _) => draw_end(app),
        (Screen::Playing, None) => {}
    }
}

pub(crate) fn draw_error(msg: &str, words: &Words) {
    let (w, h) = (screen_width(), screen_height());
    text_centered(words.get("bad_link"), w / 2.0, h * 0.3, 48.0, RED);
    wrap(msg, w * 0.2, h * 0.42, w * 0.6, 30.0, INK);
    wrap(words.get("bad_link_help"), w * 0.2, h * 0.6, w * 0.6, 26.0, INK);
}

/// `" (a, b, c)"`: the kitchen's ingredients in the session's language for
/// a start screen's `{listed}` (nothing while the kitchen loads).
pub(crate) fn listed(app: &App, k: Option<&Kitchen>) -> String {
    let lang = app.params.as_ref().map_or_else(Default::default, |p| p.language);
    let trays: Vec<String> = k.map_or(Vec::new(), |k| {
        k.layout().trays.iter().map(|t| kitchen::words::ingredient_name(lang, &t.ingredient)).collect()
    });
    if trays.is_empty() { String::new() } else { format!(" ({})", trays.join(", ")) }
}

/// "The game lasts ... seconds."
pub(crate) fn lasts(app: &App) -> String {
    let seconds = app.params.as_ref().map_or(120, |p| p.duration_s).to_string();
    app.words.fill("lasts", &[("seconds", &seconds)])
}

/// The start screen: instructions and the advice legend at once, the
/// kitchen's own names as soon as its tables are there (until then the Start
/// button waits).
fn draw_start(app: &App, k: Option<&Kitchen>) {
    let (w, h) = (screen_width(), screen_height());
    let size = (h / 28.0).max(18.0);
    let words = &app.words;
    text_centered(words.get("title"), w / 2.0, h * 0.1, size * 1.8, INK);
    let x = w * 0.18;
    let mut y = h * 0.18;
    let lang = app.params.as_ref().map_or_else(Default::default, |p| p.language);
    let helped: Vec<String> = k.map_or(Vec::new(), |k| {
        k.layout()
            .trays
            .iter()
            .filter(|t| t.needs_help)
            .map(|t| kitchen::words::ingredient_with(lang, &t.ingredient))
            .collect()
    });
    let help = if helped.is_empty() {
        String::new()
    } else {
        words.fill("help", &[("ingredients", &helped.join(words.get("help_and")))])
    };
    let lines = [
        words.fill("intro", &[("listed", &listed(app, k))]),
        words.get("keys").to_string(),
        words.fill("rule", &[("help", &help)]),
        lasts(app),
    ];
    for l in &lines {
        y = wrap(l, x, y, w * 0.64, size, INK) + size * 0.4;
    }
    let s = (h * 0.065).max(48.0);
    let legend_y = y + s * 0.4;
    match app.params.as_ref().map(|p| p.condition) {
        Some(Condition::LeastLimiting) => {
            txt(words.get("legend_least_limiting"), x, y + size * 0.2, size, INK);
            person(vec2(x + s * 0.5, legend_y + s * 0.5), s, INK);
            cross(vec2(x + s * 1.5, legend_y + s * 0.5), s);
            ingredient("patty", vec2(x + s * 2.5, legend_y + s * 0.5), s);
            txt(words.get("row_cross"), x + s * 3.2, legend_y + s * 0.6, size, INK);
            person(vec2(x + s * 0.5, legend_y + s * 1.6), s, INK);
            arrow(vec2(x + s * 1.5, legend_y + s * 1.6), s, vec2(1.0, 0.0), GREEN);
            ingredient("ketchup", vec2(x + s * 2.5, legend_y + s * 1.6), s);
            txt(words.get("row_help"), x + s * 3.2, legend_y + s * 1.7, size, INK);
        }
        Some(Condition::Text) => {
            txt(words.get("legend_text"), x, y + size * 0.2, size, INK);
            let mut ly = legend_y + size * 1.2;
            for example in k.map_or(Vec::new(), |k| text_examples(k, lang)) {
                let quoted = words.fill("quote", &[("sentence", &example)]);
                ly = wrap(&quoted, x + s * 0.5, ly, w * 0.6, size, INK) + size * 0.2;
            }
        }
        Some(Condition::Light) => {
            txt(words.get("legend_light"), x, y + size * 0.2, size, INK);
            legend_light(vec2(x, legend_y), s, size, words, app.now / 1000.0);
        }
        Some(Condition::Sound) => {
            txt(words.get("legend_sound"), x, y + size * 0.2, size, INK);
            let mut ly = legend_y + size * 1.2;
            for key in ["row_buzz", "row_call"] {
                ly = wrap(&format!("- {}", words.get(key)), x + s * 0.5, ly, w * 0.6, size, INK) + size * 0.2;
            }
            if web::sound_failed() {
                wrap(words.get("no_sound"), x + s * 0.5, ly + size, w * 0.6, size, Color::new(0.7, 0.1, 0.0, 1.0));
            }
        }
        Some(Condition::NextMove) => {
            txt(words.get("legend_next_move"), x, y + size * 0.2, size, INK);
            person(vec2(x + s * 0.5, legend_y + s * 0.5), s, INK);
            arrow(vec2(x + s * 1.5, legend_y + s * 0.5), s, vec2(0.0, 1.0), INK);
            txt(words.get("row_move"), x + s * 2.2, legend_y + s * 0.6, size, INK);
            person(vec2(x + s * 0.5, legend_y + s * 1.6), s, INK);
            idle_symbol(vec2(x + s * 1.5, legend_y + s * 1.6), s);
            txt(words.get("row_wait"), x + s * 2.2, legend_y + s * 1.7, size, INK);
        }
        _ => {}
    }
    match k {
        Some(_) => {
            button(button_rect(START_BUTTON), words.get(if app.resume.is_empty() { "start" } else { "continue" }))
        }
        None => {
            let r = button_rect(START_BUTTON);
            draw_rectangle(r.x, r.y, r.w, r.h, Color::new(0.6, 0.6, 0.6, 1.0));
            text_centered(words.get("loading"), r.x + r.w / 2.0, r.y + r.h * 0.66, r.h * 0.5, WHITE);
        }
    }
}

fn draw_end(app: &App) {
    let (w, h) = (screen_width(), screen_height());
    if app.study {
        // The study page takes over (saving, then the questionnaire).
        text_centered(app.words.get("over"), w / 2.0, h * 0.3, h / 14.0, INK);
        text_centered(app.words.get("saving"), w / 2.0, h * 0.5, h / 22.0, INK);
        return;
    }
    text_centered(app.words.get("over"), w / 2.0, h * 0.18, h / 14.0, INK);
    text_centered(app.words.get("your_pid"), w / 2.0, h * 0.32, h / 22.0, INK);
    text_centered(&app.participant_id, w / 2.0, h * 0.47, h / 7.0, GREEN);
    button(button_rect(DOWNLOAD_BUTTON), app.words.get("download"));
    if let Some(v) = &app.view {
        let (you, robot) = (v.human_burgers.to_string(), v.robot_burgers.to_string());
        text_centered(
            &app.words.fill("burgers_you_robot", &[("you", &you), ("robot", &robot)]),
            w / 2.0,
            h * 0.8,
            h / 26.0,
            INK,
        );
    }
    text_centered(app.words.get("enter_id"), w / 2.0, h * 0.88, h / 26.0, INK);
}

pub(crate) fn lerp_pose(board: &Board, a: Pose, b: Pose, t: f32) -> Vec2 {
    board.centre(a.pos).lerp(board.centre(b.pos), t)
}

pub(crate) fn reach_line(board: &Board, layout: &Layout, who: layout::Actor, from: Vec2, pose: Pose, col: Color) {
    if let Some(t) = pose.reach {
        let to = board.centre(layout.target_pos(who, t));
        let p = from.lerp(to, 0.6);
        draw_line(from.x, from.y, p.x, p.y, board.cell * 0.09, col);
        draw_circle(p.x, p.y, board.cell * 0.08, col);
    }
}

fn draw_game(app: &App, k: &Kitchen) {
    let Some(view) = &app.view else { return };
    let layout = k.layout();
    let board = Board::new(layout);
    let c = board.cell;
    let marked: Vec<Pos> = if view.delivery_marker { vec![layout.human.plate] } else { Vec::new() };
    draw_cells(&board, layout, &marked, app.words.get("deliver"));
    let t_s = app.now / 1000.0;
    draw_lit_trays(&board, layout, &view.advice, t_s, None);
    // Actors, animated over the step.
    let t = app.anim_t();
    let prev = app.prev.as_ref().unwrap_or(view);
    let rpos = lerp_pose(&board, prev.robot, view.robot, t);
    let hpos = lerp_pose(&board, prev.human, view.human, t);
    reach_line(&board, layout, layout::Actor::Robot, rpos, view.robot, Color::new(0.35, 0.45, 0.6, 1.0));
    reach_line(&board, layout, layout::Actor::Human, hpos, view.human, INK);
    robot(rpos, c * 0.8);
    let lit = app.params.as_ref().is_some_and(|p| p.condition == Condition::Light);
    let lamp = lit.then(|| (draw_lamp(rpos, c, &view.advice, t_s), signal::lamp_name(&view.advice)));
    person(hpos, c * 0.8, Color::new(0.15, 0.3, 0.75, 1.0));
    // The speech bubble: beside the kitchen, level with the robot, with a
    // tail pointing at it, so it never covers a tray, a plate or an actor.
    let bubble = speech_bubble(view, rpos, &board, layout);
    publish_geometry(&board, layout, rpos, hpos, bubble, lamp);
    // Side panels.
    let (w, h) = (screen_width(), screen_height());
    let size = (h / 30.0).max(16.0);
    let left = board.x * 0.08;
    let words = &app.words;
    inventory_panel(words.get("your_ingredients"), &view.human_inventory, layout, left, h * 0.12, board.x * 0.86, size);
    inventory_panel(
        words.get("robot_ingredients"),
        &view.robot_inventory,
        layout,
        left,
        h * 0.55,
        board.x * 0.86,
        size,
    );
    let right = board.x + board.cell * layout.width as f32 + board.x * 0.1;
    let secs = app.remaining_s().ceil() as u32;
    txt(words.get("time_left"), right, h * 0.15, size, INK);
    txt(&format!("{}:{:02}", secs / 60, secs % 60), right, h * 0.15 + size * 2.2, size * 2.2, INK);
    txt(words.get("burgers"), right, h * 0.4, size, INK);
    txt(&format!("{}", view.human_burgers + view.robot_burgers), right, h * 0.4 + size * 2.2, size * 2.2, INK);
    txt(
        &words
            .fill("you_robot", &[("you", &view.human_burgers.to_string()), ("robot", &view.robot_burgers.to_string())]),
        right,
        h * 0.4 + size * 3.4,
        size * 0.8,
        INK,
    );
    let _ = w;
    // Fade to black after a reset.
    let f = app.fade();
    if f > 0.0 {
        draw_rectangle(0.0, 0.0, screen_width(), screen_height(), Color::new(0.0, 0.0, 0.0, f));
    }
}

/// The grid: walls, both floors, trays with their ingredient, plates (a
/// ring and "deliver!" over the plates in `marked`).
pub(crate) fn draw_cells(board: &Board, layout: &Layout, marked: &[Pos], deliver: &str) {
    let c = board.cell;
    for y in 0..layout.height {
        for x in 0..layout.width {
            let p = Pos::new(x, y);
            let ctr = board.centre(p);
            let (x0, y0) = (ctr.x - c / 2.0, ctr.y - c / 2.0);
            match layout.cell(p).unwrap_or(Cell::Wall) {
                Cell::Wall => draw_rectangle(x0, y0, c, c, Color::new(0.3, 0.3, 0.32, 1.0)),
                Cell::Floor(layout::Actor::Robot) => draw_rectangle(x0, y0, c, c, Color::new(0.82, 0.84, 0.88, 1.0)),
                Cell::Floor(layout::Actor::Human) => draw_rectangle(x0, y0, c, c, Color::new(0.93, 0.88, 0.78, 1.0)),
                Cell::Tray(t) => {
                    draw_rectangle(x0, y0, c, c, Color::new(0.6, 0.45, 0.3, 1.0));
                    draw_rectangle(x0 + c * 0.08, y0 + c * 0.08, c * 0.84, c * 0.84, Color::new(0.95, 0.95, 0.95, 1.0));
                    ingredient(&layout.trays[t.0 as usize].ingredient, ctr, c * 0.6);
                }
                Cell::Plate(_) => {
                    draw_rectangle(x0, y0, c, c, Color::new(0.6, 0.45, 0.3, 1.0));
                    draw_circle(ctr.x, ctr.y, c * 0.36, WHITE);
                    draw_circle_lines(ctr.x, ctr.y, c * 0.36, 3.0, Color::new(0.7, 0.7, 0.7, 1.0));
                    if marked.contains(&p) {
                        draw_circle_lines(ctr.x, ctr.y, c * 0.46, c * 0.07, Color::new(1.0, 0.8, 0.0, 1.0));
                        text_centered(deliver, ctr.x, y0 + c * 0.16, c * 0.2, INK);
                    }
                }
            }
            draw_rectangle_lines(x0, y0, c, c, 1.0, Color::new(0.0, 0.0, 0.0, 0.15));
        }
    }
}

pub(crate) fn inventory_panel(title: &str, items: &[String], layout: &Layout, x: f32, y: f32, width: f32, size: f32) {
    txt(title, x, y, size, INK);
    let s = (width / 3.2).min(size * 2.6);
    for (i, t) in layout.trays.iter().enumerate() {
        let has = items.contains(&t.ingredient);
        let c = vec2(x + s * 0.6 + (i % 3) as f32 * s * 1.05, y + size + s * 0.6 + (i / 3) as f32 * s * 1.1);
        draw_rectangle_lines(c.x - s / 2.0, c.y - s / 2.0, s, s, 2.0, Color::new(0.0, 0.0, 0.0, 0.25));
        if has {
            ingredient(&t.ingredient, c, s * 0.8);
        }
    }
}

/// Rectangles as `[x, y, w, h]` in CSS pixels (`gfx`'s logical pixels).
pub(crate) fn rect(x: f32, y: f32, w: f32, h: f32) -> [f32; 4] {
    [x, y, w, h]
}

/// The on-screen rectangles of the trays and of the plates.
pub(crate) fn tray_and_plate_rects(board: &Board, layout: &Layout) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let c = board.cell;
    let mut trays = Vec::new();
    let mut plates = Vec::new();
    for y in 0..layout.height {
        for x in 0..layout.width {
            let p = Pos::new(x, y);
            let ctr = board.centre(p);
            let r = rect(ctr.x - c / 2.0, ctr.y - c / 2.0, c, c);
            match layout.cell(p) {
                Some(Cell::Tray(_)) => trays.push(r),
                Some(Cell::Plate(_)) => plates.push(r),
                _ => {}
            }
        }
    }
    (trays, plates)
}

/// The trays' ingredients in the order of [`tray_and_plate_rects`]' trays.
fn tray_names(layout: &Layout) -> Vec<&str> {
    let mut out = Vec::new();
    for y in 0..layout.height {
        for x in 0..layout.width {
            if let Some(Cell::Tray(t)) = layout.cell(Pos::new(x, y)) {
                out.push(layout.trays[t.0 as usize].ingredient.as_str());
            }
        }
    }
    out
}

/// Where the trays, plates, actors and the bubble are, for the browser test.
fn publish_geometry(
    board: &Board,
    layout: &Layout,
    robot_at: Vec2,
    human_at: Vec2,
    bubble: Option<[f32; 4]>,
    lamp: Option<([f32; 4], &str)>,
) {
    let c = board.cell;
    let (trays, plates) = tray_and_plate_rects(board, layout);
    let actor = |v: Vec2| rect(v.x - c * 0.4, v.y - c * 0.4, c * 0.8, c * 0.8);
    let g = serde_json::json!({
        "screen": [screen_width(), screen_height()],
        "board": rect(board.x, board.y, c * layout.width as f32, c * layout.height as f32),
        "trays": trays,
        "plates": plates,
        "robot": actor(robot_at),
        "human": actor(human_at),
        "bubble": bubble,
        "tray_names": tray_names(layout),
        "lamp": lamp.map(|(r, state)| serde_json::json!({ "rect": r, "state": state })),
    });
    crate::web::publish_geometry(&g.to_string());
}

/// Examples of advice in words for the start screen, generated from this
/// kitchen's trays as the game generates them: a forbidden tray (the first
/// that needs no help) and a tray to help at (the first that does).
fn text_examples(k: &Kitchen, lang: kitchen::words::Language) -> Vec<String> {
    let (forbid, help) = kitchen::words::examples_in(lang, k.layout());
    forbid.into_iter().chain(help).collect()
}

/// A speech bubble's frame `bw` x `bh` at `x`: level with the robot, below the
/// time and burger counts, inside the screen (height `sh`), with a tail from
/// its left edge to the kitchen's right edge `right` at the robot's height.
/// Returns its top-left corner.
fn bubble_frame(x: f32, bw: f32, bh: f32, right: f32, robot_at: Vec2, sh: f32) -> (f32, f32) {
    let y = (robot_at.y - bh / 2.0).max(sh * 0.56).min(sh - bh - 4.0).max(0.0);
    let tip = vec2(right + 2.0, robot_at.y);
    let (a, b) = (y + bh * 0.35, y + bh * 0.65);
    draw_triangle(vec2(x + 1.0, a), vec2(x + 1.0, b), tip, INK);
    draw_triangle(vec2(x + 3.0, a + 3.0), vec2(x + 3.0, b - 3.0), vec2(tip.x + 5.0, tip.y), WHITE);
    draw_rectangle(x, y, bw, bh, WHITE);
    draw_rectangle_lines(x, y, bw, bh, 3.0, INK);
    (x, y)
}

/// The bubble for advice in words: the sentence, wrapped, right of the kitchen.
fn text_bubble(sentence: &str, robot_at: Vec2, board: &Board, layout: &Layout) -> [f32; 4] {
    let c = board.cell;
    let (sw, sh) = (screen_width(), screen_height());
    let right = board.x + c * layout.width as f32;
    let gap = (board.x * 0.12).max(8.0);
    let room = (sw - right - 2.0 * gap).max(1.0);
    let size = (c * 0.22).clamp(16.0, 30.0).min(room / 8.0).max(10.0);
    let pad = size * 0.6;
    let bw = room.min(size * 17.0);
    let lines = wrap_lines(sentence, bw - 2.0 * pad, size);
    let bh = lines.len() as f32 * size * 1.25 + 2.0 * pad;
    let (x, y) = bubble_frame(right + gap, bw, bh, right, robot_at, sh);
    for (i, line) in lines.iter().enumerate() {
        txt(line, x + pad, y + pad + size * (0.9 + 1.25 * i as f32), size, INK);
    }
    rect(x, y, bw, bh)
}

fn speech_bubble(view: &View, robot_at: Vec2, board: &Board, layout: &Layout) -> Option<[f32; 4]> {
    if let Advice::Text { sentence, .. } = &view.advice {
        return (!sentence.is_empty()).then(|| text_bubble(sentence, robot_at, board, layout));
    }
    let rows: Vec<Vec<Icon>> = match &view.advice {
        Advice::None => return None,
        Advice::LeastLimiting { forbidden, encouraged } => forbidden
            .iter()
            .map(|i| vec![Icon::Person, Icon::Cross, Icon::Ingredient(i.clone())])
            .chain(encouraged.iter().map(|i| vec![Icon::Person, Icon::Help, Icon::Ingredient(i.clone())]))
            .collect(),
        Advice::NextMove { human_move } => vec![vec![Icon::Person, Icon::Move(*human_move)]],
        // Text has its own bubble; light and sound have none.
        Advice::Text { .. } | Advice::Light { .. } | Advice::Sound { .. } => return None,
    };
    if rows.is_empty() {
        return None;
    }
    let c = board.cell;
    let (sw, sh) = (screen_width(), screen_height());
    let widest = rows.iter().map(Vec::len).max().unwrap_or(1) as f32;
    // Right of the kitchen; the icons shrink if the margin is narrow.
    let right = board.x + c * layout.width as f32;
    let gap = (board.x * 0.12).max(8.0);
    let room = (sw - right - 2.0 * gap).max(1.0);
    let s = (c * 0.55).max(48.0).min(room / (0.15 + 1.05 * widest));
    let bw = s * (0.15 + 1.05 * widest);
    let bh = s * 1.15 * rows.len() as f32 + s * 0.2;
    let (x, y) = bubble_frame(right + gap, bw, bh, right, robot_at, sh);
    for (r, row) in rows.iter().enumerate() {
        for (i, icon) in row.iter().enumerate() {
            let ctr = vec2(x + s * (0.6 + i as f32 * 1.05), y + s * (0.7 + r as f32 * 1.15));
            match icon {
                Icon::Person => person(ctr, s, INK),
                Icon::Cross => cross(ctr, s),
                Icon::Help => arrow(ctr, s, vec2(1.0, 0.0), GREEN),
                Icon::Ingredient(n) => ingredient(n, ctr, s),
                Icon::Move(m) => match arrow_dir(Arrow::of(*m)) {
                    Some(d) => arrow(ctr, s, d, INK),
                    None => idle_symbol(ctr, s),
                },
            }
        }
    }
    Some(rect(x, y, bw, bh))
}

/// Light the trays `advice` names (over the drawn kitchen) at `t_s`
/// seconds: the frame in the signal's colour, the inner ring steady or
/// pulsing; `label` marks whose light it is when several players share the
/// screen.
pub(crate) fn draw_lit_trays(board: &Board, layout: &Layout, advice: &Advice, t_s: f64, label: Option<(usize, Color)>) {
    let c = board.cell;
    for (i, lit) in signal::lit_trays(layout, advice) {
        let tray = &layout.trays[i];
        let ctr = board.centre(tray.pos);
        let (x0, y0) = (ctr.x - c / 2.0, ctr.y - c / 2.0);
        lit_tile(x0, y0, c, lit, t_s, &tray.ingredient);
        if let Some((h, col)) = label {
            draw_circle(x0 + c * 0.17, y0 + c * 0.17, c * 0.13, col);
            text_centered(&format!("{}", h + 1), x0 + c * 0.17, y0 + c * 0.23, c * 0.18, WHITE);
        }
    }
}

/// One lit tray `c` wide at `(x0, y0)`. The frame is solid, the colour a
/// test reads; inside it the ring that pulses (or not), then the tray's
/// white and its ingredient.
fn lit_tile(x0: f32, y0: f32, c: f32, lit: Lit, t_s: f64, name: &str) {
    let (base, strength) = signal::tray_light(lit, t_s);
    draw_rectangle(x0, y0, c, c, base);
    draw_rectangle(x0 + c * 0.08, y0 + c * 0.08, c * 0.84, c * 0.84, WHITE);
    draw_rectangle(x0 + c * 0.08, y0 + c * 0.08, c * 0.84, c * 0.84, Color { a: strength, ..base });
    draw_rectangle(x0 + c * 0.17, y0 + c * 0.17, c * 0.66, c * 0.66, Color::new(0.97, 0.97, 0.97, 1.0));
    ingredient(name, vec2(x0 + c / 2.0, y0 + c / 2.0), c * 0.5);
}

/// The start screen's legend for light: a steadily glowing and a pulsing
/// tray, `s` wide, from `at`, with what each means.
pub(crate) fn legend_light(at: Vec2, s: f32, size: f32, words: &Words, t_s: f64) {
    lit_tile(at.x + s * 0.1, at.y, s, Lit::Forbidden, t_s, "patty");
    txt(words.get("row_glow"), at.x + s * 1.4, at.y + s * 0.6, size, INK);
    lit_tile(at.x + s * 0.1, at.y + s * 1.15, s, Lit::Help, t_s, "ketchup");
    txt(words.get("row_pulse"), at.x + s * 1.4, at.y + s * 1.75, size, INK);
}

/// The robot's lamp, on its head at `robot_at`: its state's colour, a
/// pulsing lamp fading towards white and back. Returns where it was drawn.
pub(crate) fn draw_lamp(robot_at: Vec2, cell: f32, advice: &Advice, t_s: f64) -> [f32; 4] {
    let shown = signal::lamp_colour(advice, t_s);
    let (x, y, r) = (robot_at.x, robot_at.y - cell * 0.38, cell * 0.12);
    draw_circle(x, y, r * 1.25, Color::new(0.15, 0.15, 0.18, 1.0));
    draw_circle(x, y, r, shown);
    [x - r, y - r, 2.0 * r, 2.0 * r]
}

enum Icon {
    Person,
    Cross,
    Help,
    Ingredient(String),
    Move(HumanMove),
}
