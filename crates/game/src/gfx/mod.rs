//! The game's drawing layer on miniquad: coloured shapes in logical pixels,
//! text set by the browser, the frame's keys and clicks, files fetched from
//! the page's origin. It replaces macroquad, whose font rasterizer and
//! built-in font were a third of the page's weight; the names follow
//! macroquad's, so the drawing code reads as before.
//!
//! ```ignore
//! gfx::run(conf, async {
//!     loop {
//!         clear_background(WHITE);
//!         draw_rectangle(10.0, 10.0, 100.0, 50.0, Color::new(0.9, 0.1, 0.1, 1.0));
//!         next_frame().await;
//!     }
//! });
//! ```

mod batch;
mod geom;
mod stage;
mod text;

use std::cell::RefCell;
use std::rc::Rc;

pub use geom::{Color, Rect, Vec2, WHITE, vec2};
pub use miniquad::conf::Conf;
pub use miniquad::{KeyCode, MouseButton};
pub use stage::{mouse_position, next_frame, run};
pub use text::TextDimensions;

/// A shape (its points and triangles) drawn with the white pixel.
fn shape(color: Color, (points, indices): (impl AsRef<[batch::Point]>, impl AsRef<[u16]>)) {
    stage::with(|g| {
        let white = g.white;
        g.push(white, color, points.as_ref(), indices.as_ref())
    });
}

/// Clear the screen to `color` (what was drawn before it this frame goes).
pub fn clear_background(color: Color) {
    stage::with(|g| g.clear(color));
}

/// A filled rectangle, top-left corner at `(x, y)`.
pub fn draw_rectangle(x: f32, y: f32, w: f32, h: f32, color: Color) {
    shape(color, batch::rectangle(x, y, w, h));
}

/// A rectangle's outline, a band `thickness / 2` wide inside its edges.
pub fn draw_rectangle_lines(x: f32, y: f32, w: f32, h: f32, thickness: f32, color: Color) {
    shape(color, batch::rectangle_outline(x, y, w, h, thickness));
}

/// A filled circle around `(x, y)`.
pub fn draw_circle(x: f32, y: f32, r: f32, color: Color) {
    shape(color, batch::disc(x, y, r));
}

/// A circle's outline, `thickness` wide, centred on the radius.
pub fn draw_circle_lines(x: f32, y: f32, r: f32, thickness: f32, color: Color) {
    shape(color, batch::ring(x, y, r, thickness));
}

/// A line `thickness` wide.
pub fn draw_line(x1: f32, y1: f32, x2: f32, y2: f32, thickness: f32, color: Color) {
    shape(color, batch::line(x1, y1, x2, y2, thickness));
}

/// A filled triangle.
pub fn draw_triangle(a: Vec2, b: Vec2, c: Vec2, color: Color) {
    shape(color, ([(a.x, a.y, 0.0, 0.0), (b.x, b.y, 0.0, 0.0), (c.x, c.y, 0.0, 0.0)], [0, 1, 2]));
}

/// `text` with its baseline at `y`, `px` logical pixels high.
pub fn draw_text(text: &str, x: f32, y: f32, px: f32, color: Color) {
    stage::with(|g| g.text(text, x, y, px, color));
}

/// How `text` measures at `px` logical pixels.
pub fn measure_text(text: &str, px: f32) -> TextDimensions {
    text::measure(text, px)
}

/// The logical screen's width (CSS pixels in a browser).
pub fn screen_width() -> f32 {
    stage::with(|g| g.screen.0).unwrap_or(1366.0)
}

/// The logical screen's height.
pub fn screen_height() -> f32 {
    stage::with(|g| g.screen.1).unwrap_or(768.0)
}

/// Whether `key` went down this frame (repeats excluded).
pub fn is_key_pressed(key: KeyCode) -> bool {
    stage::with(|g| g.input.pressed.contains(&key)).unwrap_or(false)
}

/// The last key that went down this frame.
pub fn get_last_key_pressed() -> Option<KeyCode> {
    stage::with(|g| g.input.order.last().copied()).flatten()
}

/// Whether `button` was pressed this frame.
pub fn is_mouse_button_pressed(button: MouseButton) -> bool {
    stage::with(|g| g.input.clicked.contains(&button)).unwrap_or(false)
}

/// Seconds since some fixed moment (the page's clock is `web::now_ms`).
#[cfg(not(target_arch = "wasm32"))]
pub fn get_time() -> f64 {
    miniquad::date::now()
}

/// A file on its way from the page's origin.
pub struct Fetch {
    done: Rc<RefCell<Option<Result<String, String>>>>,
}

impl Fetch {
    /// Start fetching `path`, relative to the page.
    pub fn start(path: &str) -> Fetch {
        let done = Rc::new(RefCell::new(None));
        let slot = done.clone();
        miniquad::fs::load_file(path, move |r| {
            let text = r
                .map_err(|e| format!("{e:?}"))
                .and_then(|bytes| String::from_utf8(bytes).map_err(|_| "the file is not UTF-8".to_string()));
            *slot.borrow_mut() = Some(text);
        });
        Fetch { done }
    }

    /// The file's text once it is there (once).
    pub fn retrieve(&self) -> Option<Result<String, String>> {
        self.done.borrow_mut().take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_window_nothing_is_drawn_and_no_key_is_down() {
        // The drawing calls are no-ops before the window opens (as in tests).
        draw_rectangle(0.0, 0.0, 10.0, 10.0, WHITE);
        draw_text("x", 0.0, 0.0, 12.0, WHITE);
        assert!(!is_key_pressed(KeyCode::Up) && get_last_key_pressed().is_none());
        assert_eq!((screen_width(), screen_height()), (1366.0, 768.0));
    }

    #[test]
    fn a_rectangle_holds_its_edges() {
        let r = Rect::new(10.0, 20.0, 30.0, 40.0);
        assert!(r.contains(vec2(10.0, 20.0)) && r.contains(vec2(40.0, 60.0)) && r.contains(vec2(25.0, 30.0)));
        assert!(!r.contains(vec2(9.9, 30.0)) && !r.contains(vec2(25.0, 60.1)));
        assert_eq!(vec2(0.0, 10.0).lerp(vec2(10.0, 20.0), 0.25), vec2(2.5, 12.5));
    }
}
