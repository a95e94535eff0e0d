//! Bad input: clear errors, no panics.

use analysis::{DataError, Options, analyze, read_csv};

const HEAD: &str = "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers";

fn read(body: &str) -> Result<analysis::Data, DataError> {
    read_csv(format!("{HEAD}\n{body}").as_bytes(), &Options::default())
}

#[test]
fn missing_columns_non_numbers_conditions() {
    let e = read_csv("participant_id,adviser_mode\n1,None\n".as_bytes(), &Options::default()).unwrap_err();
    assert!(matches!(e, DataError::MissingColumn(ref c) if c == "steps_taken"), "{e}");
    let e = read("1,None,ten,0,0,0\n2,NextMove,9,0,0,0\n").unwrap_err();
    assert_eq!(e.to_string(), "line 2, column `steps_taken`: `ten` is not a number");
    let e = read("1,,10,0,0,0\n").unwrap_err();
    assert!(matches!(e, DataError::BadCondition { line: 2, .. }), "{e}");
    let e = read("1,Random,10,0,0,0\n").unwrap_err();
    assert!(e.to_string().contains("LeastLimiting"), "{e}");
    let e = read("1,None,10,0,0,0\n2,None,12,1,0,0\n").unwrap_err();
    assert!(matches!(e, DataError::TooFewConditions(1)), "{e}");
    let e = read("1,None,10,0,0,0\n2,NextMove,3,1,0,0\n").unwrap_err();
    assert!(matches!(e, DataError::TooFewConditions(1)), "after exclusion: {e}");
    let e = read_csv(format!("{HEAD},AgitatedCalm\n1,None,10,0,0,0,7\n").as_bytes(), &Options::default()).unwrap_err();
    assert!(matches!(e, DataError::NotLikert { .. }), "{e}");
    assert!(read_csv("".as_bytes(), &Options::default()).is_err());
    assert!(read_csv(format!("{HEAD}\n1,None,10\n").as_bytes(), &Options::default()).is_err(), "ragged row");
}

#[test]
fn none_is_a_condition_and_missing_game_data_is_excluded() {
    let d = read("1,None,10,0,1,2\n2,NextMove,,,,\n3,NextMove,20,3,0,1\n4,LeastLimiting,4,0,0,0\n").unwrap();
    assert_eq!(d.rows.len(), 2);
    assert_eq!(
        d.excluded,
        [
            ("2".to_string(), "no game data".to_string()),
            ("4".to_string(), "4 steps (at most 5 are excluded)".to_string())
        ]
    );
    let a = analyze(&d).unwrap();
    assert_eq!(a.n_per_condition.keys().collect::<Vec<_>>(), ["NextMove", "None"]);
    assert!(a.anova.is_empty(), "no questionnaire columns");
}

#[test]
fn pilot_rows_are_skipped_unless_asked_for() {
    let head = "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,pilot";
    let body = "1,None,10,0,1,1,False\n2,NextMove,10,0,1,1,False\n3,NextMove,12,1,0,2,True\n4,None,9,0,0,1,\n";
    let src = format!("{head}\n{body}");
    let d = read_csv(src.as_bytes(), &Options::default()).unwrap();
    assert_eq!((d.rows.len(), d.pilot_skipped), (3, 1));
    assert!(d.rows.iter().all(|r| r.participant_id != "3"));
    let a = analyze(&d).unwrap();
    assert_eq!(a.pilot_skipped, 1);
    assert!(analysis::markdown(&a).contains("Pilot sessions skipped: 1"));
    let kept = read_csv(src.as_bytes(), &Options { include_pilot: true, ..Options::default() }).unwrap();
    assert_eq!((kept.rows.len(), kept.pilot_skipped), (4, 0));
    // No pilot column (the original study's data): nothing is skipped, and the JSON has no pilot field.
    let plain = read_csv(format!("{HEAD}\n1,None,10,0,1,1\n2,NextMove,10,0,1,1\n").as_bytes(), &Options::default());
    let plain = plain.unwrap();
    assert_eq!(plain.pilot_skipped, 0);
    assert!(!serde_json::to_string(&analyze(&plain).unwrap()).unwrap().contains("pilot"));
    // A value that is neither is an error with its line.
    let e = read_csv(format!("{head}\n1,None,10,0,1,1,maybe\n").as_bytes(), &Options::default()).unwrap_err();
    assert!(e.to_string().contains("pilot"), "{e}");
}

/// The study server's outcomes that end a session without its game
/// counting are left out, each with its status as the reason.
#[test]
fn sessions_that_failed_the_check_timed_out_or_lost_a_partner_are_excluded() {
    let csv = format!(
        "{HEAD},status\n1,None,10,0,1,2,finished\n2,NextMove,30,1,0,1,failed-check\n3,NextMove,20,3,0,1,abandoned\n\
         4,None,40,0,2,2,timed-out\n5,NextMove,25,0,1,1,partner-lost\n"
    );
    let d = read_csv(csv.as_bytes(), &Options::default()).unwrap();
    let kept: Vec<&str> = d.rows.iter().map(|r| r.participant_id.as_str()).collect();
    assert_eq!(kept, ["1", "3"]);
    let why: Vec<(&str, &str)> = d.excluded.iter().map(|(p, w)| (p.as_str(), w.as_str())).collect();
    assert_eq!(why, [("2", "status failed-check"), ("4", "status timed-out"), ("5", "status partner-lost")]);
}
