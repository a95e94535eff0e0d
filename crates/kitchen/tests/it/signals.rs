//! The `light` and `sound` conditions: the least-limiting advice in other
//! modalities. Against a least-limiting session fed the same keys they step
//! alike and judge alike; light lists the same trays; sound warns of
//! exactly the forbidden trays one key away (found here by trying each key)
//! and calls where help is asked; their logs replay and a changed signal is
//! caught.

use std::sync::Arc;

use kitchen::{
    Advice, Bot, BotKind, Condition, Kitchen, Log, LogError, Options, Session, StepOutcome, replay, simulate,
};
use layout::{Dir, HumanInput, Layout};

use crate::{sandwich, slippery, study};

/// The forbidden trays the human could reach into with one key, by trying each key.
fn one_key_away(k: &Kitchen, s: &Session, forbidden: &[String]) -> Vec<String> {
    let layout = k.layout();
    let mut out: Vec<String> = Dir::ALL
        .into_iter()
        .filter_map(|d| layout.human_step(s.state().human, HumanInput::Key(d)))
        .filter_map(|(p, _)| Layout::reach_tray(p.reach))
        .map(|t| layout.trays[t.0 as usize].ingredient.clone())
        .filter(|i| forbidden.contains(i))
        .collect();
    out.sort_by_key(|i| layout.trays.iter().position(|t| &t.ingredient == i));
    out.dedup();
    out
}

#[test]
fn light_and_sound_step_and_judge_as_least_limiting_and_signal_its_trays() {
    let (mut warned, mut called, mut silent) = (0, 0, 0);
    for (name, k) in [("study", study()), ("slippery", slippery()), ("sandwich", sandwich())] {
        for (seed, kind) in [(1, BotKind::Compliant), (2, BotKind::Random), (3, BotKind::Compliance(0.5))] {
            let opts = Options::default();
            let mut ll = Session::new(k.clone(), Condition::LeastLimiting, seed, opts);
            let mut light = Session::new(k.clone(), Condition::Light, seed, opts);
            let mut sound = Session::new(k.clone(), Condition::Sound, seed, opts);
            let mut bot = Bot::new(kind, seed);
            for step in 0..300 {
                let at = format!("{name} {kind} step {step}");
                let Advice::LeastLimiting { forbidden, encouraged } = ll.advice() else {
                    assert_eq!(light.advice(), Advice::None, "{at}");
                    assert_eq!(sound.advice(), Advice::None, "{at}");
                    let input = bot.choose(&ll);
                    let (x, y, z) = (ll.step(input), light.step(input), sound.step(input));
                    assert_eq!(matches!(x, StepOutcome::Ignored), matches!(y, StepOutcome::Ignored), "{at}");
                    assert_eq!(matches!(x, StepOutcome::Ignored), matches!(z, StepOutcome::Ignored), "{at}");
                    continue;
                };
                assert_eq!(
                    light.advice(),
                    Advice::Light { forbidden: forbidden.clone(), encouraged: encouraged.clone() },
                    "{at}"
                );
                let warn = one_key_away(&k, &sound, &forbidden);
                assert_eq!(sound.advice(), Advice::Sound { warn: warn.clone(), call: encouraged.clone() }, "{at}");
                match (warn.is_empty(), encouraged.is_empty()) {
                    (false, _) => warned += 1,
                    (true, false) => called += 1,
                    (true, true) => silent += 1,
                }
                let input = bot.choose(&ll);
                let (StepOutcome::Stepped(x), StepOutcome::Stepped(y), StepOutcome::Stepped(z)) =
                    (ll.step(input), light.step(input), sound.step(input))
                else {
                    continue;
                };
                for (r, what) in [(&y, "light"), (&z, "sound")] {
                    assert_eq!(
                        (r.human_move, r.collision, r.violation, r.reset, r.followed, &r.human, &r.robot_inventory),
                        (x.human_move, x.collision, x.violation, x.reset, x.followed, &x.human, &x.robot_inventory),
                        "{at}: {what}"
                    );
                }
                // Light is counted as shown exactly when the bubble is, so
                // even the state's hash (which holds the counts) agrees.
                assert_eq!(y.state_hash, x.state_hash, "{at}");
                assert_eq!(y.advice, Advice::Light { forbidden, encouraged: encouraged.clone() }, "{at}");
                assert_eq!(z.advice, Advice::Sound { warn, call: encouraged }, "{at}");
            }
            let (a, b, c) = (ll.state().counters, light.state().counters, sound.state().counters);
            assert_eq!(a.advice_shown, b.advice_shown, "{name} {kind}: light is shown when the bubble is");
            assert_eq!(
                (a.advice_followed, a.violations, a.human_burgers),
                (c.advice_followed, c.violations, c.human_burgers)
            );
            assert!(c.advice_shown <= a.advice_shown + c.steps, "{name} {kind}");
        }
    }
    assert!(warned > 20 && called > 50 && silent > 50, "every signal occurs: {warned} {called} {silent}");
}

#[test]
fn sound_is_counted_as_shown_only_when_something_is_heard() {
    let k = study();
    let mut s = Session::new(k.clone(), Condition::Sound, 4, Options::default());
    let mut bot = Bot::new(BotKind::Random, 4);
    let mut heard = 0;
    for _ in 0..300 {
        let before = s.advice().is_shown();
        let shown = s.state().counters.advice_shown;
        if let StepOutcome::Stepped(r) = s.step(bot.choose(&s)) {
            assert_eq!(r.advice.is_shown(), before);
            assert_eq!(s.state().counters.advice_shown - shown, u32::from(before));
            heard += u32::from(before);
        }
    }
    assert!(heard > 10 && heard < 300, "{heard}");
}

#[test]
fn light_and_sound_logs_replay_and_a_changed_signal_is_caught() {
    for c in [Condition::Light, Condition::Sound] {
        for seed in 0..8 {
            let log = simulate(&study(), c, BotKind::Compliance(0.6), seed, "100001", 300, Options::default());
            let back = Log::from_jsonl(&log.to_jsonl()).unwrap();
            assert_eq!(back, log);
            replay(&study(), &back).unwrap_or_else(|e| panic!("{c} {seed}: {e}"));
        }
    }
    let log = simulate(&study(), Condition::Sound, BotKind::Random, 9, "1", 300, Options::default());
    let i = log.steps.iter().position(|r| matches!(&r.advice, Advice::Sound { warn, .. } if !warn.is_empty())).unwrap();
    let mut bad = log.clone();
    let Advice::Sound { call, .. } = bad.steps[i].advice.clone() else { unreachable!() };
    bad.steps[i].advice = Advice::Sound { warn: Vec::new(), call };
    assert!(matches!(replay(&study(), &bad), Err(LogError::Divergence { step, .. }) if step as usize == i));
    // A log's line names the signal: `{"kind":"sound","warn":[...]}`.
    let line = log.to_jsonl().lines().nth(1 + i).unwrap().to_string();
    assert!(line.contains(r#""advice":{"kind":"sound","warn":["#), "{line}");
}

#[test]
fn unknown_conditions_name_all_six() {
    let e = "lights".parse::<Condition>().unwrap_err().to_string();
    assert!(e.contains("light, sound") && e.contains("`lights`"), "{e}");
    assert_eq!(Condition::ALL.len(), 6);
    assert_eq!(Condition::Sound.study_name(), "Sound");
    let _ = Arc::strong_count(&study());
}

#[test]
fn the_fast_masks_say_what_is_signalled() {
    let k = study();
    let layout = k.layout();
    let names = |mask: u32| -> Vec<String> {
        let props = &k.tables().propositions.human;
        let mut out: Vec<(usize, String)> = layout
            .trays
            .iter()
            .enumerate()
            .filter(|(i, _)| {
                let p = layout.human_proposition(layout::Target::Tray(layout::TrayId(*i as u8)));
                props.iter().position(|q| *q == p).is_some_and(|b| mask & (1 << b) != 0)
            })
            .map(|(i, t)| (i, t.ingredient.clone()))
            .collect();
        out.sort();
        out.into_iter().map(|x| x.1).collect()
    };
    let mut checked = 0;
    for c in [Condition::LeastLimiting, Condition::Light, Condition::Sound] {
        let mut s = Session::new(k.clone(), c, 5, Options::default());
        let mut bot = Bot::new(BotKind::Random, 5);
        for _ in 0..300 {
            let m = s.advice_masks();
            let (f, e) = match s.advice() {
                Advice::LeastLimiting { forbidden, encouraged } | Advice::Light { forbidden, encouraged } => {
                    (forbidden, encouraged)
                }
                Advice::Sound { warn, call } => (warn, call),
                Advice::None => (Vec::new(), Vec::new()),
                other => panic!("{other:?}"),
            };
            assert_eq!((names(m.forbidden), names(m.encouraged)), (f, e), "{c}");
            checked += 1;
            s.step(bot.choose(&s));
        }
    }
    assert_eq!(checked, 900);
}
