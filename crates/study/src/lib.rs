//! A study's domain, without HTTP or SQL: the study file (which scenario,
//! which conditions, how long, rooms, where participants go at the end), the
//! questionnaire and the validation of answers, the records the store reads
//! and writes with the rules of their status, random keys and the clock.
//!
//! The study server (`server`), its storage (`store`) and the load generator
//! build on this crate; it knows nothing of axum or SQL.
//!
//! ```
//! let src = "id = \"pilot\"\ntitle = \"A pilot\"\nscenario = \"burger-study\"\n\
//!            conditions = [\"no-advice\", \"least-limiting\"]\nduration_s = 120\n\
//!            consent = \"I agree.\"\n";
//! let study = study::parse_study(src, std::path::Path::new(".")).unwrap();
//! assert_eq!(study.conditions.len(), 2);
//! // Answers as the questionnaire page sends them.
//! let answers = study::questionnaire::example_answers(4, 2);
//! assert!(study.questionnaire.validate(&answers).is_ok());
//! ```

pub mod answer;
pub mod batch;
pub mod codes;
pub mod comprehension;
pub mod consent;
pub mod file;
pub mod ids;
pub mod language;
pub mod localized;
pub mod outcome;
pub mod proxies;
pub mod questionnaire;
pub mod rows;
pub mod sound_check;
pub mod translations;

pub use file::{BonusRule, Completion, RoomRules, Study, check_base_path, parse_study};
