//! The advice a kitchen's tables give, previewed. The conditions whose
//! robot follows the synthesized strategy (least-limiting, text, no advice)
//! get one simulated session each, stepped in lockstep with the same inputs
//! (a simulated participant chooses them in the least-limiting session;
//! what is shown does not change the kitchen), so each step shows what
//! every one of them shows at the same state: the red crosses and green
//! arrows, the robot's sentence. In next-move the robot follows the joint
//! plan, so its kitchen goes its own way: it gets a session of its own with
//! the same participant, and each step shows its state and black arrow.
//! A kitchen for several humans is previewed the same way, a simulated
//! participant per human and every human's advice at each step.

use std::sync::Arc;

use kitchen::{Bot, BotKind, Condition, Crowd, CrowdOptions, CrowdSession, Kitchen, Options, Session, StepOutcome};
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
    let kind: BotKind = match bot.parse() {
        Ok(k) => k,
        Err(e) => return fail(format!("{e}")),
    };
    if tables.humans.is_some() {
        return match crowd_preview(tables, kind, seed, steps) {
            Ok(v) => v,
            Err(m) => fail(m),
        };
    }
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

/// [`preview`] of a kitchen with several humans: a simulated participant
/// per human (each told its own part of the split), the conditions'
/// sessions in lockstep as for one human, each step showing every human's
/// advice; next-move (when the tables hold its bounded plan) in a session
/// of its own. The preview's sessions never reset after a violation: with
/// several humans the conditions' violation rules differ (the split's
/// parts, or the joint assumption), and a reset in one would part them.
fn crowd_preview(tables: tables::Tables, kind: BotKind, seed: u64, steps: u32) -> Result<Value, String> {
    let kitchen = Kitchen::with_humans(tables).map_err(|e| format!("the tables have no kitchen to play: {e}"))?;
    let crowd = Arc::new(Crowd::new(Arc::new(kitchen)).map_err(|e| e.to_string())?);
    let mut options = CrowdOptions::default();
    options.base.reset_on_violation = false;
    let together = [Condition::LeastLimiting, Condition::Text, Condition::NoAdvice];
    let mut sessions = Vec::new();
    for c in together {
        sessions.push(CrowdSession::new(Arc::clone(&crowd), c, seed, options).map_err(|e| e.to_string())?);
    }
    let n = crowd.num_humans();
    let mut players = kitchen::crowd::players(&[kind], n, seed);
    // Next-move needs the bounded planner's plan; without it, the reason.
    let mut next = CrowdSession::new(Arc::clone(&crowd), Condition::NextMove, seed, options)
        .map(|s| (s, kitchen::crowd::players(&[kind], n, seed)))
        .map_err(|e| e.to_string());
    let mut out = Vec::new();
    for _ in 0..steps.min(MAX_STEPS) {
        let views: Vec<kitchen::crowd::CrowdView> = sessions.iter().map(CrowdSession::view).collect();
        let first = &views[0];
        if views.iter().any(|v| v.humans != first.humans || v.robot != first.robot || v.step != first.step) {
            return Err(format!("the conditions' sessions parted at step {}; this is a bug", first.step));
        }
        let mut shown = serde_json::Map::new();
        for (c, v) in together.iter().zip(&views) {
            shown.insert(c.name().to_string(), json!({ "advice": v.advice }));
        }
        shown.insert(
            Condition::NextMove.name().to_string(),
            match &next {
                Ok((s, _)) => {
                    let v = s.view();
                    json!({ "advice": v.advice, "humans": v.humans, "robot": v.robot })
                }
                Err(m) => json!({ "message": m }),
            },
        );
        out.push(json!({ "view": first, "shown": shown, "why": crowd_why(&sessions[0]) }));
        let now = &sessions[0];
        let inputs: Vec<_> = players.iter_mut().zip(now.advice()).map(|(b, a)| b.choose_with(now, a)).collect();
        let stepped: Vec<bool> = sessions.iter_mut().map(|s| s.step_quiet(&inputs)).collect();
        if stepped.iter().any(|&x| x != stepped[0]) {
            return Err(format!("the conditions' sessions parted at step {}; this is a bug", first.step));
        }
        if let Ok((s, followers)) = &mut next {
            let own: Vec<_> = followers.iter_mut().zip(s.advice()).map(|(b, a)| b.choose_with(s, a)).collect();
            s.step_quiet(&own);
        }
    }
    Ok(json!({
        "ok": true,
        "humans": n,
        "conditions": ["least-limiting", "text", "no-advice", "next-move"],
        "steps": out,
    }))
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

/// Why the least-limiting session's advice is what it is with several
/// humans: the joint assumption's entry and cubes, the split order, and
/// each human's part (its safety and duty cubes), or `null`.
fn crowd_why(session: &CrowdSession) -> Value {
    let Some(w) = session.assumption() else { return Value::Null };
    let a = w.joint;
    let state = session.crowd().kitchen().tables().robot.states.get(a.robot as usize);
    let show = |cs: &[tables::NamedCube]| cs.iter().map(tables::NamedCube::display).collect::<Vec<_>>();
    json!({
        "robot": state.map(|s| s.name.as_str()),
        "action": state.and_then(|s| s.actions.get(a.action as usize)).map(|x| x.name.as_str()),
        "dfa": a.dfa,
        "forbidden": show(&a.forbidden),
        "encouraged": show(&a.encouraged),
        "order": w.order,
        "humans": w.forbidden.iter().zip(&w.asked).map(|(f, e)| json!({ "forbidden": show(f), "encouraged": show(e) }))
            .collect::<Vec<_>>(),
    })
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
    fn a_kitchen_for_two_humans_shows_each_humans_advice_in_every_condition() {
        let src =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-duo.toml"))
                .unwrap();
        let s = layout::parse_scenario(&src).unwrap();
        let json = synthesis::synthesize(&s, &synthesis::Options::default()).unwrap().tables.to_json();
        let p = preview(&json, "compliant", 3, 150);
        assert_eq!(p["ok"], true, "{p}");
        assert_eq!(p["humans"], 2);
        let steps = p["steps"].as_array().unwrap();
        assert_eq!(steps.len(), 150);
        let advice = |s: &Value, c: &str| s["shown"][c]["advice"].as_array().unwrap().clone();
        let mut crossed = 0;
        for s in steps {
            assert_eq!(s["view"]["humans"].as_array().unwrap().len(), 2);
            let (ll, text) = (advice(s, "least-limiting"), advice(s, "text"));
            assert_eq!(ll.len(), 2);
            assert!(advice(s, "no-advice").iter().all(|a| a["kind"] == "none"));
            for (h, (a, t)) in ll.iter().zip(&text).enumerate() {
                // Text says each human's least-limiting advice in words, at the same step.
                assert_eq!(a["forbidden"], t["forbidden"]);
                if let Some(trays) = a["forbidden"].as_array() {
                    crossed += 1;
                    assert!(t["sentence"].as_str().is_some_and(|x| !x.is_empty()));
                    // Why: this human's part of the split names each tray it must not reach into,
                    // and the joint assumption's cubes are there too.
                    let part = s["why"]["humans"][h]["forbidden"].as_array().expect("a human's part");
                    for tray in trays {
                        let tray = tray.as_str().unwrap();
                        assert!(part.iter().any(|c| c.as_str().unwrap().contains(tray)), "{tray} in {part:?}");
                    }
                    assert!(!s["why"]["forbidden"].as_array().unwrap().is_empty());
                }
            }
        }
        assert!(crossed > 0, "some human sees red crosses");
        let nm = &steps[0]["shown"]["next-move"];
        assert!(nm["advice"].is_array() || nm["message"].is_string(), "{nm}");
    }

    #[test]
    fn bad_requests_say_why() {
        assert_eq!(preview("{", "compliant", 1, 5)["ok"], false);
        let p = preview(&study_tables(), "dancer", 1, 5);
        assert!(p["message"].as_str().unwrap().contains("unknown bot"), "{p}");
    }
}
