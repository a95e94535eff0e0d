//! The window and its frames, on miniquad: the game's `async` loop polled
//! once a frame, the frame's batch drawn with one pipeline, and the
//! frame's input.

use std::cell::RefCell;
use std::collections::HashSet;
use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll, Waker};

use miniquad::{
    Bindings, BlendFactor, BlendState, BlendValue, BufferId, BufferLayout, BufferSource, BufferType, BufferUsage,
    Equation, EventHandler, KeyCode, KeyMods, MouseButton, PassAction, Pipeline, PipelineParams, RenderingBackend,
    ShaderMeta, ShaderSource, TextureId, UniformBlockLayout, VertexAttribute, VertexFormat,
};

use super::batch::{self, Batch, MAX_INDICES, MAX_VERTICES, Vertex};
use super::geom::{Color, Vec2};
use super::text::{Cache, Raster};

/// What the frame's drawing calls reach: the GL objects and the batch.
pub(crate) struct Gfx {
    ctx: Box<dyn RenderingBackend>,
    pipeline: Pipeline,
    vertices: BufferId,
    indices: BufferId,
    /// A white pixel: shapes are drawn with it.
    pub(crate) white: TextureId,
    pub(crate) batch: Batch<TextureId>,
    pub(crate) text: Cache<TextureId>,
    clear: Color,
    /// Whether this frame's pass has begun (the first one clears).
    begun: bool,
    pub(crate) input: Input,
    /// The logical screen's size and the device pixels per logical pixel.
    pub(crate) screen: (f32, f32, f32),
}

/// The frame's input, as the drawing code asks for it.
#[derive(Default)]
pub(crate) struct Input {
    pub(crate) pressed: HashSet<KeyCode>,
    /// Keys in the order they went down this frame.
    pub(crate) order: Vec<KeyCode>,
    pub(crate) clicked: HashSet<MouseButton>,
    /// The pointer, in device pixels.
    pub(crate) mouse: (f32, f32),
}

thread_local! {
    static GFX: RefCell<Option<Gfx>> = const { RefCell::new(None) };
}

/// Run `f` on the window's state (`None` before the window is open, as in tests).
pub(crate) fn with<R>(f: impl FnOnce(&mut Gfx) -> R) -> Option<R> {
    GFX.with(|g| g.borrow_mut().as_mut().map(f))
}

const VERTEX: &str = r#"#version 100
attribute vec2 pos;
attribute vec2 uv;
attribute vec4 color;
varying lowp vec4 v_color;
varying lowp vec2 v_uv;
void main() {
    gl_Position = vec4(pos, 0.0, 1.0);
    v_color = color;
    v_uv = uv;
}
"#;

const FRAGMENT: &str = r#"#version 100
varying lowp vec4 v_color;
varying lowp vec2 v_uv;
uniform sampler2D tex;
void main() {
    gl_FragColor = v_color * texture2D(tex, v_uv);
}
"#;

impl Gfx {
    fn new() -> Gfx {
        let mut ctx = miniquad::window::new_rendering_backend();
        let shader = ctx
            .new_shader(
                ShaderSource::Glsl { vertex: VERTEX, fragment: FRAGMENT },
                ShaderMeta { images: vec!["tex".to_string()], uniforms: UniformBlockLayout { uniforms: vec![] } },
            )
            .expect("the game's shader compiles");
        let pipeline = ctx.new_pipeline(
            &[BufferLayout::default()],
            &[
                VertexAttribute::new("pos", VertexFormat::Float2),
                VertexAttribute::new("uv", VertexFormat::Float2),
                VertexAttribute::new("color", VertexFormat::Float4),
            ],
            shader,
            PipelineParams {
                color_blend: Some(BlendState::new(
                    Equation::Add,
                    BlendFactor::Value(BlendValue::SourceAlpha),
                    BlendFactor::OneMinusValue(BlendValue::SourceAlpha),
                )),
                ..Default::default()
            },
        );
        let vertices =
            ctx.new_buffer(BufferType::VertexBuffer, BufferUsage::Stream, BufferSource::empty::<Vertex>(MAX_VERTICES));
        let indices =
            ctx.new_buffer(BufferType::IndexBuffer, BufferUsage::Stream, BufferSource::empty::<u16>(MAX_INDICES));
        let white = ctx.new_texture_from_rgba8(1, 1, &[255, 255, 255, 255]);
        Gfx {
            ctx,
            pipeline,
            vertices,
            indices,
            white,
            batch: Batch::new(),
            text: Cache::new(),
            clear: Color::new(0.0, 0.0, 0.0, 1.0),
            begun: false,
            input: Input::default(),
            screen: (1.0, 1.0, 1.0),
        }
    }

    /// Add triangles with `texture`, drawing what is batched first when
    /// they do not fit.
    pub(crate) fn push(&mut self, texture: TextureId, color: Color, points: &[batch::Point], indices: &[u16]) {
        if !self.batch.fits(points.len(), indices.len()) {
            self.flush();
        }
        if self.batch.fits(points.len(), indices.len()) {
            self.batch.push(texture, [color.r, color.g, color.b, color.a], points, indices);
        }
    }

    /// Drop what is batched and clear the screen to `color` this frame.
    pub(crate) fn clear(&mut self, color: Color) {
        self.batch.clear();
        self.clear = color;
        self.begun = false;
    }

    /// A texture for a string the browser set.
    pub(crate) fn texture(ctx: &mut dyn RenderingBackend, r: &Raster) -> TextureId {
        ctx.new_texture_from_rgba8(r.width, r.height, &r.rgba)
    }

    /// `text` at `(x, baseline y)` in logical pixels, `px` high.
    pub(crate) fn text(&mut self, text: &str, x: f32, y: f32, px: f32, color: Color) {
        let dpi = self.screen.2;
        let ctx = &mut *self.ctx;
        let entry = self.text.get(text, px * dpi, |r| Gfx::texture(ctx, r));
        let Some((texture, w, h)) = entry.texture else { return };
        let (w, h, top) = (w as f32 / dpi, h as f32 / dpi, y - entry.ascent / dpi);
        let (points, indices) = batch::rectangle(x - 1.0 / dpi, top, w, h);
        self.push(texture, color, &points, &indices);
    }

    /// Draw what is batched.
    fn flush(&mut self) {
        if self.batch.is_empty() && self.begun {
            return;
        }
        self.ctx.buffer_update(self.vertices, BufferSource::slice(&self.batch.vertices));
        self.ctx.buffer_update(self.indices, BufferSource::slice(&self.batch.indices));
        let c = self.clear;
        let action = if self.begun { PassAction::Nothing } else { PassAction::clear_color(c.r, c.g, c.b, c.a) };
        self.ctx.begin_default_pass(action);
        self.begun = true;
        self.ctx.apply_pipeline(&self.pipeline);
        for run in &self.batch.runs {
            self.ctx.apply_bindings(&Bindings {
                vertex_buffers: vec![self.vertices],
                index_buffer: self.indices,
                images: vec![run.texture],
            });
            self.ctx.draw(run.start as i32, run.count as i32, 1);
        }
        self.ctx.end_render_pass();
        self.batch.clear();
    }

    fn begin_frame(&mut self) {
        let (w, h) = miniquad::window::screen_size();
        let dpi = miniquad::window::dpi_scale().max(0.1);
        self.screen = (w / dpi, h / dpi, dpi);
        self.batch.resize(w / dpi, h / dpi);
    }

    fn end_frame(&mut self) {
        self.flush();
        self.ctx.commit_frame();
        self.begun = false;
        for t in self.text.end_frame() {
            self.ctx.delete_texture(t);
        }
        self.input.pressed.clear();
        self.input.order.clear();
        self.input.clicked.clear();
    }
}

/// Open the window and run `game` (an endless loop that awaits
/// `next_frame` once a frame), as macroquad's `main` did.
pub fn run(conf: miniquad::conf::Conf, game: impl Future<Output = ()> + 'static) {
    let game: Pin<Box<dyn Future<Output = ()>>> = Box::pin(game);
    miniquad::start(conf, move || {
        GFX.with(|g| *g.borrow_mut() = Some(Gfx::new()));
        Box::new(Stage { game: Some(game) })
    });
}

struct Stage {
    game: Option<Pin<Box<dyn Future<Output = ()>>>>,
}

impl EventHandler for Stage {
    fn update(&mut self) {}

    fn draw(&mut self) {
        with(Gfx::begin_frame);
        if let Some(game) = &mut self.game {
            let mut cx = Context::from_waker(Waker::noop());
            if game.as_mut().poll(&mut cx).is_ready() {
                self.game = None;
            }
        }
        with(Gfx::end_frame);
    }

    fn key_down_event(&mut self, key: KeyCode, _mods: KeyMods, repeat: bool) {
        if !repeat {
            with(|g| {
                g.input.pressed.insert(key);
                g.input.order.push(key);
            });
        }
    }

    fn mouse_motion_event(&mut self, x: f32, y: f32) {
        with(|g| g.input.mouse = (x, y));
    }

    fn mouse_button_down_event(&mut self, button: MouseButton, x: f32, y: f32) {
        with(|g| {
            g.input.mouse = (x, y);
            g.input.clicked.insert(button);
        });
    }
}

/// Wait for the next frame: the rest of the loop runs after this frame is drawn.
pub fn next_frame() -> impl Future<Output = ()> {
    let mut drawn = false;
    std::future::poll_fn(move |_| {
        if drawn {
            Poll::Ready(())
        } else {
            drawn = true;
            Poll::Pending
        }
    })
}

/// The pointer in logical pixels.
pub fn mouse_position() -> Vec2 {
    with(|g| Vec2::new(g.input.mouse.0 / g.screen.2, g.input.mouse.1 / g.screen.2)).unwrap_or_default()
}
