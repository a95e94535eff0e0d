//! The `text` condition in German: every advice of every shipped kitchen
//! has a German sentence exactly where it has an English one, with no
//! English left in it; a German session's log carries its language, and
//! replays (an English log's header is as it was).

use std::sync::Arc;

use kitchen::crowd::{Crowd, CrowdLog, CrowdOptions};
use kitchen::words::{Names, sentence_in};
use kitchen::{Advice, BotKind, Condition, Kitchen, Language, Log, Options};

use crate::source;

/// Words that would mean an English sentence (or a raw proposition) slipped through.
const NOT_GERMAN: [&str; 9] = ["Please", " the ", "tray", "reach", "help", "your", "plate", "`", "_h"];

fn german_ok(s: &str) -> Result<(), String> {
    if !s.starts_with("Bitte ") || !s.ends_with('.') {
        return Err(format!("not a German request: {s:?}"));
    }
    match NOT_GERMAN.iter().find(|w| s.contains(*w)) {
        Some(w) => Err(format!("{w:?} in {s:?}")),
        None => Ok(()),
    }
}

#[test]
fn every_advice_of_every_shipped_kitchen_reads_as_german() {
    let mut checked = 0;
    for name in ["burger-study", "burger-slippery", "sandwich-3", "burger-duo"] {
        let scenario = layout::parse_scenario(&source(name)).unwrap();
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
        let layout = &tables.kitchen.as_ref().unwrap().layout;
        // Every human's propositions named (a joint advice of several humans names each of theirs).
        let mut pairs: Vec<(String, Option<String>)> = Vec::new();
        for i in 0..layout.num_humans() {
            let h = layout::HumanId(i as u32);
            for (t, tray) in layout.trays.iter().enumerate() {
                let target = layout::Target::Tray(layout::TrayId(t as u8));
                pairs.push((layout.human_proposition_of(h, target), Some(tray.ingredient.clone())));
            }
            pairs.push((layout.human_proposition_of(h, layout::Target::Plate), None));
        }
        let names = [Names::new(pairs.iter().map(|(p, i)| (p.as_str(), i.as_deref())))];
        for a in &tables.advice {
            for n in &names {
                let en = sentence_in(Language::English, &a.forbidden, &a.encouraged, n);
                let de = sentence_in(Language::German, &a.forbidden, &a.encouraged, n);
                assert_eq!(en.is_empty(), de.is_empty(), "{name}: {en:?} / {de:?}");
                if !de.is_empty() {
                    german_ok(&de).unwrap_or_else(|e| panic!("{name}: {e} (English: {en:?})"));
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "{checked} sentences");
}

#[test]
fn a_german_session_logs_its_language_and_replays() {
    let k = crate::study();
    let de = Options { language: Language::German, ..Options::default() };
    let log = kitchen::simulate(&k, Condition::Text, BotKind::Compliance(0.8), 11, "p-de", 120, de);
    let text = log.to_jsonl();
    let header = text.lines().next().unwrap();
    assert!(header.contains("\"language\":\"de\""), "{header}");
    let said: Vec<&str> = log
        .steps
        .iter()
        .filter_map(|s| match &s.advice {
            Advice::Text { sentence, .. } if !sentence.is_empty() => Some(sentence.as_str()),
            _ => None,
        })
        .collect();
    assert!(!said.is_empty());
    for s in &said {
        german_ok(s).unwrap();
    }
    let back = Log::from_jsonl(&text).unwrap();
    assert_eq!(back.header.options.language, Language::German);
    kitchen::replay(&k, &back).unwrap();
    // The same seed in English: the same game, other words; the header as before (no language).
    let en = kitchen::simulate(&k, Condition::Text, BotKind::Compliance(0.8), 11, "p-de", 120, Options::default());
    assert!(!en.to_jsonl().lines().next().unwrap().contains("language"));
    assert_eq!(en.steps.len(), log.steps.len());
    assert_eq!(en.steps.last().unwrap().state_hash, log.steps.last().unwrap().state_hash);
    // A German log claimed as English does not replay.
    let mut claimed = back.clone();
    claimed.header.options.language = Language::English;
    assert!(kitchen::replay(&k, &claimed).is_err(), "the sentences are checked");
}

#[test]
fn a_german_room_says_each_human_its_part_in_german_and_replays() {
    let src = source("burger-duo");
    let tables =
        synthesis::synthesize(&layout::parse_scenario(&src).unwrap(), &synthesis::Options::default()).unwrap().tables;
    let crowd = Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap());
    let mut opts = CrowdOptions::default();
    opts.base.language = Language::German;
    let ids = kitchen::participant_ids(&[1, 2]);
    let log = kitchen::crowd::simulate_crowd(
        &crowd,
        Condition::Text,
        &[BotKind::Compliance(0.8)],
        5,
        "room",
        &ids,
        150,
        opts,
    )
    .unwrap();
    let mut said = 0;
    for step in &log.steps {
        for a in &step.advice {
            if let Advice::Text { sentence, .. } = a
                && !sentence.is_empty()
            {
                german_ok(sentence).unwrap();
                said += 1;
            }
        }
    }
    assert!(said > 0);
    let back = CrowdLog::from_jsonl(&log.to_jsonl()).unwrap();
    assert_eq!(back.header.options.base.language, Language::German);
    kitchen::crowd::replay_crowd(&crowd, &back).unwrap();
}
