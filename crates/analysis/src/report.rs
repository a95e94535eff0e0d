//! The analysis of the study's data: Table I, the composites, the ANOVAs
//! with Tukey-Kramer comparisons, the Poisson regression, and the report as
//! Markdown.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::data::{Data, DataError, INTELLIGENCE, Row};
use crate::stats;
use crate::stats::{Anova, Summary, anova, poisson, profile_ci, summary, wald, z_p};

/// A Poisson coefficient (difference to the reference condition).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coefficient {
    /// Log rate ratio.
    pub b: f64,
    /// Standard error.
    pub se: f64,
    /// Wald z.
    pub z: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Wald 95% interval.
    pub ci_wald: [f64; 2],
    /// Profile-likelihood 95% interval.
    pub ci_profile: [f64; 2],
}

/// The Poisson regression of violations on condition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoissonReport {
    /// Reference condition.
    pub reference: String,
    /// Intercept (log rate of the reference).
    pub intercept: Coefficient,
    /// One coefficient per other condition.
    pub coefficients: BTreeMap<String, Coefficient>,
    /// Residual deviance.
    pub deviance: f64,
    /// Null deviance.
    pub null_deviance: f64,
    /// Residual degrees of freedom.
    pub df_residual: usize,
}

/// An ANOVA in the JSON layout (Tukey pairs as a map).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AnovaReport {
    /// F.
    #[serde(rename = "F")]
    pub f: f64,
    /// Numerator df.
    pub df1: f64,
    /// Denominator df.
    pub df2: f64,
    /// MSE.
    #[serde(rename = "MSE")]
    pub mse: f64,
    /// p.
    pub p: f64,
    /// Generalized eta squared.
    pub ges: f64,
    /// Tukey-Kramer pairs.
    pub tukey: BTreeMap<String, stats::Pair>,
    /// Group sizes used.
    pub n: BTreeMap<String, usize>,
}

/// An excluded participant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Excluded {
    /// Participant id.
    pub participant_id: String,
    /// Why.
    pub reason: String,
}

/// Everything the analysis computes (the `--json` layout).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Analysis {
    /// Kept participants per condition.
    pub n_per_condition: BTreeMap<String, usize>,
    /// Who was excluded and why.
    pub excluded: Vec<Excluded>,
    /// Pilot sessions skipped before the analysis.
    #[serde(skip_serializing_if = "is_zero")]
    pub pilot_skipped: usize,
    /// The rating items, in the questionnaire's order (the rows of Table I).
    #[serde(skip)]
    pub items: Vec<String>,
    /// Mean, SD and n per item and condition.
    pub table1: BTreeMap<String, BTreeMap<String, Summary>>,
    /// ANOVAs: with the paper's items `perceived_safety`,
    /// `perceived_intelligence`, `IncompliantCompliant` (when present); with
    /// a lab's own questionnaire, one per rating item.
    pub anova: BTreeMap<String, AnovaReport>,
    /// Why an ANOVA is missing, if one is.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub notes: BTreeMap<String, String>,
    /// Poisson regression of violations.
    pub poisson: Option<PoissonReport>,
    /// Human plus robot burgers per condition.
    pub burgers_total: BTreeMap<String, u64>,
    /// Violations per condition.
    pub violations_total: BTreeMap<String, u64>,
    /// With several humans per session: per condition, the sessions' summary.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub sessions: BTreeMap<String, SessionsSummary>,
}

/// Sessions of several humans in one condition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SessionsSummary {
    /// Sessions.
    pub sessions: usize,
    /// Humans over all sessions.
    pub humans: usize,
    /// Mean burgers per human.
    pub human_burgers_per_human: f64,
    /// Mean robot burgers per session.
    pub robot_burgers_per_session: f64,
    /// Mean violations per session (all its humans).
    pub violations_per_session: f64,
    /// Sessions in which some human made no burger.
    pub sessions_with_a_human_without_burgers: usize,
}

fn reference_of(levels: &[String]) -> String {
    for r in ["LeastLimiting", "least-limiting"] {
        if levels.iter().any(|l| l == r) {
            return r.to_string();
        }
    }
    levels[0].clone()
}

/// Run the whole analysis.
pub fn analyze(data: &Data) -> Result<Analysis, DataError> {
    // Levels in R's default order (sorted).
    let mut levels: Vec<String> = data.rows.iter().map(|r| r.condition.clone()).collect();
    levels.sort();
    levels.dedup();
    if levels.len() < 2 {
        return Err(DataError::TooFewConditions(levels.len()));
    }
    let by = |c: &String| -> Vec<&Row> { data.rows.iter().filter(|r| r.condition == *c).collect() };
    let n_per_condition = levels.iter().map(|l| (l.clone(), by(l).len())).collect();
    let mut table1 = BTreeMap::new();
    for item in &data.items {
        let per: BTreeMap<String, Summary> = levels
            .iter()
            .filter_map(|l| {
                let xs: Vec<f64> = by(l).into_iter().filter_map(|r| r.items.get(item).copied()).collect();
                (!xs.is_empty()).then(|| (l.clone(), summary(&xs)))
            })
            .collect();
        table1.insert(item.clone(), per);
    }
    let mut notes = BTreeMap::new();
    let anovas = anovas(data, &levels, &mut notes);
    let poisson_report = poisson_report(data, &levels, &mut notes);
    let total = |f: fn(&Row) -> f64| -> BTreeMap<String, u64> {
        levels.iter().map(|l| (l.clone(), by(l).into_iter().map(f).sum::<f64>().round() as u64)).collect()
    };
    // Rows of one session share the robot: its burgers count once, from the
    // session's first human.
    let first_of_session = |r: &Row| r.session_id.is_none() || r.human.is_none_or(|h| h == 1);
    let burgers_total: BTreeMap<String, u64> = levels
        .iter()
        .map(|l| {
            let sum: f64 = by(l)
                .into_iter()
                .map(|r| {
                    r.human_burgers.unwrap_or(0.0)
                        + if first_of_session(r) { r.robot_burgers.unwrap_or(0.0) } else { 0.0 }
                })
                .sum();
            (l.clone(), sum.round() as u64)
        })
        .collect();
    let sessions = sessions(data, &levels);
    Ok(Analysis {
        n_per_condition,
        pilot_skipped: data.pilot_skipped,
        excluded: data
            .excluded
            .iter()
            .map(|(p, r)| Excluded { participant_id: p.clone(), reason: r.clone() })
            .collect(),
        items: data.items.clone(),
        table1,
        anova: anovas,
        notes,
        poisson: poisson_report,
        burgers_total,
        violations_total: total(|r| r.violations.unwrap_or(0.0)),
        sessions,
    })
}

/// The rows of condition `level`.
fn rows_of<'d>(data: &'d Data, level: &str) -> Vec<&'d Row> {
    data.rows.iter().filter(|r| r.condition == level).collect()
}

/// The paper's ANOVAs (perceived safety and intelligence as composites,
/// compliance as an item) over the conditions `levels`; what cannot be
/// computed goes to `notes`.
fn anovas(data: &Data, levels: &[String], notes: &mut BTreeMap<String, String>) -> BTreeMap<String, AnovaReport> {
    let by = |l: &String| rows_of(data, l);
    // Composites: rows with a missing item are left out of that composite only.
    let composite = |r: &Row, parts: &[(&str, bool)]| -> Option<f64> {
        let mut s = 0.0;
        for &(item, reverse) in parts {
            let v = *r.items.get(item)?;
            s += if reverse { 6.0 - v } else { v };
        }
        Some(s / parts.len() as f64)
    };
    let safety_parts = [("AnxiousRelaxed", false), ("AgitatedCalm", false), ("QuiescentSurprised", true)];
    let intel_parts: Vec<(&str, bool)> = INTELLIGENCE.iter().map(|&i| (i, false)).collect();
    let mut anovas = BTreeMap::new();
    type Measure<'a> = Box<dyn Fn(&Row) -> Option<f64> + 'a>;
    // The paper's measures: two composites and the compliance item; for a
    // lab's own questionnaire, every rating item.
    let measures: Vec<(String, Measure)> = if data.paper_items {
        vec![
            ("perceived_safety".into(), Box::new(|r: &Row| composite(r, &safety_parts))),
            ("perceived_intelligence".into(), Box::new(|r: &Row| composite(r, &intel_parts))),
            ("IncompliantCompliant".into(), Box::new(|r: &Row| r.items.get("IncompliantCompliant").copied())),
        ]
    } else {
        data.items
            .iter()
            .map(|item| {
                let id = item.clone();
                let f: Measure = Box::new(move |r: &Row| r.items.get(&id).copied());
                (item.clone(), f)
            })
            .collect()
    };
    for (name, f) in measures.iter() {
        let groups: Vec<(String, Vec<f64>)> = levels
            .iter()
            .map(|l| (l.clone(), by(l).into_iter().filter_map(f).collect::<Vec<f64>>()))
            .filter(|g| !g.1.is_empty())
            .collect();
        if groups.iter().all(|g| g.1.is_empty()) {
            notes.insert(name.to_string(), "no questionnaire data".to_string());
            continue;
        }
        match anova(&groups) {
            Ok(a) => {
                let Anova { f, df1, df2, mse, p, ges, tukey, .. } = a;
                anovas.insert(
                    name.to_string(),
                    AnovaReport {
                        f,
                        df1,
                        df2,
                        mse,
                        p,
                        ges,
                        tukey: tukey.into_iter().collect(),
                        n: groups.iter().map(|g| (g.0.clone(), g.1.len())).collect(),
                    },
                );
            }
            Err(e) => {
                notes.insert(name.to_string(), e.to_string());
            }
        }
    }
    anovas
}

/// The Poisson regression of violations on condition, treatment coding
/// against the reference level; a fit that fails goes to `notes`.
fn poisson_report(data: &Data, levels: &[String], notes: &mut BTreeMap<String, String>) -> Option<PoissonReport> {
    // Poisson regression, treatment coding against the reference.
    let reference = reference_of(levels);
    let others: Vec<&String> = levels.iter().filter(|l| **l != reference).collect();
    let rows: Vec<&Row> = data.rows.iter().filter(|r| r.violations.is_some()).collect();
    let x: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| std::iter::once(1.0).chain(others.iter().map(|o| f64::from(r.condition == **o))).collect())
        .collect();
    let y: Vec<f64> = rows.iter().map(|r| r.violations.expect("filtered")).collect();
    match poisson(&x, &y) {
        Ok(fit) => {
            let coef = |j: usize| {
                let (b, se) = (fit.beta[j], fit.se[j]);
                Coefficient {
                    b,
                    se,
                    z: b / se,
                    p: z_p(b / se),
                    ci_wald: wald(b, se, 0.95),
                    ci_profile: profile_ci(&x, &y, &fit, j, 0.95),
                }
            };
            Some(PoissonReport {
                reference: reference.clone(),
                intercept: coef(0),
                coefficients: others.iter().enumerate().map(|(k, o)| ((*o).clone(), coef(k + 1))).collect(),
                deviance: fit.deviance,
                null_deviance: fit.null_deviance,
                df_residual: y.len() - fit.beta.len(),
            })
        }
        Err(e) => {
            notes.insert("poisson".to_string(), e.to_string());
            None
        }
    }
}

/// Per condition, the sessions of several humans (rows that name a session).
fn sessions(data: &Data, levels: &[String]) -> BTreeMap<String, SessionsSummary> {
    let mut sessions = BTreeMap::new();
    for l in levels {
        let rows: Vec<&Row> = rows_of(data, l).into_iter().filter(|r| r.session_id.is_some()).collect();
        if rows.is_empty() {
            continue;
        }
        let mut per: BTreeMap<&str, Vec<&Row>> = BTreeMap::new();
        for r in &rows {
            per.entry(r.session_id.as_deref().expect("filtered")).or_default().push(r);
        }
        let n = per.len() as f64;
        sessions.insert(
            l.clone(),
            SessionsSummary {
                sessions: per.len(),
                humans: rows.len(),
                human_burgers_per_human: rows.iter().map(|r| r.human_burgers.unwrap_or(0.0)).sum::<f64>()
                    / rows.len() as f64,
                robot_burgers_per_session: per
                    .values()
                    .map(|rs| rs.iter().map(|r| r.robot_burgers.unwrap_or(0.0)).fold(0.0, f64::max))
                    .sum::<f64>()
                    / n,
                violations_per_session: rows.iter().map(|r| r.violations.unwrap_or(0.0)).sum::<f64>() / n,
                sessions_with_a_human_without_burgers: per
                    .values()
                    .filter(|rs| rs.iter().any(|r| r.human_burgers.unwrap_or(0.0) == 0.0))
                    .count(),
            },
        );
    }
    sessions
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn fmt(x: f64, d: usize) -> String {
    if x.is_finite() { format!("{x:.d$}") } else { format!("{x}") }
}

fn p_text(p: f64) -> String {
    if p < 0.001 { "< .001".to_string() } else { format!("= {}", fmt(p, 3)) }
}

/// The human-readable report (Markdown), laid out like Table I and the paper's text.
pub fn markdown(a: &Analysis) -> String {
    let mut s = String::new();
    let levels: Vec<&String> = a.n_per_condition.keys().collect();
    s.push_str("# Study analysis\n\n");
    s.push_str(&format!(
        "Participants kept: {} ({}); excluded: {}.\n\n",
        a.n_per_condition.values().sum::<usize>(),
        a.n_per_condition.iter().map(|(c, n)| format!("{c} {n}")).collect::<Vec<_>>().join(", "),
        a.excluded.len()
    ));
    if a.pilot_skipped > 0 {
        s.push_str(&format!("Pilot sessions skipped: {} (`--include-pilot` keeps them).\n\n", a.pilot_skipped));
    }
    if !a.table1.is_empty() {
        s.push_str("## Table I: mean (SD) per item and condition\n\n| Item |");
        for l in &levels {
            s.push_str(&format!(" {l} |"));
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(levels.len()));
        s.push('\n');
        for item in &a.items {
            let Some(per) = a.table1.get(item) else { continue };
            s.push_str(&format!("| {item} |"));
            for l in &levels {
                match per.get(*l) {
                    Some(m) => s.push_str(&format!(" {} ({}) |", fmt(m.mean, 2), fmt(m.sd, 2))),
                    None => s.push_str(" - |"),
                }
            }
            s.push('\n');
        }
        s.push('\n');
    }
    for (name, an) in &a.anova {
        s.push_str(&format!(
            "## {name}\n\nF({}, {}) = {}, MSE = {}, p {}, generalized eta squared = {}.\n\n| Tukey HSD | diff | q | p adj |\n|---|---|---|---|\n",
            an.df1, an.df2, fmt(an.f, 2), fmt(an.mse, 2), p_text(an.p), fmt(an.ges, 3)
        ));
        for (pair, t) in &an.tukey {
            s.push_str(&format!("| {pair} | {} | {} | {} |\n", fmt(t.diff, 3), fmt(t.q, 3), fmt(t.p_adj, 4)));
        }
        s.push('\n');
    }
    for (name, note) in &a.notes {
        s.push_str(&format!("*{name}: {note}.*\n\n"));
    }
    if let Some(p) = &a.poisson {
        s.push_str(&format!(
            "## Violations: Poisson regression (reference {})\n\n| Condition | b | SE | z | p | 95% CI (profile) | 95% CI (Wald) |\n|---|---|---|---|---|---|---|\n",
            p.reference
        ));
        for (c, k) in std::iter::once((&"(intercept)".to_string(), &p.intercept)).chain(p.coefficients.iter()) {
            s.push_str(&format!(
                "| {c} | {} | {} | {} | {} | [{}, {}] | [{}, {}] |\n",
                fmt(k.b, 3),
                fmt(k.se, 3),
                fmt(k.z, 2),
                fmt(k.p, 4),
                fmt(k.ci_profile[0], 3),
                fmt(k.ci_profile[1], 3),
                fmt(k.ci_wald[0], 3),
                fmt(k.ci_wald[1], 3)
            ));
        }
        s.push_str(&format!(
            "\nResidual deviance {} on {} degrees of freedom (null {}).\n\n",
            fmt(p.deviance, 3),
            p.df_residual,
            fmt(p.null_deviance, 3)
        ));
    }
    s.push_str("## Totals\n\n| Condition | burgers (human + robot) | violations |\n|---|---|---|\n");
    for l in &levels {
        s.push_str(&format!("| {l} | {} | {} |\n", a.burgers_total[*l], a.violations_total[*l]));
    }
    if !a.sessions.is_empty() {
        s.push_str("\n## Sessions of several humans\n\n| Condition | sessions | humans | burgers per human | robot burgers per session | violations per session | sessions with a human without burgers |\n|---|---|---|---|---|---|---|\n");
        for (l, x) in &a.sessions {
            s.push_str(&format!(
                "| {l} | {} | {} | {} | {} | {} | {} |\n",
                x.sessions,
                x.humans,
                fmt(x.human_burgers_per_human, 2),
                fmt(x.robot_burgers_per_session, 2),
                fmt(x.violations_per_session, 2),
                x.sessions_with_a_human_without_burgers
            ));
        }
    }
    if !a.excluded.is_empty() {
        s.push_str("\n## Excluded\n\n");
        for e in &a.excluded {
            s.push_str(&format!("- {}: {}\n", e.participant_id, e.reason));
        }
    }
    s
}
