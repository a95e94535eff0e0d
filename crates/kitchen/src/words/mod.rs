//! Advice in words (the `text` condition): sentences generated from the
//! tables' cubes over the human's propositions and the kitchen's names, for
//! any scenario, including cubes with several or negated literals and covers
//! of several cubes.
//!
//! A *forbidden* cover lists the cubes the human's choice must not satisfy
//! now; an *encouraged* cover the cubes of which the human is asked to
//! satisfy one (eventually, the fairness assumption).
//!
//! ```
//! use kitchen::words::{Names, sentence};
//! use tables::NamedCube;
//!
//! let names = Names::new([("patty_h", Some("patty")), ("ketchup_h", Some("ketchup"))]);
//! let cube = |p: &[&str], n: &[&str]| NamedCube {
//!     pos: p.iter().map(|s| s.to_string()).collect(),
//!     neg: n.iter().map(|s| s.to_string()).collect(),
//! };
//! assert_eq!(sentence(&[cube(&["patty_h"], &[])], &[], &names), "Please don't reach into the patty tray now.");
//! assert_eq!(sentence(&[], &[cube(&["ketchup_h"], &[])], &names), "Please come and help me with the ketchup.");
//! ```

use serde::{Deserialize, Serialize};
use tables::NamedCube;

pub mod german;
mod grammar;
mod names;

pub use names::Names;
use names::list;

/// The language a participant is shown words in: the `text` condition's
/// sentences (logged with each step, so a log's language is part of its
/// options and replay makes the same sentences).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Language {
    /// English (the default; a log without a language is English).
    #[default]
    #[serde(rename = "en")]
    English,
    /// German.
    #[serde(rename = "de")]
    German,
}

impl Language {
    /// Every language the sentences are made in.
    pub const ALL: [Language; 2] = [Language::English, Language::German];

    /// Its code (`en`, `de`): logs, study files, `?lang=`.
    pub fn code(self) -> &'static str {
        match self {
            Language::English => "en",
            Language::German => "de",
        }
    }

    /// English (a log leaves the language out then).
    pub fn is_english(&self) -> bool {
        *self == Language::English
    }

    /// Its place in [`Language::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::str::FromStr for Language {
    type Err = String;

    fn from_str(s: &str) -> Result<Language, String> {
        Language::ALL.into_iter().find(|l| l.code() == s).ok_or_else(|| {
            let codes: Vec<&str> = Language::ALL.iter().map(|l| l.code()).collect();
            format!("unknown language `{s}`; expected one of: {}", codes.join(", "))
        })
    }
}

impl std::fmt::Display for Language {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.code())
    }
}

/// English.
struct English;

impl grammar::Grammar for English {
    fn or(&self) -> &'static str {
        "or"
    }
    fn place(&self, names: &Names, prop: &str) -> String {
        names.place(prop)
    }
    fn thing(&self, names: &Names, prop: &str) -> String {
        names.help(prop)
    }
    fn keep(&self, names: &Names, prop: &str) -> String {
        names.place(prop)
    }
    fn reach_all(&self, places: &[String]) -> String {
        let both = if places.len() > 1 { " at the same time" } else { "" };
        format!("reach into {}{both}", list(places, "and"))
    }
    fn reach_one_of(&self, places: &str) -> String {
        format!("reach into {places}")
    }
    fn help_all(&self, things: &[String]) -> String {
        let both = if things.len() > 1 { " at the same time" } else { "" };
        format!("{}{both}", list(things, "and"))
    }
    fn without(&self, places: &[String]) -> String {
        if places.is_empty() { String::new() } else { format!(" without reaching into {}", list(places, "or")) }
    }
    fn dont(&self, clauses: &str) -> String {
        format!("Please don't {clauses} now.")
    }
    fn reach_now(&self, places: &str) -> String {
        format!("Please reach into {places} now.")
    }
    fn hopeless(&self) -> &'static str {
        "Please wait: whatever you do now, I cannot finish my task."
    }
    fn help_me(&self, clauses: &str) -> String {
        format!("Please come and help me with {clauses}.")
    }
    fn keep_out(&self, places: &[String]) -> String {
        format!("Please keep out of {} for a moment.", list(places, "or"))
    }
}

/// The sentence for a forbidden cover: the human must satisfy none of the cubes now.
pub fn forbidden(cubes: &[NamedCube], names: &Names) -> String {
    grammar::forbidden(&English, cubes, names)
}

/// The sentence for an encouraged cover: the human is asked to satisfy one of the cubes.
pub fn encouraged(cubes: &[NamedCube], names: &Names) -> String {
    grammar::encouraged(&English, cubes, names)
}

/// Example sentences for a kitchen's legend: what the robot says to forbid
/// its first tray that needs no help, and to ask for help at its first tray
/// that does (`None` where the kitchen has no such tray).
pub fn examples(layout: &layout::Layout) -> (Option<String>, Option<String>) {
    examples_in(Language::English, layout)
}

/// An ingredient's name as a list on a screen shows it in `lang`
/// ("patty"; German "Patty").
pub fn ingredient_name(lang: Language, ingredient: &str) -> String {
    match lang {
        Language::English => ingredient.to_string(),
        Language::German => german::name(ingredient),
    }
}

/// An ingredient as `lang`'s sentences name it after "with" (English
/// "patty", as in "the patty tray"; German the dative with its article,
/// "dem Patty", as in "ins Fach mit dem Patty"): the `{ingredient}` of a
/// language file.
pub fn ingredient_with(lang: Language, ingredient: &str) -> String {
    match lang {
        Language::English => ingredient.to_string(),
        Language::German => german::dative(ingredient),
    }
}

/// A cover's sentence maker (one language's forbidden or encouraged).
type Cover = fn(&[NamedCube], &Names) -> String;

/// [`examples`] in `lang`.
pub fn examples_in(lang: Language, layout: &layout::Layout) -> (Option<String>, Option<String>) {
    let names = Names::of_layout(layout);
    let cube = |i: usize| NamedCube {
        pos: vec![layout.human_proposition(layout::Target::Tray(layout::TrayId(i as u8)))],
        neg: Vec::new(),
    };
    let no_help = layout.trays.iter().position(|t| !t.needs_help);
    let help = layout.trays.iter().position(|t| t.needs_help);
    let (f, e): (Cover, Cover) = match lang {
        Language::English => (forbidden, encouraged),
        Language::German => (german::forbidden, german::encouraged),
    };
    (no_help.map(|i| f(&[cube(i)], &names)), help.map(|i| e(&[cube(i)], &names)))
}

/// The whole advice: the forbidden sentence, then the encouraged one (empty
/// when neither cover has a cube).
pub fn sentence(forbidden_cubes: &[NamedCube], encouraged_cubes: &[NamedCube], names: &Names) -> String {
    sentence_in(Language::English, forbidden_cubes, encouraged_cubes, names)
}

/// [`sentence`] in `lang`.
pub fn sentence_in(
    lang: Language,
    forbidden_cubes: &[NamedCube],
    encouraged_cubes: &[NamedCube],
    names: &Names,
) -> String {
    let parts = match lang {
        Language::English => [forbidden(forbidden_cubes, names), encouraged(encouraged_cubes, names)],
        Language::German => [german::forbidden(forbidden_cubes, names), german::encouraged(encouraged_cubes, names)],
    };
    parts.into_iter().filter(|p| !p.is_empty()).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn cube(p: &[&str], n: &[&str]) -> NamedCube {
        NamedCube { pos: p.iter().map(|s| s.to_string()).collect(), neg: n.iter().map(|s| s.to_string()).collect() }
    }

    pub(crate) fn names() -> Names {
        Names::new([
            ("cheese_h", Some("cheese")),
            ("ham_h", Some("ham")),
            ("bread_h", Some("bread")),
            ("ketchup_h", Some("ketchup")),
            ("plate_h", None),
        ])
    }

    #[test]
    fn single_trays_and_covers_of_several_cubes() {
        let n = names();
        assert_eq!(forbidden(&[cube(&["cheese_h"], &[])], &n), "Please don't reach into the cheese tray now.");
        assert_eq!(
            forbidden(&[cube(&["cheese_h"], &[]), cube(&["ham_h"], &[])], &n),
            "Please don't reach into the cheese tray or the ham tray now."
        );
        assert_eq!(
            forbidden(&[cube(&["cheese_h"], &[]), cube(&["ham_h"], &[]), cube(&["bread_h"], &[])], &n),
            "Please don't reach into the cheese tray, the ham tray or the bread tray now."
        );
        assert_eq!(encouraged(&[cube(&["ketchup_h"], &[])], &n), "Please come and help me with the ketchup.");
        assert_eq!(
            encouraged(&[cube(&["ketchup_h"], &[]), cube(&["cheese_h"], &[])], &n),
            "Please come and help me with the ketchup or the cheese."
        );
    }

    #[test]
    fn several_and_negated_literals() {
        let n = names();
        assert_eq!(
            forbidden(&[cube(&["cheese_h", "ham_h"], &[])], &n),
            "Please don't reach into the cheese tray and the ham tray at the same time now."
        );
        assert_eq!(
            forbidden(&[cube(&["cheese_h"], &["ham_h"])], &n),
            "Please don't reach into the cheese tray without reaching into the ham tray now."
        );
        assert_eq!(
            forbidden(&[cube(&["bread_h"], &[]), cube(&["cheese_h"], &["ham_h", "plate_h"])], &n),
            "Please don't reach into the bread tray or reach into the cheese tray without reaching into the ham tray or your plate now."
        );
        assert_eq!(forbidden(&[cube(&[], &["ketchup_h"])], &n), "Please reach into the ketchup tray now.");
        assert_eq!(
            encouraged(&[cube(&["ketchup_h"], &["cheese_h"])], &n),
            "Please come and help me with the ketchup without reaching into the cheese tray."
        );
        assert_eq!(encouraged(&[cube(&[], &["ham_h"])], &n), "Please keep out of the ham tray for a moment.");
        assert_eq!(
            encouraged(&[cube(&["plate_h", "ketchup_h"], &[])], &n),
            "Please come and help me with your plate and the ketchup at the same time."
        );
    }

    #[test]
    fn both_covers_and_none() {
        let n = names();
        assert_eq!(
            sentence(&[cube(&["ham_h"], &[])], &[cube(&["cheese_h"], &[])], &n),
            "Please don't reach into the ham tray now. Please come and help me with the cheese."
        );
        assert_eq!(sentence(&[], &[], &n), "");
        assert_eq!(forbidden(&[cube(&["x_h"], &[])], &n), "Please don't reach into `x_h` now.");
    }
}
