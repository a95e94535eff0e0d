//! How the `light` and `sound` conditions signal their advice (no graphics
//! or audio here): the colours of the lit trays and of the robot's lamp,
//! the rhythm that tells the two signals apart without colour, the earcons'
//! notes, and the stereo pan of a tray. The game draws and plays from these;
//! the comprehension check and the tests read the same values.
//!
//! The two tray colours are Okabe and Ito's vermilion and blue, a pair meant
//! to stay apart for colour-blind viewers; [`cvd_distance`] checks it against
//! simulated protanopia and deuteranopia (Viénot, Brettel and Mollon 1999).
//! Each signal has a second cue besides its colour: a forbidden tray glows
//! steadily, the tray to help at pulses.
//!
//! ```
//! use kitchen::signals::{self, Deficiency, Lamp};
//! for d in [Deficiency::Protanopia, Deficiency::Deuteranopia] {
//!     assert!(signals::cvd_distance(signals::FORBIDDEN_LIGHT, signals::HELP_LIGHT, d) > signals::DISTINCT);
//! }
//! assert_eq!(Lamp::of(&kitchen::Advice::None), Lamp::Calm);
//! assert_eq!(signals::tray_pan(0, 7), -1.0);
//! ```

use layout::{HumanId, Layout, Pose};

use crate::advice::Advice;
use crate::glyphs::Colour;

/// The glow of a tray the human must not reach into now (vermilion, steady).
pub const FORBIDDEN_LIGHT: Colour = [0.835, 0.369, 0.0, 1.0];
/// The glow of a tray the robot asks help at (blue, pulsing).
pub const HELP_LIGHT: Colour = [0.0, 0.447, 0.698, 1.0];
/// The robot's lamp when it asks nothing of the human (soft white).
pub const CALM_LIGHT: Colour = [0.93, 0.93, 0.86, 1.0];
/// Pulses per second of the help light (the forbidden light never pulses).
pub const PULSE_HZ: f32 = 1.5;

/// Frequency of the warning tone, in hertz (a low, buzzy note).
pub const WARN_HZ: f32 = 220.0;
/// Length of the warning tone, in milliseconds.
pub const WARN_MS: u32 = 160;
/// The help call's two notes, rising, in hertz.
pub const CALL_HZ: [f32; 2] = [660.0, 880.0];
/// Length of each of the call's notes, in milliseconds.
pub const CALL_NOTE_MS: u32 = 120;
/// While help is still asked for, the call repeats this often, in milliseconds.
pub const CALL_REPEAT_MS: u32 = 2400;
/// The sound check's tone, in hertz, and each tone's length in
/// milliseconds (the check plays one to three of them).
pub const CHECK_TONE: (f32, u32) = (440.0, 250);
/// The silence between the sound check's tones, in milliseconds.
pub const CHECK_GAP_MS: u32 = 350;

/// The smallest CIELAB distance at which two signal colours count as
/// distinct for [`cvd_distance`] (about ten times a just-noticeable step).
pub const DISTINCT: f32 = 20.0;

/// What the robot's lamp shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lamp {
    /// It assumes nothing of the human now: soft white.
    Calm,
    /// Some tray is forbidden now: steady vermilion.
    Busy,
    /// It asks for help: pulsing blue (before any forbidden tray).
    AsksHelp,
}

impl Lamp {
    /// The lamp for the coming step's advice (of any condition; the game
    /// lights it only in `light`).
    pub fn of(advice: &Advice) -> Lamp {
        match advice {
            Advice::LeastLimiting { forbidden, encouraged }
            | Advice::Text { forbidden, encouraged, .. }
            | Advice::Light { forbidden, encouraged }
            | Advice::Sound { warn: forbidden, call: encouraged } => {
                if !encouraged.is_empty() {
                    Lamp::AsksHelp
                } else if !forbidden.is_empty() {
                    Lamp::Busy
                } else {
                    Lamp::Calm
                }
            }
            Advice::None | Advice::NextMove { .. } => Lamp::Calm,
        }
    }

    /// Its colour.
    pub fn colour(self) -> Colour {
        match self {
            Lamp::Calm => CALM_LIGHT,
            Lamp::Busy => FORBIDDEN_LIGHT,
            Lamp::AsksHelp => HELP_LIGHT,
        }
    }

    /// Whether it pulses (at [`PULSE_HZ`]) rather than glows steadily.
    pub fn pulses(self) -> bool {
        self == Lamp::AsksHelp
    }

    /// Its name, for the page's test hook.
    pub fn name(self) -> &'static str {
        match self {
            Lamp::Calm => "calm",
            Lamp::Busy => "busy",
            Lamp::AsksHelp => "asks-help",
        }
    }
}

/// What `sound` plays for least-limiting advice (`forbidden` and
/// `encouraged` trays, by ingredient) to human `i` standing at `pose`: a
/// warning for each forbidden tray its next key could reach into, a call
/// for each encouraged one.
pub fn sound_of(layout: &Layout, i: HumanId, pose: Pose, forbidden: Vec<String>, encouraged: Vec<String>) -> Advice {
    let near = layout.trays_one_key_away_of(i, pose);
    let near = |name: &String| near.iter().any(|t| layout.trays[t.0 as usize].ingredient == *name);
    Advice::Sound { warn: forbidden.into_iter().filter(near).collect(), call: encouraged }
}

/// How strongly a pulsing light shines `t_s` seconds into the session,
/// from 0.35 to 1 (a steady light is always 1).
pub fn pulse(t_s: f64) -> f32 {
    let phase = (t_s * PULSE_HZ as f64).fract() as f32;
    0.675 + 0.325 * (phase * std::f32::consts::TAU).cos()
}

/// The stereo pan of a tray in column `x` of a kitchen `width` cells wide:
/// -1 at the left wall, 1 at the right.
pub fn tray_pan(x: u8, width: u8) -> f32 {
    if width <= 1 {
        return 0.0;
    }
    (2.0 * x as f32 / (width - 1) as f32 - 1.0).clamp(-1.0, 1.0)
}

/// A colour vision deficiency to simulate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Deficiency {
    /// No deficiency (the colours as they are).
    None,
    /// No long-wavelength cones.
    Protanopia,
    /// No medium-wavelength cones.
    Deuteranopia,
}

fn to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// `c` (sRGB) as a viewer with `d` sees it, in linear RGB (Viénot, Brettel
/// and Mollon's one-plane projection).
pub fn simulate(c: Colour, d: Deficiency) -> [f32; 3] {
    let [r, g, b] = [to_linear(c[0]), to_linear(c[1]), to_linear(c[2])];
    let m: [[f32; 3]; 3] = match d {
        Deficiency::None => return [r, g, b],
        Deficiency::Protanopia => [[0.11238, 0.88762, 0.0], [0.11238, 0.88762, 0.0], [0.00401, -0.00401, 1.0]],
        Deficiency::Deuteranopia => [[0.29275, 0.70725, 0.0], [0.29275, 0.70725, 0.0], [-0.02234, 0.02234, 1.0]],
    };
    let row = |i: usize| (m[i][0] * r + m[i][1] * g + m[i][2] * b).clamp(0.0, 1.0);
    [row(0), row(1), row(2)]
}

/// Linear RGB to CIELAB (D65).
fn lab(rgb: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = rgb;
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f32| if t > 0.008856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// How far apart `a` and `b` look to a viewer with `d`: the CIELAB
/// distance (ΔE 1976) of the simulated colours.
pub fn cvd_distance(a: Colour, b: Colour, d: Deficiency) -> f32 {
    let (p, q) = (lab(simulate(a, d)), lab(simulate(b, d)));
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glyphs;

    const ALL: [Deficiency; 3] = [Deficiency::None, Deficiency::Protanopia, Deficiency::Deuteranopia];

    #[test]
    fn the_light_pair_stays_apart_for_protanopes_and_deuteranopes() {
        for d in ALL {
            let dist = cvd_distance(FORBIDDEN_LIGHT, HELP_LIGHT, d);
            assert!(dist > DISTINCT, "{d:?}: {dist}");
            // Each against the lamp's calm white, too.
            assert!(cvd_distance(FORBIDDEN_LIGHT, CALM_LIGHT, d) > DISTINCT, "{d:?}");
            assert!(cvd_distance(HELP_LIGHT, CALM_LIGHT, d) > DISTINCT, "{d:?}");
        }
    }

    #[test]
    fn the_check_would_catch_a_red_green_pair() {
        // The pictograms' cross red and help green are far apart to a
        // trichromat and too close to a deuteranope (they are told apart by
        // shape); a brown-red and an olive are close for both deficiencies.
        assert!(cvd_distance(glyphs::RED, glyphs::GREEN, Deficiency::None) > 3.0 * DISTINCT);
        assert!(cvd_distance(glyphs::RED, glyphs::GREEN, Deficiency::Deuteranopia) < DISTINCT);
        let (red, olive) = ([0.7, 0.4, 0.2, 1.0], [0.45, 0.5, 0.2, 1.0]);
        assert!(cvd_distance(red, olive, Deficiency::None) > DISTINCT);
        assert!(cvd_distance(red, olive, Deficiency::Deuteranopia) < DISTINCT / 2.0);
        assert!(cvd_distance(red, olive, Deficiency::Protanopia) < DISTINCT / 2.0);
    }

    #[test]
    fn simulation_keeps_greys_and_lab_is_anchored() {
        for v in [0.0, 0.2, 0.5, 1.0] {
            for d in ALL {
                let s = simulate([v, v, v, 1.0], d);
                let l = to_linear(v);
                assert!(s.iter().all(|c| (c - l).abs() < 1e-3), "{v} {d:?} {s:?}");
            }
        }
        let white = lab([1.0, 1.0, 1.0]);
        assert!((white[0] - 100.0).abs() < 0.1 && white[1].abs() < 0.5 && white[2].abs() < 0.5, "{white:?}");
        assert!(lab([0.0, 0.0, 0.0])[0].abs() < 1e-3);
    }

    #[test]
    fn the_lamp_follows_the_advice_help_first() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let light = |f: &[&str], e: &[&str]| Advice::Light { forbidden: s(f), encouraged: s(e) };
        assert_eq!(Lamp::of(&light(&[], &[])), Lamp::Calm);
        assert_eq!(Lamp::of(&light(&["patty"], &[])), Lamp::Busy);
        assert_eq!(Lamp::of(&light(&["patty"], &["ketchup"])), Lamp::AsksHelp);
        assert_eq!(Lamp::of(&Advice::Sound { warn: vec![], call: s(&["ketchup"]) }), Lamp::AsksHelp);
        assert!(Lamp::AsksHelp.pulses() && !Lamp::Busy.pulses() && !Lamp::Calm.pulses());
    }

    #[test]
    fn pulse_and_pan_stay_in_range() {
        for i in 0..200 {
            let p = pulse(i as f64 * 0.037);
            assert!((0.35..=1.0).contains(&p), "{p}");
        }
        assert_eq!(pulse(0.0), 1.0);
        assert!((pulse(0.5 / PULSE_HZ as f64) - 0.35).abs() < 1e-4);
        assert_eq!(tray_pan(0, 7), -1.0);
        assert_eq!(tray_pan(6, 7), 1.0);
        assert_eq!(tray_pan(3, 7), 0.0);
        assert_eq!(tray_pan(0, 1), 0.0);
    }
}
