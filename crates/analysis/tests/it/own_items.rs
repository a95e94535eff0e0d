//! A lab's own questionnaire: its rating items (any number of points, its
//! own pole words) get Table I, an ANOVA each, and the questionnaire plots;
//! an answer outside an item's points is refused with the item and its points.

use analysis::{Options, Scale, analyze, read_csv};

fn scales() -> Vec<Scale> {
    vec![
        Scale { id: "liked".into(), points: 7, low: "Strongly disagree".into(), high: "Strongly agree".into() },
        Scale { id: "safe".into(), points: 4, low: "Unsafe".into(), high: "Safe".into() },
    ]
}

/// Two conditions, `liked` on 7 points and `safe` on 4, answers that differ
/// by condition; and a column that is no rating item.
fn csv() -> String {
    let mut s = String::from(
        "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,liked,safe,Gender\n",
    );
    for (ci, c) in ["least-limiting", "next-move"].iter().enumerate() {
        for i in 0..10u64 {
            let liked = 1 + (i * 3 + ci as u64 * 2) % 7;
            let safe = 1 + (i + ci as u64) % 4;
            s.push_str(&format!("{ci}{i:02},{c},200,0,3,4,{liked},{safe},Female\n"));
        }
    }
    s
}

#[test]
fn a_labs_rating_items_get_table_one_an_anova_each_and_plots() {
    let opts = Options { scales: Some(scales()), ..Options::default() };
    let data = read_csv(csv().as_bytes(), &opts).unwrap();
    assert_eq!(data.items, ["liked", "safe"]);
    let a = analyze(&data).unwrap();
    assert_eq!(a.anova.keys().map(String::as_str).collect::<Vec<_>>(), ["liked", "safe"], "one ANOVA per item");
    // The oracle: the item's mean per condition by hand.
    let mean = |c: usize| (0..10u64).map(|i| (1 + (i * 3 + c as u64 * 2) % 7) as f64).sum::<f64>() / 10.0;
    assert!((a.table1["liked"]["least-limiting"].mean - mean(0)).abs() < 1e-12);
    assert!((a.table1["liked"]["next-move"].mean - mean(1)).abs() < 1e-12);
    let md = analysis::markdown(&a);
    assert!(md.contains("| liked |") && md.contains("## safe"), "{md}");
    assert!(!md.contains("perceived_safety"), "the paper's composites need the paper's items");
    let svgs = analysis::plot::svg_plots(&data).unwrap();
    let likert = &svgs.iter().find(|(n, _)| n == "likert").unwrap().1;
    assert!(likert.contains("Strongly disagree \u{2013} Strongly agree") && likert.contains("Unsafe \u{2013} Safe"));
    assert!(likert.contains("left pole"), "items of different points share a legend of poles");
}

#[test]
fn an_answer_outside_its_items_points_is_refused() {
    let bad = csv().replacen(",200,0,3,4,1,", ",200,0,3,4,8,", 1);
    let e = read_csv(bad.as_bytes(), &Options { scales: Some(scales()), ..Options::default() }).unwrap_err();
    assert_eq!(e.to_string(), "line 2, column `liked`: 8 is not a rating from 1 to 7");
    // On the paper's items a 7 is out of range.
    let paper = "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,AgitatedCalm\n\
                 a,LeastLimiting,200,0,1,1,7\nb,NextMove,200,0,1,1,3\n";
    let e = read_csv(paper.as_bytes(), &Options::default()).unwrap_err();
    assert_eq!(e.to_string(), "line 2, column `AgitatedCalm`: 7 is not a rating from 1 to 5");
}

#[test]
fn the_paper_questionnaire_given_as_a_file_is_analysed_as_the_paper() {
    let mut src = String::from("participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers");
    for item in analysis::ITEMS {
        src.push(',');
        src.push_str(item);
    }
    src.push('\n');
    for (ci, c) in ["LeastLimiting", "NextMove", "None"].iter().enumerate() {
        for i in 0..6usize {
            let answers: Vec<String> = (0..11).map(|k| (1 + (i + k + ci) % 5).to_string()).collect();
            src.push_str(&format!("{ci}{i},{c},100,{},2,3,{}\n", i % 3, answers.join(",")));
        }
    }
    let default = analyze(&read_csv(src.as_bytes(), &Options::default()).unwrap()).unwrap();
    let file = Options { scales: Some(Scale::paper()), ..Options::default() };
    let given = analyze(&read_csv(src.as_bytes(), &file).unwrap()).unwrap();
    assert_eq!(analysis::markdown(&given), analysis::markdown(&default));
    assert!(default.anova.contains_key("perceived_safety"));
}
