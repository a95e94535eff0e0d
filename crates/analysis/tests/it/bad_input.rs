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
