//! The `light` and `sound` conditions on the page: which trays are lit and
//! how, the robot's lamp's colour (`render` draws them from the view), and
//! the earcon cue handed to the page's audio module (`sound.js`) whenever
//! it changes. The colours, rhythm and notes are `kitchen::signals`'.

use crate::gfx::*;
use kitchen::signals::{self, Lamp};
use kitchen::{Advice, Condition};
use layout::Layout;

pub(crate) fn colour(c: kitchen::glyphs::Colour) -> Color {
    Color::new(c[0], c[1], c[2], c[3])
}

/// How a tray is lit.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Lit {
    /// Steady: do not reach in now.
    Forbidden,
    /// Pulsing: come and help here.
    Help,
}

/// The trays lit by `advice` (a `light` condition's), with how.
pub(crate) fn lit_trays(layout: &Layout, advice: &Advice) -> Vec<(usize, Lit)> {
    let Advice::Light { forbidden, encouraged } = advice else { return Vec::new() };
    let mut out = Vec::new();
    for (i, t) in layout.trays.iter().enumerate() {
        if encouraged.contains(&t.ingredient) {
            out.push((i, Lit::Help));
        } else if forbidden.contains(&t.ingredient) {
            out.push((i, Lit::Forbidden));
        }
    }
    out
}

/// A lit tray's colour and how strongly its inner ring shines at `t_s`.
pub(crate) fn tray_light(lit: Lit, t_s: f64) -> (Color, f32) {
    match lit {
        Lit::Forbidden => (colour(signals::FORBIDDEN_LIGHT), 1.0),
        Lit::Help => (colour(signals::HELP_LIGHT), signals::pulse(t_s)),
    }
}

/// The robot's lamp's colour at `t_s`: its state's, a pulsing lamp fading
/// towards white and back.
pub(crate) fn lamp_colour(advice: &Advice, t_s: f64) -> Color {
    let lamp = Lamp::of(advice);
    let on = colour(lamp.colour());
    let k = if lamp.pulses() { signals::pulse(t_s) } else { 1.0 };
    Color::new(1.0 - k * (1.0 - on.r), 1.0 - k * (1.0 - on.g), 1.0 - k * (1.0 - on.b), 1.0)
}

/// The lamp's state's name, for the test hook.
pub(crate) fn lamp_name(advice: &Advice) -> &'static str {
    Lamp::of(advice).name()
}

/// The sound cue of a `sound` condition's advice at `step`, as the page's
/// audio module reads it: the warned and the called trays with their pan
/// (`on`: the game is being played, not paused or over).
pub(crate) fn cue(layout: &Layout, step: u32, advice: &Advice, on: bool) -> String {
    let trays = |names: &[String]| -> Vec<serde_json::Value> {
        layout
            .trays
            .iter()
            .filter(|t| names.contains(&t.ingredient))
            .map(|t| serde_json::json!({ "tray": t.ingredient, "pan": signals::tray_pan(t.pos.x, layout.width) }))
            .collect()
    };
    let (warn, call) = match advice {
        Advice::Sound { warn, call } => (trays(warn), trays(call)),
        _ => (Vec::new(), Vec::new()),
    };
    serde_json::json!({ "on": on, "step": step, "warn": warn, "call": call }).to_string()
}

/// Whether the condition is heard (the game then hands its cues to the page).
pub(crate) fn heard(condition: Option<Condition>) -> bool {
    condition == Some(Condition::Sound)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> Layout {
        let src = include_str!("../../../assets/scenarios/burger-study.toml");
        let layout::RobotModel::Grid(g) = layout::parse_scenario(src).unwrap().robot else { panic!("a kitchen") };
        g.layout
    }

    #[test]
    fn help_outshines_forbidden_and_other_advice_lights_nothing() {
        let l = layout();
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let a = Advice::Light { forbidden: s(&["patty", "ketchup"]), encouraged: s(&["ketchup"]) };
        let lit = lit_trays(&l, &a);
        let name = |i: usize| l.trays[i].ingredient.as_str();
        assert!(lit.iter().any(|&(i, w)| name(i) == "ketchup" && w == Lit::Help));
        assert!(lit.iter().any(|&(i, w)| name(i) == "patty" && w == Lit::Forbidden));
        assert_eq!(lit.len(), 2);
        let ll = Advice::LeastLimiting { forbidden: s(&["patty"]), encouraged: Vec::new() };
        assert!(lit_trays(&l, &ll).is_empty());
    }

    #[test]
    fn sound_js_plays_the_notes_of_kitchen_signals() {
        let js = include_str!("../../../web/sound.js");
        let constant = |name: &str| -> String {
            let at = js.find(&format!("const {name} = ")).unwrap_or_else(|| panic!("sound.js has no {name}"));
            let rest = &js[at + name.len() + 9..];
            rest[..rest.find(';').unwrap()].to_string()
        };
        assert_eq!(constant("WARN_HZ"), format!("{}", signals::WARN_HZ));
        assert_eq!(constant("WARN_MS"), format!("{}", signals::WARN_MS));
        assert_eq!(constant("CALL_HZ"), format!("[{}, {}]", signals::CALL_HZ[0], signals::CALL_HZ[1]));
        assert_eq!(constant("CALL_NOTE_MS"), format!("{}", signals::CALL_NOTE_MS));
        assert_eq!(constant("CALL_REPEAT_MS"), format!("{}", signals::CALL_REPEAT_MS));
        assert_eq!(constant("CHECK_TONE"), format!("[{}, {}]", signals::CHECK_TONE.0, signals::CHECK_TONE.1));
        assert_eq!(constant("CHECK_GAP_MS"), format!("{}", signals::CHECK_GAP_MS));
    }

    #[test]
    fn the_cue_names_each_tray_with_its_pan() {
        let l = layout();
        let a = Advice::Sound { warn: vec!["patty".into()], call: vec![] };
        let v: serde_json::Value = serde_json::from_str(&cue(&l, 7, &a, true)).unwrap();
        assert_eq!(v["step"], 7);
        assert_eq!(v["warn"][0]["tray"], "patty");
        let x = l.trays.iter().find(|t| t.ingredient == "patty").unwrap().pos.x;
        assert_eq!(v["warn"][0]["pan"].as_f64().unwrap() as f32, signals::tray_pan(x, l.width));
        assert!(v["call"].as_array().unwrap().is_empty());
        let quiet: serde_json::Value = serde_json::from_str(&cue(&l, 8, &Advice::None, false)).unwrap();
        assert_eq!((quiet["on"].as_bool(), quiet["warn"].as_array().map(Vec::len)), (Some(false), Some(0)));
    }
}
