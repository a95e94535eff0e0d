//! The game's pictograms as shapes (no graphics here): the ingredients, the
//! person, the red cross, the arrows and the wait symbol, in units of one
//! cell around the picture's centre (y grows downwards, as on screen). The
//! game draws them with its `gfx` layer; the study server draws the same shapes
//! as SVG for the comprehension check, so a participant is asked about the
//! very pictures the robot's bubble shows.
//!
//! ```
//! use kitchen::glyphs::{self, Shape};
//! let cross = glyphs::cross();
//! assert_eq!(cross.len(), 2);
//! assert!(matches!(cross[0], Shape::Line { colour, .. } if colour == glyphs::RED));
//! ```

use std::fmt::Write as _;

/// A colour, red, green, blue and alpha from 0 to 1.
pub type Colour = [f32; 4];

/// The game's ink (text, the next-move arrow, the person).
pub const INK: Colour = [0.12, 0.12, 0.14, 1.0];
/// The red of the cross.
pub const RED: Colour = [0.85, 0.1, 0.1, 1.0];
/// The green of the help arrow.
pub const GREEN: Colour = [0.1, 0.62, 0.2, 1.0];

/// One filled or stroked shape; points are `[x, y]` in cells from the centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A filled disc.
    Disc {
        /// Its centre.
        at: [f32; 2],
        /// Its radius.
        r: f32,
        /// Its colour.
        colour: Colour,
    },
    /// A circle's outline, `thickness` wide around radius `r`.
    Ring {
        /// Its centre.
        at: [f32; 2],
        /// Its radius.
        r: f32,
        /// The outline's width.
        thickness: f32,
        /// Its colour.
        colour: Colour,
    },
    /// A filled rectangle from its top-left corner.
    Rect {
        /// The top-left corner.
        at: [f32; 2],
        /// Width and height.
        size: [f32; 2],
        /// Its colour.
        colour: Colour,
    },
    /// A straight line, `thickness` wide, with square ends at its points.
    Line {
        /// One end.
        from: [f32; 2],
        /// The other end.
        to: [f32; 2],
        /// Its width.
        thickness: f32,
        /// Its colour.
        colour: Colour,
    },
    /// A filled triangle.
    Triangle {
        /// Its corners.
        corners: [[f32; 2]; 3],
        /// Its colour.
        colour: Colour,
    },
}

/// An ingredient's colour (a name the game does not know gets one from its letters).
pub fn ingredient_colour(name: &str) -> Colour {
    match name {
        "patty" => [0.45, 0.25, 0.12, 1.0],
        "buns" => [0.93, 0.72, 0.38, 1.0],
        "tomato" => [0.9, 0.2, 0.15, 1.0],
        "ketchup" => [0.65, 0.02, 0.05, 1.0],
        "lettuce" => [0.35, 0.75, 0.25, 1.0],
        other => {
            let h = other.bytes().fold(7u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
            [0.3 + (h % 7) as f32 * 0.1, 0.3 + (h / 7 % 7) as f32 * 0.1, 0.3 + (h / 49 % 7) as f32 * 0.1, 1.0]
        }
    }
}

/// An ingredient's picture.
pub fn ingredient(name: &str) -> Vec<Shape> {
    let colour = ingredient_colour(name);
    let rect = |x: f32, y: f32, w: f32, h: f32, colour| Shape::Rect { at: [x, y], size: [w, h], colour };
    match name {
        "buns" => vec![
            rect(-0.42, -0.05, 0.84, 0.28, colour),
            Shape::Disc { at: [0.0, -0.05], r: 0.42, colour },
            rect(-0.45, -0.02, 0.9, 0.06, [0.8, 0.55, 0.25, 1.0]),
        ],
        "patty" => vec![rect(-0.42, -0.16, 0.84, 0.32, colour)],
        "lettuce" => (0..4).map(|i| Shape::Disc { at: [-0.3 + i as f32 * 0.2, 0.0], r: 0.18, colour }).collect(),
        "ketchup" => vec![
            rect(-0.16, -0.2, 0.32, 0.56, colour),
            Shape::Triangle { corners: [[-0.16, -0.2], [0.16, -0.2], [0.0, -0.45]], colour },
        ],
        _ => vec![Shape::Disc { at: [0.0, 0.0], r: 0.36, colour }],
    }
}

/// A person (the participant in a legend), in `colour`.
pub fn person(colour: Colour) -> Vec<Shape> {
    vec![
        Shape::Disc { at: [0.0, -0.22], r: 0.18, colour },
        Shape::Triangle { corners: [[-0.28, 0.4], [0.28, 0.4], [0.0, -0.05]], colour },
    ]
}

/// The red cross: do not reach into this tray now.
pub fn cross() -> Vec<Shape> {
    let line = |from, to| Shape::Line { from, to, thickness: 0.14, colour: RED };
    vec![line([-0.4, -0.4], [0.4, 0.4]), line([-0.4, 0.4], [0.4, -0.4])]
}

/// An arrow along `dir` (a unit vector, y downwards) in `colour`: green asks
/// for help, ink shows the next move.
pub fn arrow(dir: [f32; 2], colour: Colour) -> Vec<Shape> {
    let at = |k: f32, side: f32| [dir[0] * k - dir[1] * side, dir[1] * k + dir[0] * side];
    vec![
        Shape::Line { from: at(-0.45, 0.0), to: at(0.25, 0.0), thickness: 0.14, colour },
        Shape::Triangle { corners: [at(0.45, 0.0), at(0.1, 0.25), at(0.1, -0.25)], colour },
    ]
}

/// The wait symbol (a pause sign in a ring).
pub fn wait() -> Vec<Shape> {
    vec![
        Shape::Ring { at: [0.0, 0.0], r: 0.38, thickness: 0.1, colour: INK },
        Shape::Rect { at: [-0.14, -0.18], size: [0.09, 0.36], colour: INK },
        Shape::Rect { at: [0.05, -0.18], size: [0.09, 0.36], colour: INK },
    ]
}

/// An ingredient's picture as a whole SVG element, `px` pixels square.
pub fn ingredient_svg(name: &str, px: u32) -> String {
    let mut out = format!("<svg viewBox=\"-0.5 -0.5 1 1\" width=\"{px}\" height=\"{px}\" role=\"img\" aria-label=\"");
    for c in name.chars().filter(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ' ') {
        out.push(c);
    }
    out.push_str("\">");
    for s in ingredient(name) {
        svg_shape(&mut out, &s, 0.0);
    }
    out.push_str("</svg>");
    out
}

/// A number for SVG: at most three decimals, no trailing zeros.
pub fn svg_number(x: f32) -> String {
    let s = format!("{:.3}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn rgb(c: Colour) -> String {
    let b = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", b(c[0]), b(c[1]), b(c[2]))
}

/// One shape as SVG, in cell units, shifted `dx` cells to the right (the
/// study server's comprehension check and the studio draw the game's
/// pictures so).
pub fn svg_shape(out: &mut String, s: &Shape, dx: f32) {
    let p = |q: [f32; 2]| (svg_number(q[0] + dx), svg_number(q[1]));
    let _ = match *s {
        Shape::Disc { at, r, colour } => {
            let (x, y) = p(at);
            write!(out, "<circle cx=\"{x}\" cy=\"{y}\" r=\"{}\" fill=\"{}\"/>", svg_number(r), rgb(colour))
        }
        Shape::Ring { at, r, thickness, colour } => {
            let (x, y) = p(at);
            write!(
                out,
                "<circle cx=\"{x}\" cy=\"{y}\" r=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"/>",
                svg_number(r),
                rgb(colour),
                svg_number(thickness)
            )
        }
        Shape::Rect { at, size, colour } => {
            let (x, y) = p(at);
            write!(
                out,
                "<rect x=\"{x}\" y=\"{y}\" width=\"{}\" height=\"{}\" fill=\"{}\"/>",
                svg_number(size[0]),
                svg_number(size[1]),
                rgb(colour)
            )
        }
        Shape::Line { from, to, thickness, colour } => {
            let ((x1, y1), (x2, y2)) = (p(from), p(to));
            write!(
                out,
                "<line x1=\"{x1}\" y1=\"{y1}\" x2=\"{x2}\" y2=\"{y2}\" stroke=\"{}\" stroke-width=\"{}\"/>",
                rgb(colour),
                svg_number(thickness)
            )
        }
        Shape::Triangle { corners, colour } => {
            let pts: Vec<String> = corners.iter().map(|&c| p(c)).map(|(x, y)| format!("{x},{y}")).collect();
            write!(out, "<polygon points=\"{}\" fill=\"{}\"/>", pts.join(" "), rgb(colour))
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arrow's tip lies ahead of its centre along `dir`, for each direction.
    #[test]
    fn an_arrow_points_where_it_is_told() {
        for dir in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
            let shapes = arrow(dir, INK);
            let Shape::Triangle { corners, .. } = shapes[1] else { panic!("a head") };
            assert!((corners[0][0] - dir[0] * 0.45).abs() < 1e-6 && (corners[0][1] - dir[1] * 0.45).abs() < 1e-6);
        }
    }

    #[test]
    fn svg_numbers_are_short_and_an_ingredient_is_a_whole_svg() {
        let n = svg_number;
        assert_eq!([n(0.5), n(-0.25), n(1.0), n(-0.0001), n(0.123456)], ["0.5", "-0.25", "1", "0", "0.123"]);
        let svg = ingredient_svg("tomato\"<x>", 28);
        assert!(svg.starts_with("<svg viewBox=\"-0.5 -0.5 1 1\" width=\"28\""), "{svg}");
        assert!(svg.contains("aria-label=\"tomatox\""), "nothing but letters in the label: {svg}");
        assert!(svg.contains("<circle cx=\"0\" cy=\"0\" r=\"0.36\"") && svg.ends_with("</svg>"), "{svg}");
    }

    #[test]
    fn every_ingredient_has_a_picture_in_its_colour() {
        for name in ["patty", "buns", "tomato", "ketchup", "lettuce", "cheese"] {
            let shapes = ingredient(name);
            assert!(!shapes.is_empty(), "{name}");
            assert!(shapes.iter().any(|s| matches!(s, Shape::Rect { colour, .. } | Shape::Disc { colour, .. } if *colour == ingredient_colour(name))), "{name}");
        }
    }
}
