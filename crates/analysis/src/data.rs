//! The per-participant CSV: its columns, reading and checking it, and which
//! participants the analysis excludes.

use std::collections::BTreeMap;

/// The Likert items of the questionnaire (1-5), in Table I order.
pub const ITEMS: [&str; 11] = [
    "IncompetentCompetent",
    "IgnorantKnowledgeable",
    "IrresponsibleResponsible",
    "UnintelligentIntelligent",
    "FoolishSensible",
    "AnxiousRelaxed",
    "AgitatedCalm",
    "QuiescentSurprised",
    "UnpredictablePredictable",
    "IncompliantCompliant",
    "UnrestrictiveRestrictive",
];

pub(crate) const INTELLIGENCE: [&str; 5] = [
    "IncompetentCompetent",
    "IgnorantKnowledgeable",
    "IrresponsibleResponsible",
    "UnintelligentIntelligent",
    "FoolishSensible",
];

/// The `status` values (of the study server's `sessions.csv`) whose rows
/// are left out: the participant failed the comprehension check, could not
/// hear the sound check, ran out of
/// time, lost the partner of a room, or the room's game could not go on.
pub const ENDED_OUT: [&str; 5] = ["failed-check", "cannot-take-part", "timed-out", "partner-lost", "room-failed"];

/// Columns every input must have.
pub const REQUIRED: [&str; 6] =
    ["participant_id", "adviser_mode", "steps_taken", "safety_violated", "human_burgers", "robot_burgers"];

/// A rating item of a questionnaire: its column, its points, its pole words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scale {
    /// The CSV column.
    pub id: String,
    /// Answers run from 1 to this.
    pub points: u8,
    /// The word at 1.
    pub low: String,
    /// The word at `points`.
    pub high: String,
}

impl Scale {
    /// The paper's items (five points, poles from the column's two words).
    pub fn paper() -> Vec<Scale> {
        ITEMS
            .iter()
            .map(|id| {
                let split =
                    id.char_indices().skip(1).find(|(_, c)| c.is_ascii_uppercase()).map_or(id.len(), |(i, _)| i);
                Scale { id: id.to_string(), points: 5, low: id[..split].to_string(), high: id[split..].to_string() }
            })
            .collect()
    }

    /// `low – high`, the item's label in tables and plots.
    pub fn label(&self) -> String {
        format!("{} \u{2013} {}", self.low, self.high)
    }
}

/// Reading options.
#[derive(Clone, Debug)]
pub struct Options {
    /// Keep participants with more than this many steps (the paper: 5).
    pub min_steps: f64,
    /// Keep rows whose `pilot` column is true (default: skip them).
    pub include_pilot: bool,
    /// The questionnaire's rating items (semantic differential and Likert),
    /// in order; `None`: the paper's eleven.
    pub scales: Option<Vec<Scale>>,
}

impl Default for Options {
    fn default() -> Options {
        Options { min_steps: 5.0, include_pilot: false, scales: None }
    }
}

/// One participant's row.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Participant id.
    pub participant_id: String,
    /// Condition as written in the data.
    pub condition: String,
    /// Steps taken (`None` without game data).
    pub steps: Option<f64>,
    /// Violations.
    pub violations: Option<f64>,
    /// Human burgers.
    pub human_burgers: Option<f64>,
    /// Robot burgers.
    pub robot_burgers: Option<f64>,
    /// Likert answers by item (missing items absent).
    pub items: BTreeMap<String, f64>,
    /// With several humans per session: the session (rows of one session
    /// share the robot, whose burgers count once per session).
    pub session_id: Option<String>,
    /// With several humans per session: the human's number in it (from 1).
    pub human: Option<u32>,
}

/// Data ready for analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Data {
    /// Kept rows.
    pub rows: Vec<Row>,
    /// Excluded rows: (participant id, reason).
    pub excluded: Vec<(String, String)>,
    /// Rating items present as columns.
    pub items: Vec<String>,
    /// Those items' scales, in the same order.
    pub scales: Vec<Scale>,
    /// Whether the items are the paper's (its composites are computed).
    pub paper_items: bool,
    /// Pilot rows skipped (a `pilot` column true, without `include_pilot`).
    pub pilot_skipped: usize,
}

/// Why the data cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// A CSV-level problem.
    #[error("{0}")]
    Csv(#[from] csv::Error),
    /// A required column is missing.
    #[error("missing column `{0}` (required: {req})", req = REQUIRED.join(", "))]
    MissingColumn(String),
    /// A cell that should be a number.
    #[error("line {line}, column `{column}`: `{value}` is not a number")]
    NotNumber {
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The cell.
        value: String,
    },
    /// A rating outside its scale.
    #[error("line {line}, column `{column}`: {value} is not a rating from 1 to {points}")]
    NotLikert {
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The value.
        value: f64,
        /// The scale's points.
        points: u8,
    },
    /// An unknown or empty condition.
    #[error(
        "line {line}: condition `{value}` is not one of LeastLimiting, NextMove, None, Text, Light, Sound (or least-limiting, next-move, no-advice, text, light, sound), or Central (simulated several humans)"
    )]
    BadCondition {
        /// 1-based line.
        line: u64,
        /// The cell.
        value: String,
    },
    /// Nothing to analyse.
    #[error("after exclusion {0} condition(s) remain; the analysis compares at least two")]
    TooFewConditions(usize),
}

fn condition_ok(c: &str) -> bool {
    // `Central`: the simulated baseline of several humans (the unsplit joint
    // assumption followed by one controller of all humans).
    [
        "LeastLimiting",
        "NextMove",
        "None",
        "Text",
        "Light",
        "Sound",
        "Central",
        "least-limiting",
        "next-move",
        "no-advice",
        "text",
        "light",
        "sound",
    ]
    .contains(&c)
}

/// Read a per-participant CSV (ours or the original study's layout) and apply the exclusion rule.
pub fn read_csv(reader: impl std::io::Read, opts: &Options) -> Result<Data, DataError> {
    let mut r = csv::ReaderBuilder::new().flexible(false).from_reader(reader);
    let headers = r.headers()?.clone();
    let col = |name: &str| headers.iter().position(|h| h.trim() == name);
    let mut idx = BTreeMap::new();
    for name in REQUIRED {
        idx.insert(name, col(name).ok_or_else(|| DataError::MissingColumn(name.to_string()))?);
    }
    // The paper's questionnaire, given as a file, is analysed as the paper's.
    let paper_items = opts.scales.as_ref().is_none_or(|s| *s == Scale::paper());
    let scales: Vec<Scale> =
        opts.scales.clone().unwrap_or_else(Scale::paper).into_iter().filter(|s| col(&s.id).is_some()).collect();
    let items: Vec<String> = scales.iter().map(|s| s.id.clone()).collect();
    let pilot_col = col("pilot");
    let status_col = col("status");
    let session_col = col("session_id");
    let human_col = col("human");
    let mut pilot_skipped = 0;
    let mut rows = Vec::new();
    let mut excluded = Vec::new();
    for rec in r.records() {
        let rec = rec?;
        let line = rec.position().map_or(0, |p| p.line());
        let cell = |c: usize| rec.get(c).unwrap_or("").trim();
        let num = |name: &str, c: usize| -> Result<Option<f64>, DataError> {
            let v = cell(c);
            if v.is_empty() || v == "NA" || v.eq_ignore_ascii_case("nan") {
                return Ok(None);
            }
            v.parse::<f64>().map(Some).map_err(|_| DataError::NotNumber {
                line,
                column: name.to_string(),
                value: v.to_string(),
            })
        };
        if let Some(c) = pilot_col {
            let v = cell(c);
            let pilot = match v {
                "" | "False" | "false" | "0" | "FALSE" => false,
                "True" | "true" | "1" | "TRUE" => true,
                other => {
                    return Err(DataError::NotNumber {
                        line,
                        column: "pilot".into(),
                        value: format!("{other} (not True or False)"),
                    });
                }
            };
            if pilot && !opts.include_pilot {
                pilot_skipped += 1;
                continue;
            }
        }
        let pid = cell(idx["participant_id"]).to_string();
        // Sessions that ended without their game counting: the study server's outcomes.
        if let Some(st) = status_col.map(cell).filter(|s| ENDED_OUT.contains(s)) {
            excluded.push((pid, format!("status {st}")));
            continue;
        }
        let condition = cell(idx["adviser_mode"]).to_string();
        let no_game = cell(idx["steps_taken"]).is_empty() || cell(idx["steps_taken"]) == "NA";
        if no_game && condition.is_empty() {
            excluded.push((pid, "no game data".to_string()));
            continue;
        }
        if !condition_ok(&condition) {
            return Err(DataError::BadCondition { line, value: condition });
        }
        let count = |name: &str| -> Result<Option<f64>, DataError> {
            let v = num(name, idx[name])?;
            match v {
                Some(x) if x < 0.0 || x.fract() != 0.0 => {
                    Err(DataError::NotNumber { line, column: name.to_string(), value: format!("{x} (not a count)") })
                }
                _ => Ok(v),
            }
        };
        let steps = count("steps_taken")?;
        let mut row = Row {
            participant_id: pid.clone(),
            condition,
            steps,
            violations: count("safety_violated")?,
            human_burgers: count("human_burgers")?,
            robot_burgers: count("robot_burgers")?,
            items: BTreeMap::new(),
            session_id: session_col.map(|c| cell(c).to_string()).filter(|v| !v.is_empty()),
            human: match human_col.map(cell).filter(|v| !v.is_empty()) {
                None => None,
                Some(v) => Some(v.parse::<u32>().ok().filter(|&h| h >= 1).ok_or_else(|| DataError::NotNumber {
                    line,
                    column: "human".into(),
                    value: format!("{v} (not a human's number from 1)"),
                })?),
            },
        };
        for sc in &scales {
            if let Some(v) = num(&sc.id, col(&sc.id).expect("present"))? {
                if !(1.0..=sc.points as f64).contains(&v) {
                    return Err(DataError::NotLikert { line, column: sc.id.clone(), value: v, points: sc.points });
                }
                row.items.insert(sc.id.clone(), v);
            }
        }
        match steps {
            None => excluded.push((pid, "no game data".to_string())),
            Some(s) if s <= opts.min_steps => {
                excluded.push((pid, format!("{s} steps (at most {} are excluded)", opts.min_steps)))
            }
            Some(_) => rows.push(row),
        }
    }
    let conds: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.condition.as_str()).collect();
    if conds.len() < 2 {
        return Err(DataError::TooFewConditions(conds.len()));
    }
    Ok(Data { rows, excluded, items, scales, paper_items, pilot_skipped })
}
