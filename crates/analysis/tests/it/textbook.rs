//! Textbook datasets with documented R output (see tests/data/SOURCES.md).

use analysis::stats::{anova, poisson, profile_ci, profile_deviance, z_p};

use crate::close;

fn plant_growth() -> Vec<(String, Vec<f64>)> {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/plantgrowth.csv")).unwrap();
    let mut groups: Vec<(String, Vec<f64>)> = Vec::new();
    for line in src.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (g, w) = (f[1].to_string(), f[2].parse::<f64>().unwrap());
        match groups.iter_mut().find(|x| x.0 == g) {
            Some(x) => x.1.push(w),
            None => groups.push((g, vec![w])),
        }
    }
    groups
}

#[test]
fn plant_growth_anova_and_tukey_hsd_match_r() {
    let a = anova(&plant_growth()).unwrap();
    close(a.f, 4.846088, 1e-5);
    assert_eq!((a.df1, a.df2), (2.0, 27.0));
    close(a.p, 0.01590996, 1e-7);
    close(a.ss_between, 3.76634, 1e-5);
    close(a.ss_within, 10.49209, 1e-5);
    close(a.mse, 0.3885959, 1e-6);
    let r = [
        ("trt1-ctrl", -0.371, -1.0622161, 0.3202161, 0.3908711),
        ("trt2-ctrl", 0.494, -0.1972161, 1.1852161, 0.1979960),
        ("trt2-trt1", 0.865, 0.1737839, 1.5562161, 0.0120064),
    ];
    assert_eq!(a.tukey.len(), 3);
    for ((name, pair), (rn, diff, lwr, upr, p)) in a.tukey.iter().zip(r) {
        assert_eq!(name, rn);
        close(pair.diff, diff, 1e-9);
        close(pair.lwr, lwr, 1e-6);
        close(pair.upr, upr, 1e-6);
        close(pair.p_adj, p, 1e-6);
    }
}

fn dobson() -> (Vec<Vec<f64>>, Vec<f64>) {
    let counts = [18.0, 17.0, 15.0, 20.0, 10.0, 20.0, 25.0, 13.0, 12.0];
    let x = (0..9)
        .map(|i| {
            let outcome = i % 3;
            let treatment = i / 3;
            vec![
                1.0,
                f64::from(outcome == 1),
                f64::from(outcome == 2),
                f64::from(treatment == 1),
                f64::from(treatment == 2),
            ]
        })
        .collect();
    (x, counts.to_vec())
}

#[test]
fn dobson_poisson_glm_matches_r() {
    let (x, y) = dobson();
    let fit = poisson(&x, &y).unwrap();
    close(fit.deviance, 5.129141, 1e-6);
    close(fit.null_deviance, 10.58145, 1e-5);
    close(fit.beta[0], 3.044522, 1e-6);
    close(fit.se[0], 0.1708987, 1e-6);
    close(fit.beta[1], -0.4542553, 1e-6);
    close(fit.se[1], 0.2021708, 1e-6);
    close(fit.beta[2], -0.2929871, 1e-6);
    close(fit.se[2], 0.1927423, 1e-6);
    close(fit.beta[3], 0.0, 1e-8);
    close(fit.se[3], 0.2, 1e-6);
    close(fit.beta[1] / fit.se[1], -2.247, 1e-3);
    close(z_p(fit.beta[1] / fit.se[1]), 0.0246, 1e-4);
    close(z_p(fit.beta[2] / fit.se[2]), 0.1285, 1e-4);
}

#[test]
fn profile_intervals_sit_where_the_deviance_rises_by_the_chi_square_quantile() {
    let (x, y) = dobson();
    let fit = poisson(&x, &y).unwrap();
    for j in 0..5 {
        let ci = profile_ci(&x, &y, &fit, j, 0.95);
        assert!(ci[0] < fit.beta[j] && fit.beta[j] < ci[1]);
        for b in ci {
            close(profile_deviance(&x, &y, j, b).unwrap() - fit.deviance, 3.841459, 1e-6);
        }
    }
    // R (MASS profile): confint(glm.D93)["outcome2", ] = -0.8577018 -0.0625584
    let ci = profile_ci(&x, &y, &fit, 1, 0.95);
    close(ci[0], -0.8577018, 1e-4);
    close(ci[1], -0.0625584, 1e-4);
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let mut csv = String::from(
        "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,AnxiousRelaxed,AgitatedCalm,QuiescentSurprised\n",
    );
    for i in 0..30 {
        let c = ["LeastLimiting", "NextMove", "None"][i % 3];
        csv.push_str(&format!(
            "{i},{c},{},{},{},{},{},{},{}\n",
            20 + i,
            i % 4,
            i % 3,
            2,
            1 + i % 5,
            1 + (i * 7) % 5,
            1 + (i * 3) % 5
        ));
    }
    let data = analysis::read_csv(csv.as_bytes(), &analysis::Options::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("adviser-plots-{}", std::process::id()));
    let files = analysis::plot::write_plots(&data, &dir).unwrap();
    assert_eq!(files.len(), 8);
    let svg = std::fs::read_to_string(dir.join("violations.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("NextMove"), "labels are text in the SVG");
    // Items by their poles, in mixed case, as text; the legend names every answer.
    let likert = std::fs::read_to_string(dir.join("likert.svg")).unwrap();
    for label in ["Anxious \u{2013} Relaxed", "Agitated \u{2013} Calm", "Quiescent \u{2013} Surprised", "3 (neutral)"] {
        assert!(likert.contains(label), "{label} in likert.svg");
    }
    assert!(!likert.contains("ANXIOUS"), "no upper-case pixel font");
    let burgers = std::fs::read_to_string(dir.join("burgers.svg")).unwrap();
    assert!(burgers.contains("Human") && burgers.contains("Robot"), "the legend");
    for name in ["likert", "likert-boxplots", "violations", "burgers"] {
        let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert!(png.len() > 5_000, "a drawn PNG, {} bytes", png.len());
    }
    // The same plots as SVG text, for the researcher page.
    let svgs = analysis::plot::svg_plots(&data).unwrap();
    let names: Vec<&str> = svgs.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["likert", "likert-boxplots", "violations", "burgers"]);
    assert_eq!(svgs[0].1, likert, "the same SVG as the file");
    std::fs::remove_dir_all(&dir).ok();
    // Exact Poisson interval: 0 events in 10 units -> [0, 0.3689]; 20 in 10 -> [1.2217, 3.0888].
    let (lo, hi) = analysis::plot::poisson_interval(0.0, 10);
    close(lo, 0.0, 1e-12);
    close(hi, 0.368_887_945, 1e-6);
    let (lo, hi) = analysis::plot::poisson_interval(20.0, 10);
    close(lo, 1.221_652, 1e-5);
    close(hi, 3.088_843, 1e-5);
}
