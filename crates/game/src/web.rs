//! The page around the canvas, through wasm-bindgen and web-sys: URL
//! parameters, the clock, localStorage, the test hook and the log download.
//! Natively (for development) the same functions fall back to plain values.

#[cfg(target_arch = "wasm32")]
mod imp {
    use std::cell::RefCell;

    use wasm_bindgen::JsCast;
    use wasm_bindgen::prelude::*;

    thread_local! {
        static HOOK: RefCell<(String, String, String)> = const { RefCell::new((String::new(), String::new(), String::new())) };
        /// When the first frame was drawn (ms since navigation), for `window.adviser.firstFrame()`.
        static FIRST_FRAME: std::cell::Cell<f64> = const { std::cell::Cell::new(-1.0) };
        static GEOMETRY: RefCell<String> = const { RefCell::new(String::new()) };
        /// The last sound cue handed to the page.
        static CUE: RefCell<String> = const { RefCell::new(String::new()) };
    }

    /// The query string of the page (`?a=b`).
    pub fn query() -> String {
        web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default()
    }

    /// Milliseconds from the page's time origin.
    pub fn now_ms() -> f64 {
        web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
    }

    /// A stored value.
    pub fn storage_get(key: &str) -> Option<String> {
        web_sys::window()?.local_storage().ok()??.get_item(key).ok()?
    }

    /// Store a value (best effort).
    pub fn storage_set(key: &str, value: &str) {
        if let Some(s) = web_sys::window().and_then(|w| w.local_storage().ok().flatten()) {
            let _ = s.set_item(key, value);
        }
    }

    /// The page is hidden (another tab, a minimised window).
    pub fn page_hidden() -> bool {
        web_sys::window().and_then(|w| w.document()).is_some_and(|d| d.hidden())
    }

    /// The game's canvas has the keyboard focus, in a focused page.
    pub fn canvas_focused() -> bool {
        let Some(doc) = web_sys::window().and_then(|w| w.document()) else { return true };
        doc.has_focus().unwrap_or(true) && doc.active_element().is_some_and(|e| e.id() == "glcanvas")
    }

    /// The study page's configuration (`window.adviserStudy`, as JSON), when
    /// the page runs a server-assigned session.
    pub fn study_config() -> Option<String> {
        let window = web_sys::window()?;
        let v = js_sys::Reflect::get(&window, &"adviserStudy".into()).ok()?;
        if v.is_undefined() || v.is_null() {
            return None;
        }
        js_sys::JSON::stringify(&v).ok()?.as_string()
    }

    /// Hand log line `n` to the page (`window.adviserLine(n, text)`), which
    /// keeps it until the server has it.
    pub fn emit_line(n: u32, text: &str) {
        let Some(window) = web_sys::window() else { return };
        let Ok(f) = js_sys::Reflect::get(&window, &"adviserLine".into()) else { return };
        if let Some(f) = f.dyn_ref::<js_sys::Function>() {
            let _ = f.call2(&JsValue::NULL, &JsValue::from(n), &JsValue::from_str(text));
        }
    }

    /// Install `window.adviser = { view(), log(), screen(), geometry(), firstFrame() }` for
    /// tests and the study server (`firstFrame()`: when the first frame was drawn, in ms
    /// since navigation, or -1).
    pub fn install_hook() {
        let Some(window) = web_sys::window() else { return };
        let obj = js_sys::Object::new();
        let view = Closure::<dyn Fn() -> String>::new(|| HOOK.with(|h| h.borrow().0.clone()));
        let log = Closure::<dyn Fn() -> String>::new(|| HOOK.with(|h| h.borrow().1.clone()));
        let screen = Closure::<dyn Fn() -> String>::new(|| HOOK.with(|h| h.borrow().2.clone()));
        let geometry = Closure::<dyn Fn() -> String>::new(|| GEOMETRY.with(|g| g.borrow().clone()));
        let _ = js_sys::Reflect::set(&obj, &"geometry".into(), geometry.as_ref());
        geometry.forget();
        let first = Closure::<dyn Fn() -> f64>::new(|| FIRST_FRAME.with(|f| f.get()));
        let _ = js_sys::Reflect::set(&obj, &"firstFrame".into(), first.as_ref());
        first.forget();
        let _ = js_sys::Reflect::set(&obj, &"view".into(), view.as_ref());
        let _ = js_sys::Reflect::set(&obj, &"log".into(), log.as_ref());
        let _ = js_sys::Reflect::set(&obj, &"screen".into(), screen.as_ref());
        view.forget();
        log.forget();
        screen.forget();
        let _ = js_sys::Reflect::set(&window, &"adviser".into(), &obj);
    }

    /// Hand the sound condition's cue to the page's audio module
    /// (`window.adviserSound(json)`), only when it changed.
    pub fn sound_cue(json: &str) {
        let changed = CUE.with(|c| {
            let mut c = c.borrow_mut();
            let changed = *c != json;
            if changed {
                *c = json.to_string();
            }
            changed
        });
        if !changed {
            return;
        }
        let Some(window) = web_sys::window() else { return };
        let Ok(f) = js_sys::Reflect::get(&window, &"adviserSound".into()) else { return };
        if let Some(f) = f.dyn_ref::<js_sys::Function>() {
            let _ = f.call1(&JsValue::NULL, &JsValue::from_str(json));
        }
    }

    /// The page's audio module could not start (`window.adviserAudio.failed`).
    pub fn sound_failed() -> bool {
        let run = || -> Option<bool> {
            let window: JsValue = web_sys::window()?.into();
            let audio = js_sys::Reflect::get(&window, &"adviserAudio".into()).ok()?;
            js_sys::Reflect::get(&audio, &"failed".into()).ok()?.as_bool()
        };
        run().unwrap_or(false)
    }

    /// Publish where things were drawn in the last frame (JSON, CSS pixels).
    pub fn publish_geometry(json: &str) {
        GEOMETRY.with(|g| {
            let mut g = g.borrow_mut();
            if *g != json {
                *g = json.to_string();
            }
        });
    }

    /// Publish the current view (JSON), log (JSON lines) and screen name to the hook.
    pub fn publish(view: &str, log: &str, screen: &str) {
        HOOK.with(|h| {
            let mut h = h.borrow_mut();
            if h.0 != view {
                h.0 = view.to_string();
            }
            if h.1.len() != log.len() {
                h.1 = log.to_string();
            }
            if h.2 != screen {
                if h.2.is_empty() {
                    FIRST_FRAME.with(|f| f.set(now_ms()));
                }
                h.2 = screen.to_string();
            }
        });
    }

    /// The room messages the page has received since the last call
    /// (`window.adviserRoom.take()`, an array of JSON texts).
    pub fn room_take() -> Vec<String> {
        let run = || -> Option<Vec<String>> {
            let window = web_sys::window()?;
            let room = js_sys::Reflect::get(&window, &"adviserRoom".into()).ok()?;
            let take = js_sys::Reflect::get(&room, &"take".into()).ok()?;
            let f = take.dyn_ref::<js_sys::Function>()?;
            let arr: js_sys::Array = f.call0(&room).ok()?.dyn_into().ok()?;
            Some(arr.iter().filter_map(|v| v.as_string()).collect())
        };
        run().unwrap_or_default()
    }

    /// Send a message to the room (`window.adviserRoom.send(text)`).
    pub fn room_send(text: &str) {
        let run = || -> Option<()> {
            let window = web_sys::window()?;
            let room = js_sys::Reflect::get(&window, &"adviserRoom".into()).ok()?;
            let send = js_sys::Reflect::get(&room, &"send".into()).ok()?;
            send.dyn_ref::<js_sys::Function>()?.call1(&room, &JsValue::from_str(text)).ok()?;
            Some(())
        };
        let _ = run();
    }

    /// Offer `text` as a file download.
    pub fn download(name: &str, text: &str) {
        let run = || -> Option<()> {
            let parts = js_sys::Array::of1(&JsValue::from_str(text));
            let opts = web_sys::BlobPropertyBag::new();
            opts.set_type("application/x-ndjson");
            let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &opts).ok()?;
            let url = web_sys::Url::create_object_url_with_blob(&blob).ok()?;
            let doc = web_sys::window()?.document()?;
            let a: web_sys::HtmlAnchorElement = doc.create_element("a").ok()?.dyn_into().ok()?;
            a.set_href(&url);
            a.set_download(name);
            doc.body()?.append_child(&a).ok()?;
            a.click();
            a.remove();
            Some(())
        };
        let _ = run();
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod imp {
    /// The query string: `ADVISER_QUERY` natively.
    pub fn query() -> String {
        std::env::var("ADVISER_QUERY").unwrap_or_else(|_| "?condition=least-limiting".to_string())
    }

    /// Milliseconds from the start.
    pub fn now_ms() -> f64 {
        crate::gfx::get_time() * 1000.0
    }

    /// No storage natively.
    pub fn storage_get(_key: &str) -> Option<String> {
        None
    }

    /// No storage natively.
    pub fn storage_set(_key: &str, _value: &str) {}

    /// Natively the window is never hidden.
    pub fn page_hidden() -> bool {
        false
    }

    /// Natively the window has the focus.
    pub fn canvas_focused() -> bool {
        true
    }

    /// The study configuration: `ADVISER_STUDY` natively.
    pub fn study_config() -> Option<String> {
        std::env::var("ADVISER_STUDY").ok()
    }

    /// Natively lines go nowhere.
    pub fn emit_line(_n: u32, _text: &str) {}

    /// No hook natively.
    pub fn install_hook() {}

    /// No hook natively.
    pub fn publish(_view: &str, _log: &str, _screen: &str) {}

    /// No hook natively.
    pub fn publish_geometry(_json: &str) {}

    /// No sound natively.
    pub fn sound_cue(_json: &str) {}

    /// No sound natively, and nothing failed.
    pub fn sound_failed() -> bool {
        false
    }

    /// No room natively.
    pub fn room_take() -> Vec<String> {
        Vec::new()
    }

    /// No room natively.
    pub fn room_send(_text: &str) {}

    /// Natively the log is written to the current directory.
    pub fn download(name: &str, text: &str) {
        let _ = std::fs::write(name, text);
    }
}

pub use imp::*;
