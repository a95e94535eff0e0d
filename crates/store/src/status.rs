//! The rule of [`SessionStatus`] in SQL, one text for both backends: a
//! session's status from its columns, with the idle cut-off as the
//! backend's placeholder (`?3`, `$C`). Booleans are written `= TRUE` and
//! `= FALSE`, which SQLite (integers) and PostgreSQL (booleans) both read.

use study::rows::SessionStatus;

/// The `WHERE` clause of the sessions of `status`; `cutoff` is the
/// placeholder of the idle cut-off (`abandoned_before_ms`).
pub(crate) fn status_clause(status: SessionStatus, cutoff: &str) -> String {
    let active = format!("outcome IS NULL AND finished_ms IS NULL AND last_seen_ms >= {cutoff}");
    match status {
        SessionStatus::Finished => "outcome IS NULL AND finished_ms IS NOT NULL".to_string(),
        SessionStatus::PartnerLost => "outcome = 'partner-lost'".to_string(),
        SessionStatus::FailedCheck => "outcome = 'failed-check'".to_string(),
        SessionStatus::CannotTakePart => "outcome = 'cannot-take-part'".to_string(),
        SessionStatus::TimedOut => "outcome = 'timed-out'".to_string(),
        SessionStatus::RoomFailed => "outcome = 'room-failed'".to_string(),
        SessionStatus::Abandoned => format!("outcome IS NULL AND finished_ms IS NULL AND last_seen_ms < {cutoff}"),
        SessionStatus::Questionnaire => format!("{active} AND ended = TRUE"),
        SessionStatus::Playing => format!("{active} AND ended = FALSE AND (stored > 0 OR started_ms IS NOT NULL)"),
        SessionStatus::Consented => format!("{active} AND ended = FALSE AND stored = 0 AND started_ms IS NULL"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clause and `SessionRow::session_status` agree on every
    /// combination of the columns the rule reads (checked in SQLite).
    #[test]
    fn the_sql_rule_is_the_rows_rule() {
        let conn = rusqlite::Connection::open_in_memory().unwrap();
        conn.execute_batch(
            "CREATE TABLE sessions (id INTEGER PRIMARY KEY, finished_ms INTEGER, last_seen_ms INTEGER NOT NULL, \
             ended INTEGER NOT NULL, stored INTEGER NOT NULL, started_ms INTEGER, outcome TEXT)",
        )
        .unwrap();
        let mut rows = Vec::new();
        for finished in [None, Some(5)] {
            for last_seen in [10i64, 30] {
                for ended in [false, true] {
                    for stored in [0u32, 3] {
                        for started in [None, Some(7)] {
                            for outcome in [
                                None,
                                Some("failed-check"),
                                Some("cannot-take-part"),
                                Some("timed-out"),
                                Some("partner-lost"),
                                Some("room-failed"),
                            ] {
                                rows.push((finished, last_seen, ended, stored, started, outcome));
                            }
                        }
                    }
                }
            }
        }
        for (i, r) in rows.iter().enumerate() {
            conn.execute(
                "INSERT INTO sessions VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                rusqlite::params![i as i64, r.0, r.1, r.2, r.3, r.4, r.5],
            )
            .unwrap();
        }
        let cutoff = 20i64;
        for status in SessionStatus::ALL {
            let sql = format!("SELECT id FROM sessions WHERE {} AND ?1 = ?1 ORDER BY id", status_clause(status, "?1"));
            let got: Vec<i64> = conn
                .prepare(&sql)
                .unwrap()
                .query_map([cutoff], |r| r.get(0))
                .unwrap()
                .collect::<Result<_, _>>()
                .unwrap();
            let want: Vec<i64> = rows
                .iter()
                .enumerate()
                .filter(|(_, r)| {
                    let row = study::rows::SessionRow {
                        finished_ms: r.0,
                        last_seen_ms: r.1,
                        ended: r.2,
                        stored: r.3,
                        started_ms: r.4,
                        outcome: r.5.map(|o| o.parse().unwrap()),
                        ..example_row()
                    };
                    row.session_status(cutoff) == status
                })
                .map(|(i, _)| i as i64)
                .collect();
            assert_eq!(got, want, "{status:?}");
        }
    }

    fn example_row() -> study::rows::SessionRow {
        study::rows::SessionRow {
            id: 0,
            session: String::new(),
            study: String::new(),
            participant_id: String::new(),
            platform_study_id: None,
            platform_session_id: None,
            condition: kitchen::Condition::NoAdvice,
            seed: 0,
            scenario: String::new(),
            tables_hash: String::new(),
            duration_s: 0,
            user_agent: String::new(),
            created_ms: 0,
            last_seen_ms: 0,
            stored: 0,
            ended: false,
            progress: Default::default(),
            answers: None,
            answers_ms: None,
            finished_ms: None,
            completion_code: None,
            pilot: false,
            started_ms: None,
            ended_ms: None,
            outcome: None,
            outcome_ms: None,
            check: None,
            sound: None,
            language: Default::default(),
        }
    }
}
