//! The advice a kitchen's tables give, previewed. The conditions whose
//! robot follows the synthesized strategy (least-limiting, text, no advice)
//! get one simulated session each, stepped in lockstep with the same inputs
//! (a simulated participant chooses them in the least-limiting session;
//! what is shown does not change the kitchen), so each step shows what
//! every one of them shows at the same state: the red crosses and green
//! arrows, the robot's sentence. In next-move the robot follows the joint
//! plan, so its kitchen goes its own way: it gets a session of its own with
//! the same participant, and each step shows its state and black arrow.

use std::sync::Arc;

use kitchen::{Bot, BotKind, Condition, Kitchen, Options, Session, StepOutcome};
use serde_json::{Value, json};

/// The most steps one preview takes.
pub const MAX_STEPS: u32 = 400;

/// Preview the tables' advice (the tables' JSON as `adviser synth`
/// writes it) over `steps` steps of the simulated participant `bot` (a
/// `--bot` name) with `seed`: `{"ok": true, "conditions": [...], "steps":
/// [{"view": the least-limiting session's view, "shown": {condition:
/// {"advice", "arrow"}, "next-move": {"advice", "arrow", "human",
/// "robot"}}}]}`, or `{"ok": false, "message"}`.
pub fn preview(tables_json: &str, bot: &str, seed: u64, steps: u32) -> Value {
    let fail = |m: String| json!({ "ok": false, "message": m });
    let tables = match tables::Tables::from_json(tables_json) {
        Ok(t) => t,
        Err(e) => return fail(format!("the tables cannot be read: {e}")),
    };
    if tables.humans.is_some() {
        return fail(
            "the preview plays kitchens for one human; a kitchen for several humans is not previewed yet".into(),
        );
    }
    let kind: BotKind = match bot.parse() {
        Ok(k) => k,
        Err(e) => return fail(format!("{e}")),
    };
    let kitchen = match Kitchen::new(tables) {
        Ok(k) => Arc::new(k),
        Err(e) => return fail(format!("the tables have no kitchen to play: {e}")),
    };
    let together = [Condition::LeastLimiting, Condition::Text, Condition::NoAdvice];
    let mut sessions: Vec<Session> =
        together.iter().map(|&c| Session::new(Arc::clone(&kitchen), c, seed, Options::default())).collect();
    let mut next = Session::new(Arc::clone(&kitchen), Condition::NextMove, seed, Options::default());
    let (mut participant, mut follower) = (Bot::new(kind, seed), Bot::new(kind, seed));
    let mut out = Vec::new();
    for _ in 0..steps.min(MAX_STEPS) {
        let views: Vec<kitchen::View> = sessions.iter().map(Session::view).collect();
        let first = &views[0];
        if views.iter().any(|v| v.human != first.human || v.robot != first.robot || v.step != first.step) {
            return fail(format!("the conditions' sessions parted at step {}; this is a bug", first.step));
        }
        let mut shown = serde_json::Map::new();
        for (c, v) in together.iter().zip(&views) {
            shown.insert(c.name().to_string(), json!({ "advice": v.advice, "arrow": v.arrow }));
        }
        let nv = next.view();
        shown.insert(
            Condition::NextMove.name().to_string(),
            json!({ "advice": nv.advice, "arrow": nv.arrow, "human": nv.human, "robot": nv.robot }),
        );
        out.push(json!({ "view": first, "shown": shown, "why": why(&sessions[0]) }));
        let input = participant.choose(&sessions[0]);
        let stepped: Vec<bool> =
            sessions.iter_mut().map(|s| matches!(s.step(input), StepOutcome::Stepped(_))).collect();
        if stepped.iter().any(|&s| s != stepped[0]) {
            return fail(format!("the conditions' sessions parted at step {}; this is a bug", first.step));
        }
        let own = follower.choose(&next);
        next.step(own);
    }
    json!({
        "ok": true,
        "conditions": ["least-limiting", "text", "no-advice", "next-move"],
        "steps": out,
    })
}

/// Why the least-limiting session's advice is what it is: the
/// assumption's entry at its state (robot state, action, DFA state) and
/// its cubes as formulas, or `null` where the robot assumes nothing.
fn why(session: &Session) -> Value {
    match session.assumption() {
        None => Value::Null,
        Some(a) => {
            let state = session.kitchen().tables().robot.states.get(a.robot as usize);
            json!({
            "robot": state.map(|s| s.name.as_str()),
            "action": state.and_then(|s| s.actions.get(a.action as usize)).map(|x| x.name.as_str()),
            "dfa": a.dfa,
            "forbidden": a.forbidden.iter().map(tables::NamedCube::display).collect::<Vec<_>>(),
            "encouraged": a.encouraged.iter().map(tables::NamedCube::display).collect::<Vec<_>>(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study_tables() -> String {
        let src =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml"))
                .unwrap();
        let s = layout::parse_scenario(&src).unwrap();
        synthesis::synthesize(&s, &synthesis::Options::default()).unwrap().tables.to_json()
    }

    #[test]
    fn every_condition_shows_its_own_advice_at_the_same_states() {
        let p = preview(&study_tables(), "compliant", 7, 120);
        assert_eq!(p["ok"], true, "{p}");
        let steps = p["steps"].as_array().unwrap();
        assert_eq!(steps.len(), 120);
        let advice = |s: &Value, c: &str| s["shown"][c]["advice"].clone();
        // No advice shows nothing; least-limiting shows crosses somewhere, and text the same in words.
        assert!(steps.iter().all(|s| advice(s, "no-advice")["kind"] == "none"));
        let mut n = 0;
        for s in steps.iter().filter(|s| advice(s, "least-limiting")["forbidden"].is_array()) {
            n += 1;
            assert_eq!(advice(s, "least-limiting")["kind"], "least-limiting");
            assert_eq!(
                advice(s, "least-limiting")["forbidden"],
                advice(s, "text")["forbidden"],
                "text shows the least-limiting advice in words, at the same step"
            );
            assert!(advice(s, "text")["sentence"].as_str().is_some_and(|t| !t.is_empty()));
            // Why: the assumption's safety cubes, each naming a forbidden tray's proposition.
            let why = s["why"]["forbidden"].as_array().expect("a step with crosses has its cubes");
            for tray in advice(s, "least-limiting")["forbidden"].as_array().unwrap() {
                let tray = tray.as_str().unwrap();
                assert!(why.iter().any(|c| c.as_str().unwrap().contains(tray)), "{tray} in {why:?}");
            }
        }
        assert!(n > 0, "some step shows red crosses");
        assert!(steps.iter().any(|s| !s["shown"]["next-move"]["arrow"].is_null()), "next-move shows arrows");
    }

    #[test]
    fn bad_requests_say_why() {
        assert_eq!(preview("{", "compliant", 1, 5)["ok"], false);
        let p = preview(&study_tables(), "dancer", 1, 5);
        assert!(p["message"].as_str().unwrap().contains("unknown bot"), "{p}");
    }
}
