//! Several humans: which human owns which human proposition (`x_h1` is human
//! 1's, `x_h2` human 2's; `x_h` or any other name means a single human).
//!
//! The game and the weakest assumptions are computed over the joint
//! valuation as for one human (the paper, Sec. VI: "the assumption
//! computation remains unchanged"); only the advice is split per human
//! ([`crate::split`]). A valuation's bits are the game's human propositions;
//! a human's *mask* selects the bits it controls.

use serde::{Deserialize, Serialize};

/// A human, numbered from 0 (shown as 1, 2, ...: `x_h1` is `HumanId(0)`'s).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct HumanId(pub u32);

impl std::fmt::Display for HumanId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "h{}", self.0 + 1)
    }
}

/// Most humans in one scenario.
pub const MAX_HUMANS: usize = 8;

/// The number of the human that owns `name`, if it carries a `_h<N>` suffix
/// (`N` from 1, without leading zeros).
pub fn human_of(name: &str) -> Option<u32> {
    let at = name.rfind("_h")?;
    let digits = &name[at + 2..];
    if digits.is_empty() || digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) || at == 0 {
        return None;
    }
    digits.parse::<u32>().ok().filter(|&n| n >= 1)
}

/// Why the human propositions do not divide among humans.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HumansError {
    /// Some propositions carry a human's number and others do not.
    #[error(
        "proposition `{unnumbered}` names no human, but `{numbered}` does: with several humans every human proposition ends in _h1, _h2, ..."
    )]
    Mixed {
        /// A proposition with a number.
        numbered: String,
        /// One without.
        unnumbered: String,
    },
    /// A human between 1 and the largest number owns nothing.
    #[error(
        "human {missing} owns no proposition, but human {largest} does: humans are numbered 1, 2, ... without gaps"
    )]
    Gap {
        /// The human without propositions (1-based).
        missing: u32,
        /// The largest human number (1-based).
        largest: u32,
    },
    /// More than [`MAX_HUMANS`].
    #[error("{0} humans; at most {MAX_HUMANS} are supported")]
    TooMany(u32),
}

/// The humans of a scenario and the propositions each controls.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Humans {
    /// Per human, the bits of the game's human propositions it controls.
    pub masks: Vec<u32>,
}

impl Humans {
    /// One human controlling all `n` propositions.
    pub fn single(n: usize) -> Humans {
        Humans { masks: vec![if n >= 32 { u32::MAX } else { (1u32 << n) - 1 }] }
    }

    /// The humans of `owned` (every human proposition of the scenario), and
    /// the masks over `used` (the game's human propositions, a subset of
    /// `owned`, in the game's order). A human owning propositions the
    /// formula does not use still counts: it is advised nothing.
    pub fn of(owned: &[String], used: &[String]) -> Result<Humans, HumansError> {
        let numbered = owned.iter().find(|p| human_of(p).is_some());
        let Some(numbered) = numbered else {
            return Ok(Humans::single(used.len()));
        };
        if let Some(u) = owned.iter().find(|p| human_of(p).is_none()) {
            return Err(HumansError::Mixed { numbered: numbered.clone(), unnumbered: u.clone() });
        }
        let largest = owned.iter().filter_map(|p| human_of(p)).max().unwrap_or(1);
        if largest as usize > MAX_HUMANS {
            return Err(HumansError::TooMany(largest));
        }
        for k in 1..=largest {
            if !owned.iter().any(|p| human_of(p) == Some(k)) {
                return Err(HumansError::Gap { missing: k, largest });
            }
        }
        let mut masks = vec![0u32; largest as usize];
        for (i, p) in used.iter().enumerate() {
            let k = human_of(p).expect("used propositions are owned");
            masks[k as usize - 1] |= 1 << i;
        }
        Ok(Humans { masks })
    }

    /// Number of humans.
    pub fn len(&self) -> usize {
        self.masks.len()
    }

    /// Whether there are none (never, for a built value).
    pub fn is_empty(&self) -> bool {
        self.masks.is_empty()
    }

    /// The humans, in order.
    pub fn ids(&self) -> impl Iterator<Item = HumanId> + '_ {
        (0..self.masks.len() as u32).map(HumanId)
    }

    /// The bits human `i` controls.
    pub fn mask(&self, i: HumanId) -> u32 {
        self.masks[i.0 as usize]
    }

    /// The humans whose propositions `care` mentions.
    pub fn involved(&self, care: u32) -> Vec<HumanId> {
        self.ids().filter(|&i| self.mask(i) & care != 0).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn suffixes_name_humans() {
        assert_eq!(human_of("patty_h1"), Some(1));
        assert_eq!(human_of("patty_h12"), Some(12));
        assert_eq!(human_of("patty_h"), None);
        assert_eq!(human_of("patty_h01"), None);
        assert_eq!(human_of("patty_h0"), None);
        assert_eq!(human_of("_h1"), None);
        assert_eq!(human_of("x_h1y"), None);
    }

    #[test]
    fn one_human_keeps_every_proposition() {
        let h = Humans::of(&names(&["a_h", "b_h"]), &names(&["a_h", "b_h"])).unwrap();
        assert_eq!(h.masks, vec![0b11]);
    }

    #[test]
    fn numbered_propositions_divide_among_humans() {
        let owned = names(&["a_h1", "b_h1", "a_h2", "b_h2", "c_h3"]);
        let used = names(&["a_h1", "a_h2", "b_h2"]);
        let h = Humans::of(&owned, &used).unwrap();
        assert_eq!(h.masks, vec![0b001, 0b110, 0]);
        assert_eq!(h.involved(0b011), vec![HumanId(0), HumanId(1)]);
        assert_eq!(HumanId(2).to_string(), "h3");
    }

    #[test]
    fn mixed_gaps_and_too_many_are_explained() {
        let e = Humans::of(&names(&["a_h1", "b_h"]), &[]).unwrap_err();
        assert!(e.to_string().contains("`b_h` names no human"), "{e}");
        let e = Humans::of(&names(&["a_h1", "a_h3"]), &[]).unwrap_err();
        assert_eq!(e, HumansError::Gap { missing: 2, largest: 3 });
        let e = Humans::of(&names(&["a_h9"]), &[]).unwrap_err();
        assert_eq!(e, HumansError::TooMany(9));
    }
}
