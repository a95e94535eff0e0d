//! Text, set by the browser: each string is drawn once by a 2D canvas
//! (every script and accent the page's fonts have, no font in the wasm) and
//! kept as a texture while the game keeps drawing it.

use std::collections::HashMap;

/// The font the game's text is set in (the page's sans-serif).
#[cfg(target_arch = "wasm32")]
const FAMILY: &str = "system-ui, \"DejaVu Sans\", sans-serif";

/// A string's size on screen, in logical pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextDimensions {
    pub width: f32,
    /// From the top of the line to its bottom (ascent and descent).
    pub height: f32,
    /// From the top of the line to the baseline.
    pub offset_y: f32,
}

/// A string set in device pixels: white, its coverage in alpha.
pub(crate) struct Raster {
    pub(crate) width: u16,
    pub(crate) height: u16,
    /// From the top to the baseline, in device pixels.
    pub(crate) ascent: f32,
    pub(crate) rgba: Vec<u8>,
}

/// How `text` measures at `px` logical pixels.
pub fn measure(text: &str, px: f32) -> TextDimensions {
    #[cfg(target_arch = "wasm32")]
    if let Some(m) = canvas::with(|c| c.metrics(text, px)) {
        return m;
    }
    // Outside a browser (tests): an even estimate.
    let width = text.chars().count() as f32 * px * 0.55;
    TextDimensions { width, height: px * 1.2, offset_y: px * 0.95 }
}

/// `text` set at `px` device pixels, or `None` outside a browser or for
/// an empty string.
pub(crate) fn raster(text: &str, px: f32) -> Option<Raster> {
    if text.trim().is_empty() {
        return None;
    }
    #[cfg(target_arch = "wasm32")]
    return canvas::with(|c| c.raster(text, px)).flatten();
    #[cfg(not(target_arch = "wasm32"))]
    {
        let _ = px;
        None
    }
}

/// Strings set into textures, dropped when a few frames pass unused.
pub(crate) struct Cache<T> {
    entries: HashMap<(String, u32), Entry<T>>,
    frame: u64,
}

pub(crate) struct Entry<T> {
    /// The texture and its size in device pixels; `None` for a string
    /// with nothing to show.
    pub(crate) texture: Option<(T, u16, u16)>,
    pub(crate) ascent: f32,
    used: u64,
}

/// Frames a string stays set after it was last drawn.
const KEEP_FRAMES: u64 = 90;

impl<T: Copy> Cache<T> {
    pub(crate) fn new() -> Self {
        Cache { entries: HashMap::new(), frame: 0 }
    }

    /// The entry for `text` at `px` device pixels, set (and its texture
    /// made by `make`) when not yet there.
    pub(crate) fn get(&mut self, text: &str, px: f32, make: impl FnOnce(&Raster) -> T) -> &Entry<T> {
        let key = (text.to_string(), px.round() as u32);
        let frame = self.frame;
        let entry = self.entries.entry(key).or_insert_with(|| match raster(text, px.round()) {
            Some(r) => Entry { texture: Some((make(&r), r.width, r.height)), ascent: r.ascent, used: frame },
            None => Entry { texture: None, ascent: 0.0, used: frame },
        });
        entry.used = frame;
        entry
    }

    /// After a frame: the textures of strings not drawn for a while, to delete.
    pub(crate) fn end_frame(&mut self) -> Vec<T> {
        self.frame += 1;
        let frame = self.frame;
        let mut gone = Vec::new();
        self.entries.retain(|_, e| {
            let keep = frame - e.used <= KEEP_FRAMES;
            if !keep && let Some((t, _, _)) = e.texture {
                gone.push(t);
            }
            keep
        });
        gone
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.entries.len()
    }
}

#[cfg(target_arch = "wasm32")]
mod canvas {
    //! The page's 2D canvas that sets the strings.
    use wasm_bindgen::JsCast;
    use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement};

    use super::{FAMILY, Raster, TextDimensions};

    pub(super) struct Canvas {
        element: HtmlCanvasElement,
        ctx: CanvasRenderingContext2d,
    }

    thread_local! {
        static CANVAS: Option<Canvas> = open();
    }

    fn open() -> Option<Canvas> {
        let element: HtmlCanvasElement =
            web_sys::window()?.document()?.create_element("canvas").ok()?.dyn_into().ok()?;
        // Read back once per string: a canvas kept in memory, not on the GPU.
        let options = js_sys::Object::new();
        js_sys::Reflect::set(&options, &"willReadFrequently".into(), &true.into()).ok()?;
        let ctx = element.get_context_with_context_options("2d", &options).ok()??.dyn_into().ok()?;
        Some(Canvas { element, ctx })
    }

    pub(super) fn with<R>(f: impl FnOnce(&Canvas) -> R) -> Option<R> {
        CANVAS.with(|c| c.as_ref().map(f))
    }

    impl Canvas {
        fn font(&self, px: f32) {
            // In tenths of a pixel, written without float formatting (which
            // would link core's float printer into the wasm).
            let tenths = (px * 10.0).round() as u32;
            self.ctx.set_font(&format!("{}.{}px {FAMILY}", tenths / 10, tenths % 10));
        }

        /// Width and line metrics at `px` (the font's, so that every
        /// string of a size shares one baseline).
        fn line(&self, text: &str, px: f32) -> (f32, f32, f32) {
            self.font(px);
            match self.ctx.measure_text(text) {
                Ok(m) => {
                    let (a, d) = (m.font_bounding_box_ascent() as f32, m.font_bounding_box_descent() as f32);
                    let (a, d) = if a > 0.0 { (a, d) } else { (px * 0.95, px * 0.25) };
                    (m.width() as f32, a, d)
                }
                Err(_) => (text.chars().count() as f32 * px * 0.55, px * 0.95, px * 0.25),
            }
        }

        pub(super) fn metrics(&self, text: &str, px: f32) -> TextDimensions {
            let (width, ascent, descent) = self.line(text, px);
            TextDimensions { width, height: ascent + descent, offset_y: ascent }
        }

        pub(super) fn raster(&self, text: &str, px: f32) -> Option<Raster> {
            let (w, a, d) = self.line(text, px);
            // A pixel's margin each side for the glyphs' overhang.
            let (width, height) = ((w.ceil() as u32 + 2).min(4096), ((a + d).ceil() as u32 + 2).min(1024));
            self.element.set_width(width);
            self.element.set_height(height);
            // Resizing resets the context's state.
            self.font(px);
            self.ctx.set_fill_style_str("#fff");
            self.ctx.set_text_baseline("alphabetic");
            self.ctx.fill_text(text, 1.0, (a + 1.0) as f64).ok()?;
            let data = self.ctx.get_image_data(0.0, 0.0, width as f64, height as f64).ok()?;
            Some(Raster { width: width as u16, height: height as u16, ascent: a + 1.0, rgba: data.data().0 })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_a_browser_text_measures_by_its_characters() {
        let d = measure("abcd", 20.0);
        assert_eq!(d.width, 44.0);
        assert!(d.offset_y < d.height);
        assert!(measure("Käse", 20.0).width == d.width, "characters, not bytes");
    }

    #[test]
    fn strings_not_drawn_for_a_while_are_dropped() {
        let mut c = Cache::<u32>::new();
        c.get("timer 0:59", 24.0, |_| 1);
        c.get("Start", 24.0, |_| 2);
        for _ in 0..KEEP_FRAMES {
            c.get("Start", 24.0, |_| 3);
            assert!(c.end_frame().is_empty());
        }
        assert_eq!(c.len(), 2);
        c.get("Start", 24.0, |_| 3);
        c.end_frame();
        // Outside a browser nothing is set, so there is no texture to delete.
        assert_eq!(c.len(), 1, "only the string still drawn is kept");
    }
}
