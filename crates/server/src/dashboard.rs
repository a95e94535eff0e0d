//! The researcher's live view: the funnel per condition (how many reached
//! each stage of the flow, where they left, the median time per stage),
//! the sessions page by page with filters, and the paper's analysis of the
//! finished, non-pilot sessions so far (`crates/analysis`), plots inline.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Query, State};
use kitchen::Condition;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::app::AppState;
use crate::auth::Researcher;
use crate::error::AppError;
use crate::export::{session_record, study_session_columns};
use store::{SessionFilter, StageTimes};
use study::outcome::Outcome;

/// The stages of the flow, in order.
pub const STAGES: [&str; 5] = ["consented", "started", "played", "answered", "completed"];

/// The median of `xs` (sorted here); `None` when empty.
fn median(xs: &mut [f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    Some(if n % 2 == 1 { xs[n / 2] } else { (xs[n / 2 - 1] + xs[n / 2]) / 2.0 })
}

/// The funnel of one condition's sessions: the count at each stage, and the
/// median seconds from each stage to the next (over sessions that reached
/// both with their times recorded).
pub fn funnel(sessions: &[&StageTimes]) -> Value {
    // A room's participant holds no lines of its own: its room's start time marks the game's start.
    let reached = |s: &StageTimes| -> [bool; 5] {
        [true, s.started || s.started_ms.is_some(), s.ended, s.answered, s.finished_ms.is_some()]
    };
    let times = |s: &StageTimes| -> [Option<i64>; 5] {
        [Some(s.created_ms), s.started_ms, s.ended_ms, s.answers_ms, s.finished_ms]
    };
    let mut counts = [0u32; 5];
    let mut spans: [Vec<f64>; 4] = Default::default();
    for s in sessions {
        let r = reached(s);
        for (k, c) in counts.iter_mut().enumerate() {
            *c += u32::from(r[k]);
        }
        let t = times(s);
        for k in 0..4 {
            if let (Some(a), Some(b)) = (t[k], t[k + 1]) {
                spans[k].push((b - a) as f64 / 1000.0);
            }
        }
    }
    let stages: Vec<Value> = (0..5)
        .map(|k| {
            let left = if k + 1 < 5 { counts[k] - counts[k + 1].min(counts[k]) } else { 0 };
            json!({
                "stage": STAGES[k],
                "count": counts[k],
                "left_here": left,
                "median_s_to_next": if k < 4 { median(&mut spans[k]) } else { None },
            })
        })
        .collect();
    // How the sessions ended (declined consents have no session: the study's count is added to "all").
    let mut ended = serde_json::Map::new();
    for o in study::outcome::Outcome::ALL {
        let n = sessions
            .iter()
            .filter(|s| match o {
                Outcome::Finished => s.finished_ms.is_some() && s.outcome.is_none(),
                other => s.outcome == Some(other),
            })
            .count();
        ended.insert(o.name().to_string(), n.into());
    }
    let checked = json!({
        "passed": sessions.iter().filter(|s| s.check_passed == Some(true)).count(),
        "failed": sessions.iter().filter(|s| s.check_passed == Some(false)).count(),
    });
    json!({ "sessions": counts[0], "stages": stages, "outcomes": ended, "check": checked })
}

/// `GET /api/researcher/funnel`: the funnel per condition and in all
/// (pilot sessions not included). The page polls it.
pub async fn get_funnel(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Json<Value>, AppError> {
    let st = &state.study;
    let all = state.store.stage_times(&st.id).await?;
    let mut by = serde_json::Map::new();
    for &c in &st.conditions {
        let mine: Vec<&StageTimes> = all.iter().filter(|s| s.condition == c).collect();
        by.insert(c.name().to_string(), funnel(&mine));
    }
    let everyone: Vec<&StageTimes> = all.iter().collect();
    let mut total = funnel(&everyone);
    let declined = state.store.declines(&st.id).await?.iter().filter(|d| !d.pilot).count();
    total["outcomes"]["declined"] = declined.into();
    Ok(Json(json!({
        "conditions": by,
        "all": total,
        "check": st.questionnaire.comprehension.is_some(),
        "now_ms": study::ids::now_ms(),
    })))
}

/// Query of the sessions page.
#[derive(Debug, Deserialize)]
pub struct PageQuery {
    /// Rows to skip.
    pub offset: Option<u32>,
    /// Rows (at most 500; default 50).
    pub limit: Option<u32>,
    /// Only this condition.
    pub condition: Option<String>,
    /// Only this status.
    pub status: Option<String>,
    /// `true`: only pilot sessions; `false`: none.
    pub pilot: Option<bool>,
}

/// `GET /api/researcher/sessions`: one page of the sessions, newest first.
pub async fn get_sessions(
    State(state): State<Arc<AppState>>,
    Query(q): Query<PageQuery>,
    _: Researcher,
) -> Result<Json<Value>, AppError> {
    let st = &state.study;
    let condition = match q.condition.as_deref().filter(|c| !c.is_empty()) {
        None => None,
        Some(c) => Some(
            c.parse::<Condition>()
                .map_err(|e| AppError::invalid(e.to_string()).with(json!({ "field": "condition" })))?,
        ),
    };
    let status = match q.status.as_deref().filter(|s| !s.is_empty()) {
        None => None,
        Some(s) => Some(
            s.parse::<store::SessionStatus>().map_err(|e| AppError::invalid(e).with(json!({ "field": "status" })))?,
        ),
    };
    let cutoff = st.abandoned_before(study::ids::now_ms());
    let limit = q.limit.unwrap_or(50).clamp(1, 500);
    let offset = q.offset.unwrap_or(0);
    let filter = SessionFilter { condition, status, pilot: q.pilot, abandoned_before_ms: cutoff, offset, limit };
    let (total, rows) = state.store.sessions_page(&st.id, filter).await?;
    let versions = state.store.scenario_versions(&st.id).await?;
    let rows: Vec<Value> = rows
        .iter()
        .map(|r| {
            json!({
                "session": r.session,
                "participant_id": r.participant_id,
                "condition": r.condition.name(),
                "tables_hash": r.tables_hash,
                "version": versions.iter().find(|v| v.tables_hash == r.tables_hash).map(|v| v.number),
                "status": r.status(cutoff),
                "started": r.created_iso8601(),
                "steps": r.progress.steps,
                "violations": r.progress.violations,
                "lines": r.stored,
                "pilot": r.pilot,
            })
        })
        .collect();
    Ok(Json(json!({ "total": total, "offset": offset, "limit": limit, "sessions": rows })))
}

/// `GET /api/researcher/versions/{number}`: one version of the study's
/// scenario: its row and its text (`scenario_toml`), which `adviser synth`
/// and `adviser replay --scenario` take as they are.
pub async fn get_version(
    State(state): State<Arc<AppState>>,
    axum::extract::Path(number): axum::extract::Path<u32>,
    _: Researcher,
) -> Result<Json<Value>, AppError> {
    let rows = state.store.scenario_versions(&state.study.id).await?;
    let v = rows.into_iter().find(|v| v.number == number).ok_or_else(|| {
        AppError::new(crate::error::ErrorCode::NotFound, format!("the study has no version {number}"))
    })?;
    Ok(Json(json!({
        "number": v.number,
        "scenario": v.scenario,
        "tables_hash": v.tables_hash,
        "origin": v.origin.name(),
        "recorded": study::rows::iso8601(v.recorded_ms),
        "current_since": study::rows::iso8601(v.current_ms),
        "current": v.tables_hash == state.versions.current().hash(),
        "scenario_toml": v.scenario_toml,
    })))
}

/// `GET /api/researcher/analysis`: the paper's statistics on the finished,
/// non-pilot sessions so far: the report (HTML, from the same Markdown as
/// `adviser analyze`), every number (`analysis`) and the plots as SVG.
pub async fn get_analysis(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Json<Value>, AppError> {
    let st = Arc::clone(&state);
    let cutoff = state.study.abandoned_before(study::ids::now_ms());
    let csv = state
        .store
        .snapshot(move |db| {
            let mut w = csv::Writer::from_writer(Vec::new());
            w.write_record(study_session_columns(&st.study)).map_err(std::io::Error::other)?;
            let mut n = 0u32;
            db.for_each_session(&st.study.id, |row| {
                if row.finished_ms.is_some() && !row.pilot {
                    n += 1;
                    let _ = w.write_record(session_record(&st, &row, cutoff));
                }
                true
            })?;
            Ok((w.into_inner().map_err(|e| std::io::Error::other(e.to_string()))?, n))
        })
        .await?;
    let (csv, finished) = csv;
    let scales = rating_scales(&state.study.questionnaire);
    let out = tokio::task::spawn_blocking(move || -> Value {
        let opts = analysis::Options { scales, ..analysis::Options::default() };
        let data = match analysis::read_csv(csv.as_slice(), &opts) {
            Ok(d) => d,
            Err(e) => return json!({ "finished": finished, "ready": false, "message": e.to_string() }),
        };
        let a = match analysis::analyze(&data) {
            Ok(a) => a,
            Err(e) => return json!({ "finished": finished, "ready": false, "message": e.to_string() }),
        };
        let mut html = String::new();
        pulldown_cmark::html::push_html(
            &mut html,
            pulldown_cmark::Parser::new_ext(&analysis::markdown(&a), pulldown_cmark::Options::ENABLE_TABLES).map(|e| {
                match e {
                    pulldown_cmark::Event::Html(t) | pulldown_cmark::Event::InlineHtml(t) => {
                        pulldown_cmark::Event::Text(t)
                    }
                    e => e,
                }
            }),
        );
        let plots: Vec<Value> = match analysis::plot::svg_plots(&data) {
            Ok(p) => p.into_iter().map(|(name, svg)| json!({ "name": name, "svg": svg })).collect(),
            Err(e) => vec![json!({ "name": "error", "message": e.to_string() })],
        };
        json!({ "finished": finished, "ready": true, "report_html": html, "analysis": a, "plots": plots })
    })
    .await
    .map_err(AppError::internal)?;
    Ok(Json(out))
}

/// The questionnaire's rating items as the analysis takes them: its
/// semantic-differential and Likert items that are no check, each with its
/// points and pole words; `None` for the paper's questionnaire (the
/// paper's items and composites).
pub fn rating_scales(q: &study::questionnaire::Questionnaire) -> Option<Vec<analysis::Scale>> {
    let scales: Vec<analysis::Scale> = q
        .items()
        .filter(|i| i.check.is_none())
        .filter_map(|i| match &i.kind {
            study::questionnaire::Kind::Scale { points, low, high, .. } => {
                Some(analysis::Scale { id: i.id.clone(), points: *points, low: low.clone(), high: high.clone() })
            }
            _ => None,
        })
        .collect();
    (scales != analysis::Scale::paper()).then_some(scales)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(
        created: i64,
        started: Option<i64>,
        ended: Option<i64>,
        answers: Option<i64>,
        finished: Option<i64>,
    ) -> StageTimes {
        StageTimes {
            condition: Condition::NextMove,
            created_ms: created,
            started_ms: started,
            ended_ms: ended,
            answers_ms: answers,
            finished_ms: finished,
            started: started.is_some(),
            ended: ended.is_some(),
            answered: answers.is_some(),
            outcome: None,
            check_passed: None,
        }
    }

    #[test]
    fn the_funnel_counts_each_stage_where_people_left_and_median_times() {
        let all = [
            s(0, Some(10_000), Some(130_000), Some(200_000), Some(201_000)),
            s(0, Some(30_000), Some(150_000), Some(260_000), Some(262_000)),
            s(0, Some(20_000), Some(140_000), None, None),
            s(0, Some(5_000), None, None, None),
            s(0, None, None, None, None),
        ];
        let refs: Vec<&StageTimes> = all.iter().collect();
        let f = funnel(&refs);
        let counts: Vec<u64> = f["stages"].as_array().unwrap().iter().map(|s| s["count"].as_u64().unwrap()).collect();
        assert_eq!(counts, [5, 4, 3, 2, 2]);
        let left: Vec<u64> = f["stages"].as_array().unwrap().iter().map(|s| s["left_here"].as_u64().unwrap()).collect();
        assert_eq!(left, [1, 1, 1, 0, 0]);
        // consent -> start: 5, 10, 20, 30 s -> median 15; game: 120, 120, 120 -> 120; questionnaire: 70, 110 -> 90; code: 1, 2 -> 1.5.
        let med: Vec<Option<f64>> =
            f["stages"].as_array().unwrap().iter().map(|s| s["median_s_to_next"].as_f64()).collect();
        assert_eq!(med, [Some(15.0), Some(120.0), Some(90.0), Some(1.5), None]);
        assert_eq!(f["outcomes"]["finished"], 2);
    }

    #[test]
    fn the_funnel_counts_each_outcome_and_the_check() {
        let failed = StageTimes {
            outcome: Some(Outcome::FailedCheck),
            check_passed: Some(false),
            ..s(0, None, None, None, None)
        };
        let lost = StageTimes {
            outcome: Some(Outcome::PartnerLost),
            check_passed: Some(true),
            ..s(0, Some(1), Some(2), Some(3), Some(4))
        };
        let timed = StageTimes { outcome: Some(Outcome::TimedOut), ..s(0, Some(1), None, None, None) };
        let done = StageTimes { check_passed: Some(true), ..s(0, Some(1), Some(2), Some(3), Some(4)) };
        let all = [failed, lost, timed, done];
        let f = funnel(&all.iter().collect::<Vec<_>>());
        let o = &f["outcomes"];
        assert_eq!(
            [&o["finished"], &o["partner-lost"], &o["failed-check"], &o["timed-out"], &o["declined"]],
            [1, 1, 1, 1, 0]
        );
        assert_eq!((f["check"]["passed"].as_u64(), f["check"]["failed"].as_u64()), (Some(2), Some(1)));
    }
}
