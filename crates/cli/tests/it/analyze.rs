//! `adviser analyze`, and the whole pipeline: simulate every condition, analyse the CSV.

use crate::adviser;

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

#[test]
fn simulated_study_goes_through_the_analysis() {
    let dir = std::env::temp_dir().join(format!("adviser-analyze-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let study = format!("{}/../../assets/scenarios/burger-study.toml", env!("CARGO_MANIFEST_DIR"));
    let mut rows = String::new();
    for (i, (condition, bot)) in [
        ("least-limiting", "compliance=0.9"),
        ("next-move", "compliance=0.9"),
        ("no-advice", "ignorer"),
        ("text", "compliance=0.9"),
    ]
    .iter()
    .enumerate()
    {
        let csv = dir.join(format!("{condition}.csv"));
        let o = adviser(&[
            "simulate",
            "--scenario",
            &study,
            "--condition",
            condition,
            "--bot",
            bot,
            "--participants",
            "12",
            "--seed",
            &i.to_string(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let body = std::fs::read_to_string(&csv).unwrap();
        let mut lines = body.lines();
        let header = lines.next().unwrap();
        if rows.is_empty() {
            rows.push_str(header);
            rows.push('\n');
        }
        for l in lines {
            rows.push_str(l);
            rows.push('\n');
        }
    }
    let all = dir.join("all.csv");
    std::fs::write(&all, rows).unwrap();
    let o = adviser(&["analyze", all.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    // The original study's labels, as in the server's export.
    for c in ["LeastLimiting", "NextMove", "None", "Text"] {
        assert_eq!(v["n_per_condition"][c], 12);
        assert!(v["burgers_total"][c].as_u64().unwrap() > 0);
    }
    let p = &v["poisson"];
    assert_eq!(p["reference"], "LeastLimiting");
    assert_eq!(p["coefficients"].as_object().unwrap().len(), 3);
    for c in ["NextMove", "None", "Text"] {
        let k = &p["coefficients"][c];
        for key in ["b", "se", "z", "p"] {
            assert!(k[key].is_number(), "{c} {key}");
        }
        assert!(k["ci_profile"][0].as_f64().unwrap() < k["b"].as_f64().unwrap());
        assert!(k["ci_wald"][1].as_f64().unwrap() > k["b"].as_f64().unwrap());
    }
    // Simulated rows have no questionnaire: no ANOVA, and a note saying so.
    assert_eq!(v["anova"].as_object().unwrap().len(), 0);
    // The Markdown report.
    let md = dir.join("report.md");
    let o = adviser(&["analyze", all.to_str().unwrap(), "--out", md.to_str().unwrap()]);
    assert!(o.status.success());
    let report = std::fs::read_to_string(&md).unwrap();
    assert!(report.contains("Poisson regression (reference LeastLimiting)"), "{report}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_csv_exits_2_with_a_clear_message() {
    let dir = std::env::temp_dir().join(format!("adviser-badcsv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.csv");
    std::fs::write(&p, "participant_id,adviser_mode,steps_taken\n1,None,10\n").unwrap();
    let o = adviser(&["analyze", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("missing column `safety_violated`"), "{}", text(&o.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn two_human_rows_are_analysed_with_the_robot_counted_once_per_session() {
    let dir = std::env::temp_dir().join(format!("adviser-analyze-duo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let duo = format!("{}/../../assets/scenarios/burger-duo.toml", env!("CARGO_MANIFEST_DIR"));
    let mut rows = String::new();
    let mut robot = std::collections::BTreeMap::new();
    for (i, (condition, priority)) in
        [("least-limiting", "nearest"), ("no-advice", "fixed"), ("least-limiting", "central")].iter().enumerate()
    {
        let csv = dir.join(format!("{i}.csv"));
        let o = adviser(&[
            "simulate",
            "--scenario",
            &duo,
            "--condition",
            condition,
            "--bot",
            "compliance=0.9",
            "--priority",
            priority,
            "--participants",
            "10",
            "--seed",
            &i.to_string(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let body = std::fs::read_to_string(&csv).unwrap();
        let mut lines = body.lines();
        let header = lines.next().unwrap();
        if rows.is_empty() {
            rows.push_str(header);
            rows.push('\n');
        }
        let cols: Vec<&str> = header.split(',').collect();
        let at = |name: &str| cols.iter().position(|c| *c == name).unwrap();
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            if f[at("human")] == "1" {
                *robot.entry(f[at("adviser_mode")].to_string()).or_insert(0u64) +=
                    f[at("robot_burgers")].parse::<u64>().unwrap();
            }
            rows.push_str(l);
            rows.push('\n');
        }
    }
    let all = dir.join("all.csv");
    std::fs::write(&all, &rows).unwrap();
    let o = adviser(&["analyze", all.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    for c in ["LeastLimiting", "None", "Central"] {
        assert_eq!(v["n_per_condition"][c], 20, "{c}: a row per human");
        assert_eq!(v["sessions"][c]["sessions"], 10, "{c}");
        assert_eq!(v["sessions"][c]["humans"], 20, "{c}");
        // Human burgers of every row plus the robot's once per session.
        let humans: u64 = rows
            .lines()
            .skip(1)
            .filter(|l| l.contains(&format!(",{c},")))
            .map(|l| {
                let cols: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
                let f: Vec<&str> = l.split(',').collect();
                f[cols.iter().position(|x| *x == "human_burgers").unwrap()].parse::<u64>().unwrap()
            })
            .sum();
        assert_eq!(v["burgers_total"][c], humans + robot[c], "{c}");
    }
    let md = adviser(&["analyze", all.to_str().unwrap()]);
    assert!(text(&md.stdout).contains("## Sessions of several humans"), "{}", text(&md.stdout));
}

/// `--questionnaire`: a lab's rating items are analysed by their own points;
/// the paper's file gives the paper's report; a mistake in the file exits 2
/// at its `FILE:LINE:COL`.
#[test]
fn the_questionnaire_file_decides_which_items_are_analysed() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let mut rows =
        String::from("participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,liked\n");
    for i in 0..8 {
        rows.push_str(&format!("a{i},least-limiting,100,0,2,3,{}\n", 1 + i % 7));
        rows.push_str(&format!("b{i},next-move,100,1,2,3,{}\n", 1 + (i + 3) % 7));
    }
    std::fs::write(&csv, &rows).unwrap();
    let q = dir.path().join("q.toml");
    std::fs::write(
        &q,
        "[[pages]]\ntitle = \"T\"\nitems = [\n  { id = \"liked\", kind = \"likert\", prompt = \"I liked it.\", \
         points = 7, low = \"No\", high = \"Yes\" },\n]\n",
    )
    .unwrap();
    let o = adviser(&["analyze", csv.to_str().unwrap(), "--questionnaire", q.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let md = text(&o.stdout);
    assert!(md.contains("| liked |") && md.contains("## liked"), "{md}");
    // Without the file the column is no item of the paper's.
    let o = adviser(&["analyze", csv.to_str().unwrap()]);
    assert!(!text(&o.stdout).contains("| liked |"));
    std::fs::write(&q, "[[pages]]\ntitle = \"T\"\nitems = [\n  { id = \"liked\", kind = \"slider\" },\n]\n").unwrap();
    let o = adviser(&["analyze", csv.to_str().unwrap(), "--questionnaire", q.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("q.toml:4:") && err.contains("unknown item kind `slider`") && err.contains('^'), "{err}");
    let paper = format!("{}/../../assets/questionnaires/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let o = adviser(&["analyze", csv.to_str().unwrap(), "--questionnaire", &paper]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}
