//! The frame's geometry: shapes as coloured triangles in logical pixels,
//! grouped into runs of one texture. Pure (no GL): `stage` uploads it.

/// One vertex: position in clip space, texture coordinate, colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Vertex {
    pub(crate) pos: [f32; 2],
    pub(crate) uv: [f32; 2],
    pub(crate) color: [f32; 4],
}

/// A run of indices drawn with one texture (`T` is the texture's handle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Run<T> {
    pub(crate) texture: T,
    pub(crate) start: usize,
    pub(crate) count: usize,
}

/// A shape's corner: `(x, y)` in logical pixels and `(u, v)` on its texture.
pub(crate) type Point = (f32, f32, f32, f32);

/// The most vertices one upload holds (indices are `u16`).
pub(crate) const MAX_VERTICES: usize = 16_384;
/// The most indices one upload holds.
pub(crate) const MAX_INDICES: usize = MAX_VERTICES * 3;

/// Triangles waiting to be drawn, in drawing order.
#[derive(Debug)]
pub(crate) struct Batch<T> {
    /// The logical screen's size, for the mapping to clip space.
    size: (f32, f32),
    pub(crate) vertices: Vec<Vertex>,
    pub(crate) indices: Vec<u16>,
    pub(crate) runs: Vec<Run<T>>,
}

impl<T: Copy + PartialEq> Batch<T> {
    pub(crate) fn new() -> Self {
        Batch { size: (1.0, 1.0), vertices: Vec::new(), indices: Vec::new(), runs: Vec::new() }
    }

    /// Set the logical screen size the next shapes are placed in.
    pub(crate) fn resize(&mut self, width: f32, height: f32) {
        self.size = (width.max(1.0), height.max(1.0));
    }

    pub(crate) fn clear(&mut self) {
        self.vertices.clear();
        self.indices.clear();
        self.runs.clear();
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Whether `vertices` and `indices` more still fit in one upload.
    pub(crate) fn fits(&self, vertices: usize, indices: usize) -> bool {
        self.vertices.len() + vertices <= MAX_VERTICES && self.indices.len() + indices <= MAX_INDICES
    }

    /// Clip-space position of the logical pixel `(x, y)` (origin top left).
    pub(crate) fn clip(&self, x: f32, y: f32) -> [f32; 2] {
        [x / self.size.0 * 2.0 - 1.0, 1.0 - y / self.size.1 * 2.0]
    }

    /// Add triangles: `points` as `(x, y, u, v)` in logical pixels, indices
    /// into `points`. The caller checks `fits` first.
    pub(crate) fn push(&mut self, texture: T, color: [f32; 4], points: &[Point], indices: &[u16]) {
        let base = self.vertices.len() as u16;
        for &(x, y, u, v) in points {
            let pos = self.clip(x, y);
            self.vertices.push(Vertex { pos, uv: [u, v], color });
        }
        let start = self.indices.len();
        self.indices.extend(indices.iter().map(|i| base + i));
        match self.runs.last_mut() {
            Some(run) if run.texture == texture => run.count += indices.len(),
            _ => self.runs.push(Run { texture, start, count: indices.len() }),
        }
    }
}

/// A filled rectangle's corners and two triangles.
pub(crate) fn rectangle(x: f32, y: f32, w: f32, h: f32) -> ([Point; 4], [u16; 6]) {
    ([(x, y, 0.0, 0.0), (x + w, y, 1.0, 0.0), (x + w, y + h, 1.0, 1.0), (x, y + h, 0.0, 1.0)], [0, 1, 2, 0, 2, 3])
}

/// A rectangle's outline of thickness `t`: a band `t / 2` wide inside its
/// edges (macroquad's measure, so the game's art keeps its proportions).
pub(crate) fn rectangle_outline(x: f32, y: f32, w: f32, h: f32, t: f32) -> ([Point; 8], [u16; 24]) {
    let t = t / 2.0;
    let p = |x: f32, y: f32| (x, y, 0.0, 0.0);
    (
        [
            p(x, y),
            p(x + w, y),
            p(x + w, y + h),
            p(x, y + h),
            p(x + t, y + t),
            p(x + w - t, y + t),
            p(x + w - t, y + h - t),
            p(x + t, y + h - t),
        ],
        [0, 1, 4, 1, 4, 5, 1, 5, 6, 1, 2, 6, 3, 7, 2, 2, 7, 6, 0, 4, 3, 3, 4, 7],
    )
}

/// Sides of the polygon that stands for a circle.
pub(crate) const CIRCLE_SIDES: usize = 32;

/// A filled circle as a fan around its centre.
pub(crate) fn disc(x: f32, y: f32, r: f32) -> (Vec<Point>, Vec<u16>) {
    let mut points = vec![(x, y, 0.0, 0.0)];
    let mut indices = Vec::with_capacity(CIRCLE_SIDES * 3);
    for i in 0..CIRCLE_SIDES {
        let a = i as f32 / CIRCLE_SIDES as f32 * std::f32::consts::TAU;
        points.push((x + r * a.cos(), y + r * a.sin(), 0.0, 0.0));
        let (j, k) = (1 + i as u16, 1 + ((i + 1) % CIRCLE_SIDES) as u16);
        indices.extend([0, j, k]);
    }
    (points, indices)
}

/// A circle's outline `t` thick, centred on the radius.
pub(crate) fn ring(x: f32, y: f32, r: f32, t: f32) -> (Vec<Point>, Vec<u16>) {
    let (inner, outer) = ((r - t / 2.0).max(0.0), r + t / 2.0);
    let mut points = Vec::with_capacity(CIRCLE_SIDES * 2);
    let mut indices = Vec::with_capacity(CIRCLE_SIDES * 6);
    for i in 0..CIRCLE_SIDES {
        let a = i as f32 / CIRCLE_SIDES as f32 * std::f32::consts::TAU;
        let (c, s) = (a.cos(), a.sin());
        points.push((x + inner * c, y + inner * s, 0.0, 0.0));
        points.push((x + outer * c, y + outer * s, 0.0, 0.0));
        let (i0, o0) = (2 * i as u16, 2 * i as u16 + 1);
        let next = 2 * ((i + 1) % CIRCLE_SIDES) as u16;
        indices.extend([i0, o0, next + 1, i0, next + 1, next]);
    }
    (points, indices)
}

/// A straight line `t` thick from `(x1, y1)` to `(x2, y2)`, as a quad.
pub(crate) fn line(x1: f32, y1: f32, x2: f32, y2: f32, t: f32) -> ([Point; 4], [u16; 6]) {
    let (dx, dy) = (x2 - x1, y2 - y1);
    let len = (dx * dx + dy * dy).sqrt().max(f32::EPSILON);
    let (nx, ny) = (-dy / len * t / 2.0, dx / len * t / 2.0);
    let p = |x: f32, y: f32| (x, y, 0.0, 0.0);
    ([p(x1 + nx, y1 + ny), p(x2 + nx, y2 + ny), p(x2 - nx, y2 - ny), p(x1 - nx, y1 - ny)], [0, 1, 2, 0, 2, 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The area a triangle list covers, in logical pixels (from clip space back).
    fn area(b: &Batch<u8>, size: (f32, f32)) -> f32 {
        let px = |v: &Vertex| ((v.pos[0] + 1.0) / 2.0 * size.0, (1.0 - v.pos[1]) / 2.0 * size.1);
        b.indices
            .chunks(3)
            .map(|t| {
                let [a, c, d] = [0, 1, 2].map(|i| px(&b.vertices[t[i] as usize]));
                ((c.0 - a.0) * (d.1 - a.1) - (d.0 - a.0) * (c.1 - a.1)).abs() / 2.0
            })
            .sum()
    }

    #[test]
    fn the_top_left_pixel_is_the_top_left_of_clip_space() {
        let mut b = Batch::<u8>::new();
        b.resize(200.0, 100.0);
        assert_eq!(b.clip(0.0, 0.0), [-1.0, 1.0]);
        assert_eq!(b.clip(200.0, 100.0), [1.0, -1.0]);
        assert_eq!(b.clip(100.0, 25.0), [0.0, 0.5]);
    }

    #[test]
    fn shapes_cover_the_area_they_stand_for() {
        let size = (400.0, 300.0);
        let check = |points: &[Point], indices: &[u16], want: f32, tolerance: f32| {
            let mut b = Batch::<u8>::new();
            b.resize(size.0, size.1);
            b.push(0, [1.0; 4], points, indices);
            let got = area(&b, size);
            assert!((got - want).abs() <= want * tolerance, "area {got}, expected {want}");
        };
        let (p, i) = rectangle(10.0, 20.0, 30.0, 40.0);
        check(&p, &i, 1200.0, 1e-4);
        // An outline of thickness t covers the outer minus the inner rectangle (inset t/2).
        let (p, i) = rectangle_outline(10.0, 20.0, 30.0, 40.0, 4.0);
        check(&p, &i, 1200.0 - 26.0 * 36.0, 1e-4);
        let (p, i) = line(0.0, 0.0, 30.0, 40.0, 2.0);
        check(&p, &i, 100.0, 1e-4);
        // The polygons stand for circles to within 1 % of the area.
        let (p, i) = disc(100.0, 100.0, 50.0);
        check(&p, &i, std::f32::consts::PI * 2500.0, 0.01);
        let (p, i) = ring(100.0, 100.0, 50.0, 4.0);
        check(&p, &i, std::f32::consts::PI * (52.0f32.powi(2) - 48.0f32.powi(2)), 0.01);
    }

    #[test]
    fn one_texture_is_one_run_and_a_change_starts_another() {
        let mut b = Batch::<u8>::new();
        let (p, i) = rectangle(0.0, 0.0, 1.0, 1.0);
        b.push(0, [1.0; 4], &p, &i);
        b.push(0, [1.0; 4], &p, &i);
        b.push(7, [1.0; 4], &p, &i);
        b.push(0, [1.0; 4], &p, &i);
        assert_eq!(
            b.runs,
            vec![
                Run { texture: 0, start: 0, count: 12 },
                Run { texture: 7, start: 12, count: 6 },
                Run { texture: 0, start: 18, count: 6 }
            ]
        );
        // Indices point at the vertices of their own shape.
        assert_eq!(&b.indices[6..12], &[4, 5, 6, 4, 6, 7]);
        assert!(b.fits(MAX_VERTICES - 16, 0) && !b.fits(MAX_VERTICES - 15, 0));
    }
}
