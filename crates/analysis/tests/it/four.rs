//! Four conditions (the paper's three and advice in words) and five (the
//! paper's three, light and sound): Table I, the ANOVAs with Tukey-Kramer
//! over every pair, and the Poisson regression with reference
//! LeastLimiting, against sums computed here by hand.

use analysis::{Options, analyze, read_csv};

use crate::close;

/// A deterministic data set over `conditions` (given in the order the
/// analysis sorts them): unequal group sizes, Likert answers that differ by condition.
fn csv(conditions: &[&str]) -> String {
    let mut s = String::from(
        "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,IncompliantCompliant\n",
    );
    let mut x = 7u64;
    let mut next = |m: u64| {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 33) % m
    };
    for (ci, c) in conditions.iter().enumerate() {
        for i in 0..(8 + 2 * ci) {
            let likert = 1 + (next(3) + ci as u64 + (ci == 3) as u64).min(4);
            let violations = next(3) + 2 * (ci == 2) as u64;
            s.push_str(&format!("{ci}{i:02},{c},{},{violations},3,4,{likert}\n", 200 + next(50)));
        }
    }
    s
}

#[test]
fn four_conditions_anova_tukey_and_poisson() {
    anova_tukey_and_poisson(&["LeastLimiting", "NextMove", "None", "Text"]);
}

#[test]
fn five_conditions_with_light_and_sound_anova_tukey_and_poisson() {
    anova_tukey_and_poisson(&["LeastLimiting", "Light", "NextMove", "None", "Sound"]);
}

fn anova_tukey_and_poisson(conditions: &[&str]) {
    let k = conditions.len();
    let src = csv(conditions);
    let data = read_csv(src.as_bytes(), &Options::default()).unwrap();
    let a = analyze(&data).unwrap();
    assert_eq!(a.n_per_condition.keys().map(String::as_str).collect::<Vec<_>>(), conditions);
    // The oracle: one-way ANOVA by its definition.
    let groups: Vec<Vec<f64>> = conditions
        .iter()
        .map(|c| {
            src.lines()
                .skip(1)
                .filter(|l| l.split(',').nth(1) == Some(c))
                .map(|l| l.rsplit(',').next().unwrap().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    let all: Vec<f64> = groups.iter().flatten().copied().collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let grand = mean(&all);
    let ssb: f64 = groups.iter().map(|g| g.len() as f64 * (mean(g) - grand).powi(2)).sum();
    let ssw: f64 = groups.iter().map(|g| g.iter().map(|v| (v - mean(g)).powi(2)).sum::<f64>()).sum();
    let (df1, df2) = (k as f64 - 1.0, (all.len() - k) as f64);
    let r = &a.anova["IncompliantCompliant"];
    assert_eq!((r.df1, r.df2), (df1, df2));
    close(r.f, (ssb / df1) / (ssw / df2), 1e-9);
    close(r.mse, ssw / df2, 1e-12);
    // Tukey-Kramer over every pair; each difference is the difference of means.
    assert_eq!(r.tukey.len(), k * (k - 1) / 2, "{:?}", r.tukey.keys());
    for (i, j) in (0..k).flat_map(|i| (0..i).map(move |j| (i, j))) {
        let pair = &r.tukey[&format!("{}-{}", conditions[i], conditions[j])];
        close(pair.diff, mean(&groups[i]) - mean(&groups[j]), 1e-12);
        assert!(pair.lwr < pair.diff && pair.diff < pair.upr && (0.0..=1.0).contains(&pair.p_adj));
    }
    // Table I has every condition.
    assert_eq!(a.table1["IncompliantCompliant"].len(), k);
    // Poisson: reference LeastLimiting; each coefficient is the log ratio of mean counts.
    let p = a.poisson.as_ref().unwrap();
    assert_eq!(p.reference, "LeastLimiting");
    assert_eq!(p.coefficients.keys().map(String::as_str).collect::<Vec<_>>(), conditions[1..]);
    let counts = |c: &str| -> Vec<f64> {
        src.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some(c))
            .map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap())
            .collect()
    };
    let base = mean(&counts("LeastLimiting"));
    for c in &conditions[1..] {
        close(p.coefficients[*c].b, (mean(&counts(c)) / base).ln(), 1e-6);
    }
}
