//! The `sound` condition's sound check before the game: the page plays a
//! few short tones (how many is the server's choice, per session and try),
//! the participant says how many they heard, or that they heard nothing.
//! The right count passes; a wrong one uses a try; when the study's
//! `sound_check_tries` are used up the participant cannot take part (the
//! `cannot-take-part` outcome). Every try is kept, with the page's audio
//! state, so a lab can tell a silent browser from a participant who could
//! not hear.
//!
//! ```
//! use study::sound_check::{Try, tones, take_try};
//! let n = tones(7, 0);
//! assert!((1..=3).contains(&n));
//! let right = Try { tones: n, answer: n, audio: "running".into() };
//! let record = take_try(None, 3, right).unwrap();
//! assert_eq!(record.heard, Some(true));
//! ```

use crate::rows::SoundCheck;

/// At most this many tones in one try (the page offers 1 to this many).
pub const MAX_TONES: u32 = 3;

/// The longest audio state a page may report (its failure's message).
pub const MAX_AUDIO_CHARS: usize = 200;

/// The tones played at try `index` (0 first) of a session with `seed`:
/// 1 to [`MAX_TONES`], never the same count twice in a row.
pub fn tones(seed: u64, index: u32) -> u32 {
    // splitmix64's finaliser of the seed and the try.
    let of = |i: u32| {
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15u64.wrapping_mul(u64::from(i) + 1));
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % u64::from(MAX_TONES)) as u32 + 1
    };
    let mut n = of(0);
    for i in 1..=index {
        let next = of(i);
        n = if next == n { n % MAX_TONES + 1 } else { next };
    }
    n
}

/// One try as the page reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct Try {
    /// The tones the server asked the page to play.
    pub tones: u32,
    /// The count the participant chose (0: "I heard nothing").
    pub answer: u32,
    /// The page's audio state (`running`), or why audio could not start.
    pub audio: String,
}

/// Why a try cannot be taken.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SoundCheckError {
    /// The answer is past [`MAX_TONES`].
    #[error("`answer` must be from 0 (heard nothing) to {MAX_TONES}, not {0}")]
    Answer(u32),
    /// The audio state is too long.
    #[error("`audio` must be at most {MAX_AUDIO_CHARS} characters")]
    Audio,
    /// The check is over (heard, or its tries are used up).
    #[error("the sound check is over")]
    Over,
}

/// The record after `t`, given the record `before` (none: the first try)
/// and the study's `tries`.
pub fn take_try(before: Option<&SoundCheck>, tries: u32, t: Try) -> Result<SoundCheck, SoundCheckError> {
    if t.answer > MAX_TONES {
        return Err(SoundCheckError::Answer(t.answer));
    }
    if t.audio.chars().count() > MAX_AUDIO_CHARS {
        return Err(SoundCheckError::Audio);
    }
    if before.is_some_and(|b| b.heard.is_some()) {
        return Err(SoundCheckError::Over);
    }
    let made = before.map_or(0, |b| b.tries) + 1;
    let heard = if t.answer == t.tones {
        Some(true)
    } else if made >= tries {
        Some(false)
    } else {
        None
    };
    let mut all: Vec<serde_json::Value> =
        before.and_then(|b| serde_json::from_str(&b.tries_json).ok()).unwrap_or_default();
    all.push(serde_json::json!({ "tones": t.tones, "answer": t.answer, "audio": t.audio }));
    Ok(SoundCheck { tries: made, heard, tries_json: serde_json::Value::Array(all).to_string() })
}

/// The tries left of `record` (none yet: all of them).
pub fn tries_left(record: Option<&SoundCheck>, tries: u32) -> u32 {
    tries.saturating_sub(record.map_or(0, |r| r.tries))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(tones: u32, answer: u32) -> Try {
        Try { tones, answer, audio: "running".into() }
    }

    #[test]
    fn tones_are_in_range_and_never_repeat_in_a_row() {
        let mut seen = [0u32; 4];
        for seed in 0..200u64 {
            let mut last = 0;
            for i in 0..6 {
                let n = tones(seed, i);
                assert!((1..=MAX_TONES).contains(&n));
                assert_ne!(n, last, "seed {seed} try {i}");
                last = n;
                seen[n as usize] += 1;
            }
            assert_eq!(tones(seed, 2), tones(seed, 2), "deterministic");
        }
        assert!(seen[1..].iter().all(|&c| c > 200), "every count comes up: {seen:?}");
    }

    #[test]
    fn right_passes_wrong_uses_a_try_and_the_last_wrong_ends() {
        let a = take_try(None, 2, t(2, 3)).unwrap();
        assert_eq!((a.tries, a.heard), (1, None));
        let b = take_try(Some(&a), 2, t(1, 0)).unwrap();
        assert_eq!((b.tries, b.heard), (2, Some(false)));
        let tries: serde_json::Value = serde_json::from_str(&b.tries_json).unwrap();
        assert_eq!(
            tries,
            serde_json::json!([
                {"tones": 2, "answer": 3, "audio": "running"},
                {"tones": 1, "answer": 0, "audio": "running"}
            ])
        );
        assert_eq!(take_try(Some(&b), 2, t(1, 1)), Err(SoundCheckError::Over));
        let c = take_try(Some(&a), 2, t(3, 3)).unwrap();
        assert_eq!((c.tries, c.heard), (2, Some(true)));
        assert_eq!(take_try(Some(&c), 2, t(3, 3)), Err(SoundCheckError::Over));
        assert_eq!(tries_left(Some(&a), 2), 1);
        assert_eq!(tries_left(None, 2), 2);
    }

    #[test]
    fn bad_tries_are_refused() {
        assert_eq!(take_try(None, 3, t(2, 4)), Err(SoundCheckError::Answer(4)));
        let long = Try { audio: "x".repeat(MAX_AUDIO_CHARS + 1), ..t(2, 2) };
        assert_eq!(take_try(None, 3, long), Err(SoundCheckError::Audio));
    }
}
