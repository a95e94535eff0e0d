//! The statistics of the paper's user study (Sec. IV-C) from a
//! per-participant CSV: exclusion, Table I, the perceived-safety and
//! perceived-intelligence composites, one-way ANOVAs with generalized eta
//! squared and Tukey-Kramer comparisons (exact studentized range, as R's
//! `ptukey`), and a Poisson regression of violations on condition with Wald
//! and profile-likelihood intervals.
//!
//! ```
//! let csv = "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers\n\
//!            1,LeastLimiting,50,0,3,4\n2,LeastLimiting,60,1,2,4\n3,NextMove,70,4,1,2\n\
//!            4,NextMove,40,6,0,1\n5,None,3,0,0,0\n6,None,55,2,2,3\n7,None,65,3,1,3\n";
//! let data = analysis::read_csv(csv.as_bytes(), &analysis::Options::default()).unwrap();
//! let out = analysis::analyze(&data).unwrap();
//! assert_eq!(out.excluded.len(), 1); // participant 5 took only 3 steps
//! assert_eq!(out.violations_total["NextMove"], 10);
//! ```

pub mod data;
pub mod plot;
pub mod ptukey;
pub mod report;
pub mod stats;

pub use data::{Data, DataError, ITEMS, Options, REQUIRED, Row, Scale, read_csv};
pub use report::{Analysis, AnovaReport, Coefficient, Excluded, PoissonReport, SessionsSummary, analyze, markdown};
