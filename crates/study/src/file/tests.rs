//! The study file's tests: parsing, defaults, and every error at its FILE:LINE:COL.

use super::*;

const OK: &str = r#"
id = "s1"
title = "Cooking with a robot"
scenario = "burger-study"
conditions = ["least-limiting", "next-move"]
duration_s = 120
completion_url = "https://app.example/complete?cc={code}"
completion_code = "C0DE"
consent = "I agree to **take part**. <script>x</script>"
"#;

#[test]
fn a_study_parses() {
    let s = parse_study(OK, Path::new(".")).unwrap();
    assert_eq!(s.conditions, [Condition::LeastLimiting, Condition::NextMove]);
    assert_eq!(s.completion_code("fresh"), "C0DE");
    assert_eq!(s.redirect("C0DE").as_deref(), Some("https://app.example/complete?cc=C0DE"));
    assert_eq!(s.attention_minutes(), 2);
    assert!(!s.allow_condition_override, "the override is opt-in");
    assert_eq!(s.sessions_per_minute, DEFAULT_SESSIONS_PER_MINUTE);
    assert_eq!(s.unstarted_expire_s, DEFAULT_UNSTARTED_EXPIRE_S);
    let html = s.consent_html();
    assert!(html.contains("<strong>take part</strong>"), "{html}");
    assert!(html.contains("&lt;script&gt;") && !html.contains("<script>"), "{html}");
}

#[test]
fn a_study_with_two_humans_gets_room_rules_with_defaults() {
    // Every condition, next-move too (the bounded planner's for several humans).
    let src = format!("{OK}humans = 2\nlobby_timeout_s = 5\n");
    let s = parse_study(&src, Path::new(".")).unwrap();
    assert_eq!(s.conditions, [Condition::LeastLimiting, Condition::NextMove]);
    let r = s.rooms.expect("room rules");
    assert_eq!((r.humans, r.lobby_timeout_s), (2, 5));
    assert_eq!(r.round_deadline_ms, DEFAULT_ROUND_DEADLINE_MS);
    assert_eq!(r.reconnect_grace_s, DEFAULT_RECONNECT_GRACE_S);
    assert_eq!(r.partner, kitchen::BotKind::Compliant);
    assert!(parse_study(OK, Path::new(".")).unwrap().rooms.is_none(), "one human: today's flow");
}

#[test]
fn a_bonus_rule_pays_per_burger_up_to_its_cap_in_cents() {
    let src = format!("{OK}[bonus]\nfixed = 0.5\nper_burger = 0.15\ncap = 1.25\n");
    let b = parse_study(&src, Path::new(".")).unwrap().bonus.expect("a rule");
    assert_eq!((b.fixed_cents, b.per_burger_cents, b.cap_cents), (50, 15, Some(125)));
    assert_eq!([0, 1, 5, 6, 100].map(|n| b.cents(n, 0)), [50, 65, 125, 125, 125]);
    assert_eq!(BonusRule::amount(b.cents(1, 0)), "0.65");
    let src = format!("{OK}[bonus]\nper_check_answer = 0.1\n");
    let c = parse_study(&src, Path::new(".")).unwrap().bonus.expect("a rule");
    assert_eq!([c.cents(3, 0), c.cents(3, 2)], [0, 20], "per question right at the first try");
    assert_eq!(BonusRule::amount(7), "0.07");
    assert!(parse_study(OK, Path::new(".")).unwrap().bonus.is_none());
    for (bad, want) in [
        ("per_burger = 0.125", "`bonus.per_burger` must be an amount from 0 to 1000 with at most two decimals"),
        ("per_burger = -1.0", "`bonus.per_burger` must be an amount"),
        ("cap = 1.0", "`[bonus]` needs `fixed`, `per_burger` or `per_check_answer` above 0"),
        ("per_burgers = 1.0", "unknown field `per_burgers`"),
    ] {
        let src = format!("{OK}[bonus]\n{bad}\n");
        let e = parse_study(&src, Path::new(".")).unwrap_err();
        assert!(e.message.contains(want), "{bad}: {}", e.message);
        let (line, _) = e.line_column(&src);
        assert!(line >= 10, "{bad}: at the [bonus] table, line {line}");
    }
}

#[test]
fn trusted_proxies_parse_and_a_bad_entry_is_refused_where_it_is() {
    let src = format!("{OK}trusted_proxies = [\"127.0.0.1\", \"10.0.0.0/8\"]\n");
    let s = parse_study(&src, Path::new(".")).unwrap();
    assert!(s.trusted_proxies.trusts("10.9.9.9".parse().unwrap()));
    assert!(parse_study(OK, Path::new(".")).unwrap().trusted_proxies.is_empty(), "none by default");
    let src = format!("{OK}trusted_proxies = [\"127.0.0.1\", \"10.0.0.0/40\"]\n");
    let e = parse_study(&src, Path::new(".")).unwrap_err();
    assert!(e.message.contains("`trusted_proxies`: `10.0.0.0/40`: the prefix length"), "{}", e.message);
    assert_eq!(e.line_column(&src), (10, 33), "at the entry");
}

#[test]
fn a_base_path_is_segments_under_the_root() {
    for good in ["/burger", "/lab/burger-2", "/a.b_c~d"] {
        assert!(check_base_path(good).is_ok(), "{good}");
        let s = parse_study(&format!("{OK}base_path = \"{good}\"\n"), Path::new(".")).unwrap();
        assert_eq!(s.base_path.as_deref(), Some(good));
    }
    for bad in ["", "/", "burger", "/burger/", "//x", "/a b", "/../x", "/x?y=1", "/%41"] {
        assert!(check_base_path(bad).is_err(), "{bad}");
    }
    let src = format!("{OK}base_path = \"/burger/\"\n");
    let e = parse_study(&src, Path::new(".")).unwrap_err();
    assert!(e.message.starts_with("`base_path`: the base path `/burger/` must start with `/`"), "{}", e.message);
    assert_eq!(e.line_column(&src).0, 10);
}

#[test]
fn each_outcome_has_its_own_code_or_redirect_and_mistakes_are_refused_where_they_are() {
    use crate::outcome::Outcome;
    let src = format!(
        "{OK}time_limit_s = 3600\n[outcomes.declined]\ncode = \"NOPE\"\n\
         [outcomes.failed-check]\nurl = \"https://app.example/x?cc={{code}}\"\n\
         [outcomes.timed-out]\ncode = \"LATE\"\nurl = \"https://app.example/late?cc={{code}}\"\n"
    );
    let s = parse_study(&src, Path::new(".")).unwrap();
    assert_eq!(s.time_limit_s, Some(3600));
    assert_eq!(s.code_for(Outcome::Declined, "fresh").as_deref(), Some("NOPE"));
    assert_eq!(s.redirect_for(Outcome::Declined, "NOPE"), None);
    assert_eq!(s.code_for(Outcome::FailedCheck, "F1").as_deref(), Some("F1"), "a code per session");
    assert_eq!(s.redirect_for(Outcome::FailedCheck, "F1").as_deref(), Some("https://app.example/x?cc=F1"));
    assert_eq!(s.redirect_for(Outcome::TimedOut, "LATE").as_deref(), Some("https://app.example/late?cc=LATE"));
    assert_eq!(s.code_for(Outcome::PartnerLost, "x"), None, "not given: no code");
    assert_eq!(s.code_for(Outcome::Finished, "x").as_deref(), Some("C0DE"));
    assert!(s.timed_out(0, 3_600_000) && !s.timed_out(0, 3_599_999));
    assert!(!parse_study(OK, Path::new(".")).unwrap().timed_out(0, i64::MAX / 2), "no limit");
    for (extra, line, want) in [
        ("[outcomes.done]\ncode = \"X\"\n", 10, "unknown outcome `done`"),
        ("[outcomes.finished]\ncode = \"X\"\n", 10, "`completion_code` and `completion_url`"),
        ("[outcomes.declined]\n", 10, "needs a `code`, a `url` or both"),
        ("[outcomes.declined]\nurl = \"https://x.example/\"\n", 11, "`url` must contain `{code}`"),
        ("[outcomes.timed-out]\ncode = \"X\"\n", 10, "for a study with `time_limit_s`"),
        ("[outcomes.partner-lost]\ncode = \"X\"\n", 10, "`humans` of 2 or more"),
        ("time_limit_s = 150\n", 10, "at least `duration_s` plus 60"),
        ("backup_every_s = 10\n", 10, "from 60 seconds to a week"),
        ("backup_keep = 3\n", 10, "for a study with `backup_every_s`"),
        ("backup_every_s = 3600\nbackup_keep = 0\n", 11, "`backup_keep` must be from 1 to 10000"),
    ] {
        let src = format!("{OK}{extra}");
        let e = parse_study(&src, Path::new(".")).unwrap_err();
        assert!(e.message.contains(want), "{extra}: {}", e.message);
        assert_eq!(e.line_column(&src).0, line, "{extra}: {}", e.message);
    }
}

/// Regression: the consent page showed the study's title twice.
#[test]
fn a_consent_heading_that_repeats_the_title_is_left_out() {
    let with_title = OK.replace("I agree to", "# Cooking with a Robot\n\nI agree to");
    let with_title = with_title.replace("consent = \"", "consent = \"\"\"").replace("</script>\"", "</script>\"\"\"");
    let s = parse_study(&with_title, Path::new(".")).unwrap();
    let html = s.consent_html();
    assert!(!html.contains("<h1>"), "{html}");
    assert!(html.contains("<strong>take part</strong>"), "{html}");
    // Another heading stays.
    let s = Study { consent_markdown: "# Consent\n\nYes.".into(), ..s };
    assert!(s.consent_html().contains("<h1>Consent</h1>"));
}

#[test]
fn the_next_move_planner_may_be_required_exact() {
    let s = parse_study(&format!("{OK}next_move_planner = \"exact\"\n"), Path::new(".")).unwrap();
    let span = s.require_exact_plan.expect("required");
    assert_eq!(&format!("{OK}next_move_planner = \"exact\"\n")[span], "\"exact\"");
    let s = parse_study(&format!("{OK}next_move_planner = \"any\"\n"), Path::new(".")).unwrap();
    assert_eq!(s.require_exact_plan, None);
    assert_eq!(parse_study(OK, Path::new(".")).unwrap().require_exact_plan, None);
}

#[test]
fn only_sound_sessions_have_the_sound_check_unless_it_is_off() {
    let with_sound = OK.replace("\"next-move\"", "\"sound\"");
    let s = parse_study(&with_sound, Path::new(".")).unwrap();
    assert_eq!(s.sound_check_for(Condition::Sound), Some(DEFAULT_SOUND_CHECK_TRIES));
    assert_eq!(s.sound_check_for(Condition::LeastLimiting), None);
    assert!(s.has_sound_check());
    let off = parse_study(&format!("{with_sound}sound_check_tries = 0\n"), Path::new(".")).unwrap();
    assert_eq!((off.sound_check_for(Condition::Sound), off.has_sound_check()), (None, false));
    assert!(!parse_study(OK, Path::new(".")).unwrap().has_sound_check(), "no sound condition");
}

#[test]
fn errors_have_positions() {
    let cases = [
        (OK.replace("\"next-move\"", "\"nextmove\""), 5, "unknown condition"),
        (OK.replace("\"next-move\"", "\"lights\""), 5, "text, light, sound"),
        (OK.replace("120", "5"), 6, "duration_s"),
        (OK.replace("?cc={code}", ""), 7, "{code}"),
        (OK.replace("id = \"s1\"", "id = \"s 1\""), 2, "id"),
        (OK.replace("title", "titel"), 3, "titel"),
        (OK.replace("\"least-limiting\", ", "\"next-move\", "), 5, "twice"),
        (format!("{OK}sessions_per_minute = -1\n"), 10, "sessions_per_minute"),
        (format!("{OK}unstarted_expire_s = 0\n"), 10, "unstarted_expire_s"),
        (format!("{OK}humans = 9\n"), 10, "humans"),
        (format!("{OK}sound_check_tries = 11\n"), 10, "`sound_check_tries` must be from 0 to 10"),
        (format!("{OK}lobby_timeout_s = 30\n"), 10, "humans` of 2 or more"),
        (format!("{}humans = 2\nround_deadline_ms = 5\n", OK.replace(", \"next-move\"", "")), 11, "round_deadline_ms"),
        (format!("{}humans = 2\nsimulated_partner = \"robot\"\n", OK.replace(", \"next-move\"", "")), 11, "robot"),
        (format!("{OK}next_move_planner = \"fast\"\n"), 10, "\"exact\" or \"any\""),
        (format!("{}next_move_planner = \"exact\"\n", OK.replace(", \"next-move\"", "")), 10, "next-move condition"),
    ];
    for (src, line, want) in cases {
        let e = parse_study(&src, Path::new(".")).unwrap_err();
        let text = e.render("study.toml", &src);
        assert!(text.starts_with(&format!("study.toml:{line}:")), "{text}");
        assert!(text.contains(want), "{text}");
        assert!(text.contains('^'), "{text}");
    }
}
