//! The studio's synthesis in the page: a researcher's scenario (TOML, as
//! `adviser synth` reads it) synthesized where they edit it, with the same
//! tables (byte for byte) and the same messages (`FILE:LINE:COL` and a
//! caret) as the command line, a formula checked on its own while it is
//! typed, the advice previewed step by step with the assumption behind it,
//! and a play-test whose log `adviser replay` replays. This crate is compiled to a wasm of its own (`cargo xtask web`
//! puts it in `studio/`); the participant's page never loads it.
//!
//! ```
//! let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml")).unwrap();
//! let mut t = 0.0;
//! let report = studio::synthesize_report(&src, "burger-study.toml", studio::MAX_STATES, &mut || { t += 1.0; t });
//! assert_eq!(report["ok"], true);
//! let tables = report["tables"].as_str().unwrap();
//! assert!(tables.starts_with('{'));
//! let bad = studio::check_formula("F (a && ");
//! assert_eq!(bad["ok"], false);
//! ```

pub mod draft;
pub mod play;
pub mod preview;
mod report;
#[cfg(target_arch = "wasm32")]
mod web;

pub use self::report::{MAX_STATES, check_formula, draft_report, ingredient_icon, synthesize_report};
