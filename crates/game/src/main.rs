//! The browser game: a fixed-step loop that feeds the participant's keys to
//! `kitchen::Session::step` and draws `Session::view` with `gfx` (on
//! miniquad); all rules live in the kitchen crate.

mod app;
mod duo;
mod gfx;
mod params;
mod remote;
mod render;
mod render_duo;
mod signal;
mod text;
mod web;

use std::sync::Arc;

use crate::gfx::*;
use kitchen::Kitchen;
use layout::{Dir, HumanInput};

use crate::app::{App, CROWD, Loaded, SEATS, Screen, StudyConfig, load};

fn key_input() -> Option<HumanInput> {
    [
        (KeyCode::Up, HumanInput::Key(Dir::Up)),
        (KeyCode::Down, HumanInput::Key(Dir::Down)),
        (KeyCode::Left, HumanInput::Key(Dir::Left)),
        (KeyCode::Right, HumanInput::Key(Dir::Right)),
        (KeyCode::Space, HumanInput::Wait),
    ]
    .into_iter()
    .find(|(k, _)| is_key_pressed(*k))
    .map(|(_, i)| i)
}

/// The window, every field given: `Conf::default()` would build miniquad's
/// logo as the window icon (21 KB of pixels in the wasm, and a browser tab
/// shows the page's own icon).
fn window_conf() -> Conf {
    Conf {
        window_title: "adviser".to_string(),
        window_width: 1366,
        window_height: 768,
        high_dpi: true,
        fullscreen: false,
        sample_count: 1,
        window_resizable: true,
        icon: None,
        platform: Default::default(),
    }
}

fn main() {
    gfx::run(window_conf(), game());
}

async fn game() {
    web::install_hook();
    let mut app = App::new(web::now_ms());
    let mut loaded: Option<Loaded> = None;
    let parsed = params_of(&mut app);
    // The tables load while the start screen is up (its Start button waits for them).
    let mut loading = None;
    match parsed {
        Ok(p) => {
            let path = format!("tables/{}.json", p.scenario);
            let (humans, condition) = (p.humans, p.condition);
            app.params = Some(p);
            loading = Some((gfx::Fetch::start(&path), path, humans, condition, app.remote.is_some()));
        }
        Err(e) => app.screen = Screen::Error(e),
    }
    loop {
        if let Some((fetch, path, humans, condition, seat)) = &loading
            && let Some(text) = fetch.retrieve()
        {
            let done = match text {
                Ok(text) => tables::Tables::from_json_as_written(&text)
                    .map_err(|e| e.to_string())
                    .and_then(|t| load(t, *humans, *condition, *seat))
                    .map_err(|e| format!("The advice tables {path} cannot be used: {e}")),
                Err(e) => Err(format!("The advice tables {path} could not be loaded: {e}")),
            };
            loading = None;
            match done {
                Ok(k) => loaded = Some(k),
                Err(e) => app.screen = Screen::Error(e),
            }
        }
        let kitchen: Option<Arc<Kitchen>> = loaded.as_ref().map(|l| l.kitchen().clone());
        app.now = web::now_ms();
        step(&mut app, loaded.as_ref(), key_input());
        if app.screen == Screen::End && !app.study && render::download_clicked() {
            let name = if app.duo.is_some() { "adviser-duo" } else { "adviser" };
            web::download(&format!("{name}-{}.jsonl", app.participant_id), app.log_text());
        }
        if SEATS && app.params.as_ref().is_some_and(|p| p.humans > 1) {
            render_duo::draw(&app, kitchen.as_deref());
        } else {
            render::draw(&app, kitchen.as_deref());
        }
        publish(&app, kitchen.is_some());
        cue(&app, kitchen.as_deref());
        next_frame().await;
    }
}

/// The session's parameters: from the study page's configuration (a
/// participant of a study, maybe in a room), else from the URL (pilot mode).
fn params_of(app: &mut App) -> Result<params::Params, String> {
    // A study page hands over the server's session; otherwise the URL decides (pilot mode).
    match web::study_config() {
        Some(json) => match serde_json::from_str::<StudyConfig>(&json) {
            Ok(c) => {
                app.study = true;
                app.resume = c.resume;
                if !SEATS && c.room.is_some() {
                    return Err(app::ONE_HUMAN.to_string());
                }
                let humans = c.room.as_ref().map_or(1, |r| r.humans);
                app.remote = c.room.as_ref().filter(|_| SEATS).map(remote::Remote::new);
                app.words = text::Words::with(&c.text);
                Ok(params::Params {
                    condition: c.condition,
                    participant_id: Some(c.participant_id),
                    study_id: c.study_id,
                    session_id: c.session_id,
                    seed: Some(c.seed),
                    duration_s: c.duration_s,
                    scenario: c.scenario,
                    humans,
                    priority: kitchen::crowd::Priority::Nearest,
                    duty: kitchen::crowd::Duty::Every,
                    language: c.language,
                })
            }
            Err(e) => Err(format!("The study page passed a configuration the game cannot read: {e}")),
        },
        None => params::parse(&web::query(), None).map_err(|e| e.to_string()),
    }
}

/// One frame's input: Start, a room seat's move, or a key for the session.
fn step(app: &mut App, loaded: Option<&Loaded>, key: Option<HumanInput>) {
    if SEATS && app.remote.is_some() {
        // A seat in a room: Start says ready; the server starts the clock.
        if app.screen == Screen::Start
            && loaded.is_some()
            && (render::start_clicked() || is_key_pressed(KeyCode::Enter))
            && let Some(r) = &mut app.remote
            && !r.ready
        {
            r.ready = true;
            web::room_send(&room_wire::ClientMsg::Ready.text());
        }
        app.update_remote(key);
    } else if app.screen == Screen::Start
        && let Some(l) = &loaded
        && (render::start_clicked() || is_key_pressed(KeyCode::Enter))
    {
        match l {
            Loaded::One(k) => app.start(k.clone()),
            Loaded::Many(c) if CROWD => app.start_duo(c.clone()),
            Loaded::Many(_) => app.screen = Screen::Error(app::NO_SCREEN.to_string()),
            // Only a room's page loads a seat, and its seat steps above.
            Loaded::Seat(_) => app.screen = Screen::Error("A seat in a room plays only with its room.".to_string()),
        }
    } else if CROWD && app.duo.is_some() {
        app.update_duo(duo::keys());
    } else {
        let any = key.is_some() || get_last_key_pressed().is_some() || is_mouse_button_pressed(MouseButton::Left);
        app.update(key, any);
    }
}

/// The sound condition's cue for this frame (the participant's own
/// advice; on only while playing), handed to the page when it changes.
fn cue(app: &App, kitchen: Option<&Kitchen>) {
    let Some(k) = kitchen.filter(|_| signal::heard(app.params.as_ref().map(|p| p.condition))) else { return };
    let on = app.screen == Screen::Playing && app.paused.is_none();
    let own = match (&app.remote, &app.view) {
        (Some(r), _) if SEATS => r.view.as_ref().and_then(|v| Some((v.step, v.advice.get(r.seat)?.clone()))),
        (None, Some(v)) if app.duo.is_none() => Some((v.step, v.advice.clone())),
        _ => None,
    };
    let (step, advice) = own.unwrap_or((0, kitchen::Advice::None));
    web::sound_cue(&signal::cue(k.layout(), step, &advice, on));
}

/// What the page's tests and the study page read: the view, the log and
/// the screen's name (`loaded`: the tables are in).
fn publish(app: &App, loaded: bool) {
    let view = match (&app.duo, &app.remote) {
        (Some(d), _) if CROWD => d.published(),
        (None, Some(r)) if SEATS => r.published(),
        _ => app.view.as_ref().map(|v| serde_json::to_string(v).expect("view serialises")).unwrap_or_default(),
    };
    let screen = match (&app.screen, loaded) {
        _ if app.paused.is_some() => "paused",
        (Screen::Start, false) => "loading", // the start screen, its tables on the way
        (s, _) => s.name(),
    };
    web::publish(&view, app.log_text(), screen);
}
