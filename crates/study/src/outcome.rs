//! How a participant's part in a study ends: finished, declined consent,
//! failed the comprehension check, could not hear the sound check, partner
//! lost (rooms) or timed out; each with its own completion code or redirect
//! from the study file.
//!
//! **Invariant:** an [`Outcome`]'s name never changes once shipped (it is
//! stored, exported and named in study files).

/// How a session ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Outcome {
    /// Played, answered the questionnaire, got the completion code.
    Finished,
    /// Did not agree on the consent page (no session: a row of its own).
    Declined,
    /// Used up the comprehension check's tries.
    FailedCheck,
    /// Could not hear the sound check (the `sound` condition's): the
    /// participant cannot take part.
    CannotTakePart,
    /// Finished, but a partner in the room left and a bot took the seat.
    PartnerLost,
    /// Passed the study's `time_limit_s` before finishing.
    TimedOut,
    /// The room's stored log did not replay, so its game could not go on
    /// (the server's failure, not the participant's).
    RoomFailed,
}

impl Outcome {
    /// Every outcome, in the order the researcher's page lists them.
    pub const ALL: [Outcome; 7] = [
        Outcome::Finished,
        Outcome::PartnerLost,
        Outcome::Declined,
        Outcome::FailedCheck,
        Outcome::CannotTakePart,
        Outcome::TimedOut,
        Outcome::RoomFailed,
    ];

    /// Its name (`failed-check`, ...): stored, exported and the study file's key.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Declined => "declined",
            Outcome::FailedCheck => "failed-check",
            Outcome::CannotTakePart => "cannot-take-part",
            Outcome::PartnerLost => "partner-lost",
            Outcome::TimedOut => "timed-out",
            Outcome::RoomFailed => "room-failed",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Outcome {
    type Err = String;

    fn from_str(s: &str) -> Result<Outcome, String> {
        Outcome::ALL.into_iter().find(|o| o.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Outcome::ALL.iter().map(|o| o.name()).collect();
            format!("unknown outcome `{s}`; expected one of: {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_distinct() {
        for o in Outcome::ALL {
            assert_eq!(o.name().parse::<Outcome>(), Ok(o));
        }
        let mut names: Vec<&str> = Outcome::ALL.iter().map(|o| o.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Outcome::ALL.len());
        assert!("done".parse::<Outcome>().unwrap_err().contains("failed-check"));
    }
}
