//! Drawing two players on one screen: each in their own colour, with their
//! own inventory panel and speech bubble (stacked right of the kitchen, each
//! headed by the player's figure), and a marker on a player who has chosen
//! and waits for the partner. Reads the app, never changes it.

use crate::gfx::*;
use kitchen::crowd::CrowdView;
use kitchen::{Advice, Arrow, Condition, Kitchen};
use layout::{HumanId, Layout, Pos, Pose};

use crate::app::{App, Screen};
use crate::duo::Duo;
use crate::remote::Remote;
use crate::render::{
    Board, GREEN, INK, PAPER, START_BUTTON, arrow, arrow_dir, button, button_rect, cross, draw_cells, draw_error,
    idle_symbol, ingredient, inventory_panel, lasts, lerp_pose, listed, person, reach_line, rect, robot, text_centered,
    tray_and_plate_rects, txt, wrap, wrap_lines,
};
use crate::text::Words;

/// The players' colours.
pub(crate) const COLOURS: [Color; 2] = [Color::new(0.15, 0.3, 0.75, 1.0), Color::new(0.8, 0.38, 0.05, 1.0)];
const KEYS: [&str; 2] = ["keys_arrows", "keys_wasd"];

fn colour(h: usize) -> Color {
    COLOURS[h % COLOURS.len()]
}

/// What the game screen of several players shows: the views before and
/// after the last step, who has chosen, and (in a room) whose seat this is.
pub(crate) struct Frame<'a> {
    view: &'a CrowdView,
    prev: &'a CrowdView,
    pending: Vec<bool>,
    own: Option<usize>,
}

impl Duo {
    fn frame(&self) -> Frame<'_> {
        Frame {
            view: &self.view,
            prev: &self.prev,
            pending: self.pending.iter().map(Option::is_some).collect(),
            own: None,
        }
    }
}

impl Remote {
    fn frame(&self) -> Option<Frame<'_>> {
        let view = self.view.as_ref()?;
        Some(Frame {
            view,
            prev: self.prev.as_ref().unwrap_or(view),
            pending: self.pending.clone(),
            own: Some(self.seat),
        })
    }
}

/// Draw the current screen of a game of several players (what
/// `render::draw` is for one).
pub(crate) fn draw(app: &App, kitchen: Option<&Kitchen>) {
    clear_background(PAPER);
    let frame = app.duo.as_ref().map(Duo::frame).or_else(|| app.remote.as_ref().and_then(Remote::frame));
    match (&app.screen, kitchen, frame) {
        (Screen::Error(msg), _, _) => draw_error(msg, &app.words),
        (Screen::Start, k, _) if app.remote.is_some() => draw_room_start(app, k),
        (Screen::Start, k, _) => draw_start(app, k),
        (Screen::Playing, Some(k), Some(f)) => draw_game(app, &f, k),
        (Screen::End, _, Some(f)) => draw_end(app, &f),
        _ => {}
    }
}

/// The start screen of a seat in a room: which cook is this participant's,
/// the keys, the legend, and Ready (then: waiting for the partner).
fn draw_room_start(app: &App, k: Option<&Kitchen>) {
    let Some(r) = &app.remote else { return };
    let (w, h) = (screen_width(), screen_height());
    let size = (h / 28.0).max(18.0);
    let words = &app.words;
    text_centered(words.get("room_title"), w / 2.0, h * 0.1, size * 1.6, INK);
    let x = w * 0.18;
    let mut y = h * 0.18;
    let colour_name = words.get(["colour_blue", "colour_orange"][r.seat % 2]);
    let seat = (r.seat + 1).to_string();
    let lines = [
        words.fill("room_intro", &[("seat", &seat), ("colour", colour_name), ("listed", &listed(app, k))]),
        words.get("room_keys").to_string(),
        words.get("room_bubble").to_string(),
        lasts(app),
    ];
    for l in &lines {
        y = wrap(l, x, y, w * 0.64, size, INK) + size * 0.4;
    }
    let s = (h * 0.065).max(48.0);
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::LeastLimiting) {
        let cy = y + s * 0.6;
        person(vec2(x + s * 0.5, cy), s, colour(r.seat));
        cross(vec2(x + s * 1.5, cy), s);
        ingredient("lettuce", vec2(x + s * 2.5, cy), s);
        txt(words.get("room_cross"), x + s * 3.2, cy + s * 0.1, size, INK);
    }
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::NextMove) {
        next_move_legend(&[colour(r.seat)], x, y, s, size, words);
    }
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::Light) {
        crate::render::legend_light(vec2(x, y + s * 0.2), s, size, words, app.now / 1000.0);
    }
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::Sound) {
        let mut ly = y + size;
        for key in ["row_buzz", "row_call"] {
            ly = wrap(&format!("- {}", words.get(key)), x, ly, w * 0.64, size, INK) + size * 0.2;
        }
    }
    let b = button_rect(START_BUTTON);
    match (k, r.ready) {
        (Some(_), false) => button(b, words.get("ready")),
        (Some(_), true) => {
            draw_rectangle(b.x, b.y, b.w, b.h, Color::new(0.6, 0.6, 0.6, 1.0));
            text_centered(words.get("waiting_partner"), b.x + b.w / 2.0, b.y + b.h * 0.66, b.h * 0.32, WHITE);
        }
        (None, _) => {
            draw_rectangle(b.x, b.y, b.w, b.h, Color::new(0.6, 0.6, 0.6, 1.0));
            text_centered(words.get("loading"), b.x + b.w / 2.0, b.y + b.h * 0.66, b.h * 0.5, WHITE);
        }
    }
}

/// The next-move legend: per player (in its colour) an arrow to press, and
/// the wait symbol.
fn next_move_legend(players: &[Color], x: f32, y: f32, s: f32, size: f32, words: &Words) {
    let many = players.len() > 1;
    for (i, c) in players.iter().enumerate() {
        let cy = y + s * (0.6 + 1.1 * i as f32);
        person(vec2(x + s * 0.5, cy), s, *c);
        arrow(vec2(x + s * 1.5, cy), s, vec2(0.0, 1.0), INK);
        let who = if many {
            words.fill("player_prefix", &[("n", &(i + 1).to_string())])
        } else {
            words.get("in_your_bubble").into()
        };
        txt(&format!("{who}{}", words.get("next_move")), x + s * 2.2, cy + s * 0.1, size, INK);
    }
    let cy = y + s * (0.6 + 1.1 * players.len() as f32);
    idle_symbol(vec2(x + s * 1.5, cy), s);
    txt(words.get("wait"), x + s * 2.2, cy + s * 0.1, size, INK);
}

/// The start screen for several players.
fn draw_start(app: &App, k: Option<&Kitchen>) {
    let (w, h) = (screen_width(), screen_height());
    let size = (h / 28.0).max(18.0);
    let words = &app.words;
    text_centered(words.get("title"), w / 2.0, h * 0.1, size * 1.8, INK);
    let x = w * 0.18;
    let mut y = h * 0.18;
    let lines = [
        words.fill("shared_intro", &[("listed", &listed(app, k))]),
        words.get("shared_keys").to_string(),
        words.get("shared_bubble").to_string(),
        lasts(app),
    ];
    for l in &lines {
        y = wrap(l, x, y, w * 0.64, size, INK) + size * 0.4;
    }
    let s = (h * 0.065).max(48.0);
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::LeastLimiting) {
        for (i, c) in COLOURS.iter().enumerate() {
            let cy = y + s * (0.6 + 1.1 * i as f32);
            person(vec2(x + s * 0.5, cy), s, *c);
            cross(vec2(x + s * 1.5, cy), s);
            ingredient("lettuce", vec2(x + s * 2.5, cy), s);
            let says = words.fill("player_cross", &[("n", &(i + 1).to_string())]);
            txt(&says, x + s * 3.2, cy + s * 0.1, size, INK);
        }
    }
    if app.params.as_ref().is_some_and(|p| p.condition == Condition::NextMove) {
        next_move_legend(&COLOURS, x, y, s, size, words);
    }
    match k {
        Some(_) => button(button_rect(START_BUTTON), words.get("start")),
        None => {
            let r = button_rect(START_BUTTON);
            draw_rectangle(r.x, r.y, r.w, r.h, Color::new(0.6, 0.6, 0.6, 1.0));
            text_centered(words.get("loading"), r.x + r.w / 2.0, r.y + r.h * 0.66, r.h * 0.5, WHITE);
        }
    }
}

/// The end screen: the session id, each player's burgers, the log download
/// (a room's log is the server's: no download).
fn draw_end(app: &App, d: &Frame<'_>) {
    let (w, h) = (screen_width(), screen_height());
    let words = &app.words;
    text_centered(words.get("over"), w / 2.0, h * 0.18, h / 14.0, INK);
    if d.own.is_none() {
        text_centered(words.get("your_session_id"), w / 2.0, h * 0.32, h / 22.0, INK);
        text_centered(&app.participant_id, w / 2.0, h * 0.47, h / 7.0, GREEN);
        button(button_rect(crate::render::DOWNLOAD_BUTTON), words.get("download"));
    }
    let per: Vec<String> = d
        .view
        .human_burgers
        .iter()
        .enumerate()
        .map(|(i, b)| words.fill("player_burgers", &[("n", &(i + 1).to_string()), ("burgers", &b.to_string())]))
        .collect();
    let robot = d.view.robot_burgers.to_string();
    text_centered(
        &words.fill("burgers_players", &[("players", &per.join(", ")), ("robot", &robot)]),
        w / 2.0,
        h * 0.8,
        h / 26.0,
        INK,
    );
}

fn target_pos(layout: &Layout, h: usize, pose: Pose) -> Option<Pos> {
    pose.reach.map(|t| layout.human_target_pos(HumanId(h as u32), t))
}

/// The game screen.
fn draw_game(app: &App, d: &Frame<'_>, k: &Kitchen) {
    let view = d.view;
    let prev = d.prev;
    let layout = k.layout();
    let board = Board::new(layout);
    let c = board.cell;
    let marked: Vec<Pos> = layout
        .humans()
        .filter(|i| view.delivery_markers.get(i.0 as usize).copied().unwrap_or(false))
        .map(|i| layout.human_side(i).plate)
        .collect();
    let words = &app.words;
    draw_cells(&board, layout, &marked, words.get("deliver"));
    // Light: in a room the seat's own advice; on a shared screen every
    // player's, each lit tray marked with the player's number.
    let t_s = app.now / 1000.0;
    for (h, a) in view.advice.iter().enumerate() {
        match d.own {
            Some(o) if o == h => crate::render::draw_lit_trays(&board, layout, a, t_s, None),
            Some(_) => {}
            None => crate::render::draw_lit_trays(&board, layout, a, t_s, Some((h, colour(h)))),
        }
    }
    // Each plate in its owner's colour.
    for i in layout.humans() {
        let p = board.centre(layout.human_side(i).plate);
        draw_circle_lines(p.x, p.y, c * 0.3, c * 0.05, colour(i.0 as usize));
    }
    let t = app.anim_t();
    let rpos = lerp_pose(&board, prev.robot, view.robot, t);
    reach_line(&board, layout, layout::Actor::Robot, rpos, view.robot, Color::new(0.35, 0.45, 0.6, 1.0));
    robot(rpos, c * 0.8);
    if let Some(a) = d.own.and_then(|o| view.advice.get(o)).filter(|a| matches!(a, Advice::Light { .. })) {
        crate::render::draw_lamp(rpos, c, a, t_s);
    }
    let mut at = Vec::new();
    for (h, pose) in view.humans.iter().enumerate() {
        let from = prev.humans.get(h).copied().unwrap_or(*pose);
        let p = lerp_pose(&board, from, *pose, t);
        if let Some(tp) = target_pos(layout, h, *pose) {
            let to = board.centre(tp);
            let q = p.lerp(to, 0.6);
            draw_line(p.x, p.y, q.x, q.y, c * 0.09, colour(h));
            draw_circle(q.x, q.y, c * 0.08, colour(h));
        }
        person(p, c * 0.8, colour(h));
        text_centered(&format!("{}", h + 1), p.x, p.y + c * 0.42, c * 0.22, colour(h));
        // Chosen, waiting for the partner.
        if d.pending.get(h).copied().unwrap_or(false) && !view.withdrawing[h] {
            draw_circle(p.x + c * 0.33, p.y - c * 0.33, c * 0.1, colour(h));
            draw_circle_lines(p.x + c * 0.33, p.y - c * 0.33, c * 0.1, 2.0, WHITE);
        }
        at.push(p);
    }
    let bubbles = bubbles(view, rpos, &board, layout);
    publish_geometry(&board, layout, rpos, &at, &bubbles);
    // Panels: each player's ingredients and the robot's on the left, time and burgers on the right.
    let (_, h) = (screen_width(), screen_height());
    let size = (h / 34.0).max(14.0);
    let left = board.x * 0.08;
    let width = board.x * 0.86;
    for (i, inv) in view.human_inventories.iter().enumerate() {
        let y = h * (0.06 + 0.3 * i as f32);
        // The panel with its title in the player's colour.
        inventory_panel("", inv, layout, left, y, width, size);
        let n = (i + 1).to_string();
        let who = match d.own {
            None => words.fill("player_keys", &[("n", &n), ("keys", words.get(KEYS[i % 2]))]),
            Some(o) if o == i => words.fill("you_cook", &[("n", &n)]),
            Some(_) => words.fill("partner_cook", &[("n", &n)]),
        };
        txt(&who, left, y, size, colour(i));
    }
    inventory_panel(words.get("robot_ingredients"), &view.robot_inventory, layout, left, h * 0.66, width, size);
    let right = board.x + c * layout.width as f32 + board.x * 0.1;
    let secs = app.remaining_s().ceil() as u32;
    txt(words.get("time_left"), right, h * 0.08, size, INK);
    txt(&format!("{}:{:02}", secs / 60, secs % 60), right, h * 0.08 + size * 2.0, size * 2.0, INK);
    let burgers: u32 = view.human_burgers.iter().sum::<u32>() + view.robot_burgers;
    txt(words.get("burgers"), right, h * 0.24, size, INK);
    txt(&format!("{burgers}"), right, h * 0.24 + size * 2.0, size * 2.0, INK);
    let per: Vec<String> = view.human_burgers.iter().enumerate().map(|(i, b)| format!("{}: {b}", i + 1)).collect();
    let counts =
        words.fill("players_robot", &[("players", &per.join(" ")), ("robot", &view.robot_burgers.to_string())]);
    txt(&counts, right, h * 0.24 + size * 3.1, size * 0.8, INK);
    let f = app.fade();
    if f > 0.0 {
        draw_rectangle(0.0, 0.0, screen_width(), screen_height(), Color::new(0.0, 0.0, 0.0, f));
    }
}

enum Icon {
    Cross,
    Help,
    Ingredient(String),
    /// The player's next move (an arrow, or the wait symbol).
    Move(layout::HumanMove),
}

/// Each player's bubble, stacked right of the kitchen below the counts,
/// every row headed by the player's figure; `None` for a player without advice.
fn bubbles(view: &CrowdView, robot_at: Vec2, board: &Board, layout: &Layout) -> Vec<Option<[f32; 4]>> {
    let c = board.cell;
    let (sw, sh) = (screen_width(), screen_height());
    let right = board.x + c * layout.width as f32;
    let gap = (board.x * 0.12).max(8.0);
    let room = (sw - right - 2.0 * gap).max(1.0);
    let top = sh * 0.4;
    let space = sh - top - 8.0;
    let mut rows_of: Vec<Vec<Vec<Icon>>> = Vec::new();
    let mut sentences: Vec<Option<&str>> = Vec::new();
    for a in &view.advice {
        let (rows, said) = match a {
            Advice::LeastLimiting { forbidden, encouraged } => (
                forbidden
                    .iter()
                    .map(|i| vec![Icon::Cross, Icon::Ingredient(i.clone())])
                    .chain(encouraged.iter().map(|i| vec![Icon::Help, Icon::Ingredient(i.clone())]))
                    .collect(),
                None,
            ),
            Advice::Text { sentence, .. } if !sentence.is_empty() => (Vec::new(), Some(sentence.as_str())),
            Advice::NextMove { human_move } => (vec![vec![Icon::Move(*human_move)]], None),
            _ => (Vec::new(), None),
        };
        rows_of.push(rows);
        sentences.push(said);
    }
    // Icon size: every bubble fits in the space below the counts.
    let total_rows: f32 = rows_of.iter().map(|r| r.len() as f32).sum::<f32>().max(1.0);
    let s = (c * 0.5).min(room / 3.4).min(space / (total_rows * 1.15 + 0.5 * rows_of.len() as f32)).max(12.0);
    let tsize = (c * 0.2).clamp(12.0, 26.0).min(room / 9.0);
    let mut y = top;
    let mut out = Vec::new();
    for (h, rows) in rows_of.iter().enumerate() {
        if let Some(said) = sentences[h] {
            let pad = tsize * 0.6;
            let bw = room.min(tsize * 18.0);
            let lines = wrap_lines(said, bw - 2.0 * pad - tsize * 1.6, tsize);
            let bh = (lines.len() as f32 * tsize * 1.25 + 2.0 * pad).max(tsize * 2.2);
            let (x, y0) = frame(right + gap, y, bw, bh, right, robot_at);
            person(vec2(x + pad + tsize * 0.6, y0 + bh / 2.0), tsize * 1.3, colour(h));
            for (i, line) in lines.iter().enumerate() {
                txt(line, x + pad + tsize * 1.6, y0 + pad + tsize * (0.9 + 1.25 * i as f32), tsize, INK);
            }
            out.push(Some(rect(x, y0, bw, bh)));
            y += bh + s * 0.3;
            continue;
        }
        if rows.is_empty() {
            out.push(None);
            continue;
        }
        let bw = s * 3.3;
        let bh = s * 1.15 * rows.len() as f32 + s * 0.2;
        let (x, y0) = frame(right + gap, y, bw, bh, right, robot_at);
        for (r, row) in rows.iter().enumerate() {
            let cy = y0 + s * (0.7 + r as f32 * 1.15);
            person(vec2(x + s * 0.6, cy), s, colour(h));
            for (i, icon) in row.iter().enumerate() {
                let ctr = vec2(x + s * (1.65 + i as f32 * 1.05), cy);
                match icon {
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
        out.push(Some(rect(x, y0, bw, bh)));
        y += bh + s * 0.3;
    }
    out
}

/// A bubble's frame at `(x, y)`, with its tail to the kitchen's edge at the robot's height.
fn frame(x: f32, y: f32, bw: f32, bh: f32, right: f32, robot_at: Vec2) -> (f32, f32) {
    let sh = screen_height();
    let y = y.min(sh - bh - 4.0).max(0.0);
    // (The one-player bubble is placed level with the robot; here the place
    // is given: the tail still points at the robot.)
    let tip = vec2(right + 2.0, robot_at.y);
    let (a, b) = (y + bh * 0.35, y + bh * 0.65);
    draw_triangle(vec2(x + 1.0, a), vec2(x + 1.0, b), tip, INK);
    draw_triangle(vec2(x + 3.0, a + 3.0), vec2(x + 3.0, b - 3.0), vec2(tip.x + 5.0, tip.y), WHITE);
    draw_rectangle(x, y, bw, bh, WHITE);
    draw_rectangle_lines(x, y, bw, bh, 3.0, INK);
    (x, y)
}

/// Where the trays, plates, actors and bubbles are, for the browser test.
fn publish_geometry(board: &Board, layout: &Layout, robot_at: Vec2, humans: &[Vec2], bubbles: &[Option<[f32; 4]>]) {
    let c = board.cell;
    let (trays, plates) = tray_and_plate_rects(board, layout);
    let actor = |v: Vec2| rect(v.x - c * 0.4, v.y - c * 0.4, c * 0.8, c * 0.8);
    let g = serde_json::json!({
        "screen": [screen_width(), screen_height()],
        "board": rect(board.x, board.y, c * layout.width as f32, c * layout.height as f32),
        "trays": trays,
        "plates": plates,
        "robot": actor(robot_at),
        "human": humans.first().map(|&v| actor(v)),
        "humans": humans.iter().map(|&v| actor(v)).collect::<Vec<_>>(),
        "bubble": bubbles.iter().flatten().next(),
        "bubbles": bubbles,
    });
    crate::web::publish_geometry(&g.to_string());
}
