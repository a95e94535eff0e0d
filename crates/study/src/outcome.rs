//! How a participant's part in a study ends: finished, declined consent,
//! failed the comprehension check, partner lost (rooms) or timed out; each
//! with its own completion code or redirect from the study file.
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
    pub const ALL: [Outcome; 6] = [
        Outcome::Finished,
        Outcome::PartnerLost,
        Outcome::Declined,
        Outcome::FailedCheck,
        Outcome::TimedOut,
        Outcome::RoomFailed,
    ];

    /// Its name (`failed-check`, ...): stored, exported and the study file's key.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Declined => "declined",
            Outcome::FailedCheck => "failed-check",
            Outcome::PartnerLost => "partner-lost",
            Outcome::TimedOut => "timed-out",
            Outcome::RoomFailed => "room-failed",
        }
    }

    /// What the participant's page says above the code.
    pub fn message(self) -> &'static str {
        match self {
            Outcome::Finished => "Thank you for taking part!",
            Outcome::Declined => "You did not agree to take part, so the study ends here. Thank you for your time.",
            Outcome::FailedCheck => {
                "The answers to the questions about the game were not right, so the study ends here. Thank you for \
                 your time."
            }
            Outcome::PartnerLost => "Your partner left the game; a simulated partner took their place. Thank you!",
            Outcome::TimedOut => "The time for this study is over, so it ends here. Thank you for your time.",
            Outcome::RoomFailed => {
                "Something went wrong with the game on our side, so the study ends here. We are sorry, and thank you \
                 for your time."
            }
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
