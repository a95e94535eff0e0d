//! A play-test of a kitchen in the studio: the researcher plays human 1
//! with the keys in any condition the tables hold, simulated participants
//! play the other humans, and every step goes into the same log a
//! participant's session keeps (one human's, or several humans'), so the
//! download replays with `adviser replay LOG --scenario FILE`.

use std::sync::Arc;

use kitchen::crowd::{CrowdBot, CrowdOutcome};
use kitchen::{
    Advice, BotKind, Condition, Crowd, CrowdLog, CrowdOptions, CrowdSession, Kitchen, Log, LogEnd, Options, Session,
    StepOutcome,
};
use layout::{Dir, HumanInput};
use serde_json::{Value, json};

/// The most steps one play-test keeps (a participant's session is shorter).
pub const MAX_STEPS: u32 = 5000;

/// The session a play-test runs: one human's, or several humans' with
/// simulated participants for humans 2, 3, ...
enum Played {
    One { session: Session, log: Log },
    Crowd { session: CrowdSession, log: CrowdLog, others: Vec<CrowdBot> },
}

/// A play-test in progress.
pub struct PlayTest {
    played: Played,
    /// The milliseconds of the last step, for the log's end line.
    last_ms: f64,
}

/// The input a key's name stands for: `up`, `down`, `left`, `right`,
/// `wait` (the space bar) or `none` (no key: the automatic withdrawal).
pub fn input_of(key: &str) -> Result<HumanInput, String> {
    Ok(match key {
        "up" => HumanInput::Key(Dir::Up),
        "down" => HumanInput::Key(Dir::Down),
        "left" => HumanInput::Key(Dir::Left),
        "right" => HumanInput::Key(Dir::Right),
        "wait" => HumanInput::Wait,
        "none" => HumanInput::None,
        other => return Err(format!("unknown key `{other}`: up, down, left, right, wait or none")),
    })
}

impl PlayTest {
    /// A play-test of `tables_json` (as `adviser synth` writes it) in
    /// `condition`, with the generator `seed`; the other humans (if any)
    /// are played by `bot` (a `--bot` name).
    pub fn new(tables_json: &str, condition: &str, bot: &str, seed: u64) -> Result<PlayTest, String> {
        let tables = tables::Tables::from_json(tables_json).map_err(|e| format!("the tables cannot be read: {e}"))?;
        let condition: Condition = condition.parse().map_err(|e| format!("{e}"))?;
        let kind: BotKind = bot.parse().map_err(|e| format!("{e}"))?;
        let kitchen =
            Arc::new(Kitchen::with_humans(tables).map_err(|e| format!("the tables have no kitchen to play: {e}"))?);
        let several = kitchen.layout().num_humans() > 1;
        kitchen.supports(condition).map_err(|e| e.to_string())?;
        let id = "studio-play-test";
        let played = if several {
            let crowd = Arc::new(Crowd::new(kitchen).map_err(|e| e.to_string())?);
            let session = CrowdSession::new(Arc::clone(&crowd), condition, seed, CrowdOptions::default())
                .map_err(|e| e.to_string())?;
            let n = crowd.num_humans();
            let ids: Vec<String> =
                (0..n).map(|h| if h == 0 { "researcher".into() } else { format!("bot-{}", h + 1) }).collect();
            let log = CrowdLog::new(&session, seed, id, &ids);
            let others = kitchen::crowd::players(&[kind], n, seed).into_iter().skip(1).collect();
            Played::Crowd { session, log, others }
        } else {
            let session = Session::new(kitchen, condition, seed, Options::default());
            let log = Log::new(&session, seed, "researcher");
            Played::One { session, log }
        };
        Ok(PlayTest { played, last_ms: 0.0 })
    }

    /// The kitchen's map (the layout as the tables hold it): drawn once.
    pub fn board(&self) -> Value {
        let k = match &self.played {
            Played::One { session, .. } => Arc::clone(session.kitchen()),
            Played::Crowd { session, .. } => Arc::clone(session.crowd().kitchen()),
        };
        json!({ "layout": k.layout(), "scenario": k.tables().scenario.id })
    }

    /// What the screen shows now: `{"step", "condition", "robot",
    /// "robot_next", "humans": [pose], "inventories", "robot_inventory",
    /// "burgers", "robot_burgers", "violations", "advice" (human 1's, as
    /// logged), "withdrawing", "delivering", "fading"}`.
    pub fn view(&self) -> Value {
        match &self.played {
            Played::One { session, .. } => {
                let v = session.view();
                json!({
                    "step": v.step, "condition": session.condition().name(), "robot": v.robot,
                    "robot_next": v.robot_next, "humans": [v.human], "inventories": [v.human_inventory],
                    "robot_inventory": v.robot_inventory, "burgers": [v.human_burgers],
                    "robot_burgers": v.robot_burgers, "violations": [v.violations], "advice": v.advice,
                    "arrow": v.arrow, "withdrawing": v.withdrawing, "delivering": v.delivering,
                    "fading": v.fading,
                })
            }
            Played::Crowd { session, .. } => {
                let v = session.view();
                let advice = v.advice.first().cloned().unwrap_or(Advice::None);
                json!({
                    "step": v.step, "condition": session.condition().name(), "robot": v.robot,
                    "robot_next": v.robot_next, "humans": v.humans, "inventories": v.human_inventories,
                    "robot_inventory": v.robot_inventory, "burgers": v.human_burgers,
                    "robot_burgers": v.robot_burgers, "violations": v.violations, "advice": advice,
                    "arrow": Value::Null, "withdrawing": v.withdrawing.first().copied().unwrap_or(false),
                    "delivering": v.delivering, "fading": v.fading,
                })
            }
        }
    }

    /// Human 1 presses `key` (see [`input_of`]) at `time_ms` since the
    /// start; the other humans' bots choose theirs. Whether a step
    /// happened (a key that does nothing now, such as walking into a wall
    /// while reaching, takes no step).
    pub fn press(&mut self, key: &str, time_ms: f64) -> Result<bool, String> {
        let input = input_of(key)?;
        if self.steps() >= MAX_STEPS {
            return Err(format!("a play-test keeps at most {MAX_STEPS} steps"));
        }
        let time = Some(time_ms.max(self.last_ms));
        let stepped = match &mut self.played {
            Played::One { session, log } => match session.step_at(input, time) {
                StepOutcome::Stepped(r) => {
                    log.steps.push(*r);
                    true
                }
                StepOutcome::Ignored => false,
            },
            Played::Crowd { session, log, others } => {
                let now: &CrowdSession = session;
                let advice = now.advice();
                let mut inputs = vec![input];
                for (h, b) in others.iter_mut().enumerate() {
                    inputs.push(b.choose_with(now, advice[h + 1].clone()));
                }
                match session.step_at(&inputs, time) {
                    CrowdOutcome::Stepped(r) => {
                        log.steps.push(*r);
                        true
                    }
                    CrowdOutcome::Ignored => false,
                }
            }
        };
        if stepped {
            self.last_ms = time_ms.max(self.last_ms);
        }
        Ok(stepped)
    }

    /// Steps taken.
    pub fn steps(&self) -> u32 {
        match &self.played {
            Played::One { log, .. } => log.steps.len() as u32,
            Played::Crowd { log, .. } => log.steps.len() as u32,
        }
    }

    /// The session's log so far as JSON lines, with its end line: what a
    /// participant's session stores, for `adviser replay`.
    pub fn log_jsonl(&self) -> String {
        // The end line after the steps so far (the log itself stays open for more).
        let end = LogEnd::new(self.last_ms, self.steps()).to_line();
        let steps = match &self.played {
            Played::One { log, .. } => log.to_jsonl(),
            Played::Crowd { log, .. } => log.to_jsonl(),
        };
        format!("{steps}{end}\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tables_of(file: &str) -> (Arc<Kitchen>, String) {
        let path = format!("{}/../../assets/scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let s = layout::parse_scenario(&std::fs::read_to_string(path).unwrap()).unwrap();
        let t = synthesis::synthesize(&s, &synthesis::Options::default()).unwrap().tables;
        let json = t.to_json();
        (Arc::new(Kitchen::with_humans(t).unwrap()), json)
    }

    /// Keys that walk about and reach into trays now and then.
    fn keys(n: usize) -> Vec<&'static str> {
        let cycle = ["left", "left", "up", "wait", "right", "right", "up", "none", "down", "right", "up", "left"];
        (0..n).map(|i| cycle[(i * 7 + i / 5) % cycle.len()]).collect()
    }

    #[test]
    fn a_one_human_play_test_log_replays_in_every_condition() {
        let (kitchen, json) = tables_of("burger-study.toml");
        for c in Condition::ALL {
            let mut p = PlayTest::new(&json, c.name(), "compliant", 3).unwrap();
            let mut stepped = 0;
            for (i, k) in keys(150).into_iter().enumerate() {
                if p.press(k, i as f64 * 400.0).unwrap() {
                    stepped += 1;
                }
            }
            assert!(stepped > 20, "{c:?}: {stepped} steps");
            let log = Log::from_jsonl(&p.log_jsonl()).unwrap();
            assert_eq!(log.header.condition, c);
            assert_eq!(log.end.as_ref().unwrap().steps, stepped);
            let report = kitchen::replay(&kitchen, &log).unwrap();
            assert_eq!(report.steps, stepped);
            assert_eq!(p.view()["step"], stepped);
        }
    }

    #[test]
    fn a_play_test_with_two_humans_has_a_bot_for_the_second_and_replays() {
        let (kitchen, json) = tables_of("burger-duo.toml");
        let crowd = Arc::new(Crowd::new(kitchen).unwrap());
        let mut p = PlayTest::new(&json, "least-limiting", "compliant", 5).unwrap();
        assert_eq!(p.view()["humans"].as_array().unwrap().len(), 2);
        let start = p.view()["humans"][1].clone();
        for (i, k) in keys(120).into_iter().enumerate() {
            p.press(k, i as f64 * 300.0).unwrap();
        }
        assert_ne!(p.view()["humans"][1], start, "the bot moved human 2");
        let text = p.log_jsonl();
        assert!(CrowdLog::is_crowd_log(&text));
        let log = CrowdLog::from_jsonl(&text).unwrap();
        assert_eq!(log.header.participant_ids, ["researcher", "bot-2"]);
        kitchen::crowd::replay_crowd(&crowd, &log).unwrap();
    }

    #[test]
    fn bad_requests_say_why() {
        let (_, json) = tables_of("burger-study.toml");
        assert!(PlayTest::new("{", "text", "compliant", 1).err().unwrap().contains("cannot be read"));
        assert!(PlayTest::new(&json, "mime", "compliant", 1).err().unwrap().contains("mime"));
        assert!(PlayTest::new(&json, "text", "dancer", 1).err().unwrap().contains("dancer"));
        let mut p = PlayTest::new(&json, "text", "compliant", 1).unwrap();
        assert!(p.press("jump", 0.0).err().unwrap().contains("unknown key"));
        assert_eq!(p.steps(), 0);
    }
}
