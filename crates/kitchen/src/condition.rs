//! Study conditions and session options.

use serde::{Deserialize, Serialize};

/// The advice condition of a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Condition {
    /// Safety (red cross) and fairness (green arrow) advice: `least-limiting`.
    #[serde(rename = "least-limiting")]
    LeastLimiting,
    /// The next move to make (black arrow): `next-move`.
    #[serde(rename = "next-move")]
    NextMove,
    /// No advice shown: `no-advice`.
    #[serde(rename = "no-advice")]
    NoAdvice,
    /// The least-limiting advice at the same moments, counted the same way,
    /// in words instead of pictograms: `text`.
    #[serde(rename = "text")]
    Text,
    /// The least-limiting advice at the same moments, counted the same way,
    /// as light: forbidden trays glow steadily in one colour, the tray to
    /// help at pulses in another, and the robot's lamp shows its state:
    /// `light`.
    #[serde(rename = "light")]
    Light,
    /// The least-limiting advice as earcons: a warning tone, panned towards
    /// the tray, whenever the human's next move could enter a forbidden tray,
    /// and a two-note call while the robot asks for help; silence otherwise:
    /// `sound`.
    #[serde(rename = "sound")]
    Sound,
}

impl Condition {
    /// All conditions: the paper's three in its order, then advice in
    /// words, by light and by sound.
    pub const ALL: [Condition; 6] = [
        Condition::LeastLimiting,
        Condition::NextMove,
        Condition::NoAdvice,
        Condition::Text,
        Condition::Light,
        Condition::Sound,
    ];

    /// The names of [`Condition::ALL`], comma-separated (for messages).
    pub const NAMES: &'static str = "least-limiting, next-move, no-advice, text, light, sound";

    /// The name used in URLs, the CLI and logs.
    pub fn name(self) -> &'static str {
        match self {
            Condition::LeastLimiting => "least-limiting",
            Condition::NextMove => "next-move",
            Condition::NoAdvice => "no-advice",
            Condition::Text => "text",
            Condition::Light => "light",
            Condition::Sound => "sound",
        }
    }

    /// The name in the original study's data (`LeastLimiting`, `NextMove`,
    /// `None`; and `Text` for the fourth condition).
    pub fn study_name(self) -> &'static str {
        match self {
            Condition::LeastLimiting => "LeastLimiting",
            Condition::NextMove => "NextMove",
            Condition::NoAdvice => "None",
            Condition::Text => "Text",
            Condition::Light => "Light",
            Condition::Sound => "Sound",
        }
    }

    /// Whether the condition shows the least-limiting advice (safety and
    /// fairness cubes) in some modality: pictograms, words, light or sound.
    pub fn is_least_limiting(self) -> bool {
        matches!(self, Condition::LeastLimiting | Condition::Text | Condition::Light | Condition::Sound)
    }
}

/// An unknown condition name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown condition `{0}`; expected one of: least-limiting, next-move, no-advice, text, light, sound")]
pub struct UnknownCondition(pub String);

impl std::str::FromStr for Condition {
    type Err = UnknownCondition;
    fn from_str(s: &str) -> Result<Condition, UnknownCondition> {
        Condition::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| UnknownCondition(s.to_string()))
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What counts as a violation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViolationRule {
    /// As in the study: under LeastLimiting (and its modalities Text, Light
    /// and Sound) and NoAdvice a choice the
    /// safety advice forbids (a collision); under NextMove any deviation from
    /// the advised move.
    Study,
    /// Only collisions, in every condition (for new studies).
    CollisionOnly,
}

/// Session options; the defaults are the study's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// Animation of one step, in milliseconds (keys during it are ignored).
    pub step_ms: u32,
    /// Fade to black after a violation, in milliseconds.
    pub fade_ms: u32,
    /// Session length, in seconds.
    pub duration_s: u32,
    /// Reset positions, inventories and the task after a violation.
    pub reset_on_violation: bool,
    /// What counts as a violation.
    pub violation: ViolationRule,
    /// The language of the `text` condition's sentences (left out of a
    /// log's header when English, so older logs read as English).
    #[serde(default, skip_serializing_if = "crate::words::Language::is_english")]
    pub language: crate::words::Language,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            step_ms: 400,
            fade_ms: 1000,
            duration_s: 120,
            reset_on_violation: true,
            violation: ViolationRule::Study,
            language: crate::words::Language::English,
        }
    }
}

impl Options {
    /// The most steps a session can take: duration over step time (300 in the study).
    pub fn max_steps(&self) -> u32 {
        (self.duration_s as u64 * 1000 / self.step_ms.max(1) as u64) as u32
    }
}
