//! Language files: every word a participant reads that is adviser's own
//! (the page's chrome and messages, the questionnaire's buttons, the
//! comprehension check, the outcomes' messages, the game's screens), per
//! language. `assets/languages/en.toml` is the reference; every other file
//! has exactly its sections and keys, and in each value the same
//! `{placeholders}`; `[game]` is Latin-1 only (the game's pixel font).
//! Mistakes are reported at the file's `LINE:COL`.
//!
//! ```
//! use study::language::{Texts, english};
//! let de = Texts::shipped(kitchen::words::Language::German);
//! assert_eq!(english().get("questionnaire", "back"), "Back");
//! assert_eq!(de.get("questionnaire", "back"), "Zurück");
//! assert_eq!(de.fill("check", "tries_many", &[("n", "2")]), "Du hast 2 Versuche.");
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::sync::OnceLock;

use kitchen::words::Language;
use layout::ScenarioError;
use toml::Spanned;

/// The English file, the reference.
pub const EN_TOML: &str = include_str!("../../../assets/languages/en.toml");
/// The German file.
pub const DE_TOML: &str = include_str!("../../../assets/languages/de.toml");

/// The sections of a language file, in order (`[language]` first: its
/// `code` and `name`).
pub const SECTIONS: [&str; 6] = ["language", "page", "questionnaire", "check", "outcomes", "game"];

/// One language's words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Texts {
    /// The language.
    pub language: Language,
    /// Its name in itself ("Deutsch").
    pub name: String,
    sections: BTreeMap<String, BTreeMap<String, String>>,
}

type RawFile = BTreeMap<Spanned<String>, BTreeMap<Spanned<String>, Spanned<String>>>;

impl Texts {
    /// A shipped language's file (checked by this crate's tests).
    pub fn shipped(language: Language) -> &'static Texts {
        // One cell per language: German's is checked against English's.
        static EN: OnceLock<Texts> = OnceLock::new();
        static DE: OnceLock<Texts> = OnceLock::new();
        let (cell, src) = match language {
            Language::English => (&EN, EN_TOML),
            Language::German => (&DE, DE_TOML),
        };
        cell.get_or_init(|| {
            parse_language(src)
                .unwrap_or_else(|e| panic!("the shipped {language} file: {}", e.render(language.code(), src)))
        })
    }

    /// The words of `section` under `key` (a key the reference lacks is a
    /// bug in the caller: it panics in tests, and reads as the key itself).
    pub fn get<'a>(&'a self, section: &str, key: &'a str) -> &'a str {
        match self.sections.get(section).and_then(|s| s.get(key)) {
            Some(v) => v,
            None => {
                debug_assert!(false, "no key `{key}` in [{section}]");
                key
            }
        }
    }

    /// [`Texts::get`] with each `{name}` replaced by its value.
    pub fn fill(&self, section: &str, key: &str, values: &[(&str, &str)]) -> String {
        fill(self.get(section, key), values)
    }

    /// What the participant's page says above the code when a session ends as `outcome`.
    pub fn outcome(&self, outcome: crate::outcome::Outcome) -> &str {
        self.get("outcomes", outcome.name())
    }

    /// A section as a JSON object of its keys (for the page and the game).
    pub fn section_json(&self, section: &str) -> serde_json::Value {
        let map: serde_json::Map<String, serde_json::Value> = self
            .sections
            .get(section)
            .into_iter()
            .flatten()
            .map(|(k, v)| (k.clone(), serde_json::Value::from(v.clone())))
            .collect();
        serde_json::Value::Object(map)
    }

    /// Every value of every section but `[language]`, for tests that look
    /// for words left in another language.
    pub fn values(&self) -> impl Iterator<Item = (&str, &str, &str)> {
        self.sections
            .iter()
            .filter(|(s, _)| s.as_str() != "language")
            .flat_map(|(s, keys)| keys.iter().map(move |(k, v)| (s.as_str(), k.as_str(), v.as_str())))
    }
}

/// The English words, the reference.
pub fn english() -> &'static Texts {
    Texts::shipped(Language::English)
}

/// Replace each `{name}` in `template` by its value (a name not given stays).
pub fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = template.to_string();
    for (name, value) in values {
        out = out.replace(&format!("{{{name}}}"), value);
    }
    out
}

/// The `{placeholders}` of a value, in order of first use.
pub fn placeholders(value: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = value;
    while let Some(open) = rest.find('{') {
        let after = &rest[open + 1..];
        match after.find('}') {
            Some(close) if is_name(&after[..close]) => {
                out.insert(after[..close].to_string());
                rest = &after[close + 1..];
            }
            _ => rest = after,
        }
    }
    out
}

fn is_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_lowercase() || c == '_')
}

/// Parse a language file, checked against the English reference (the
/// reference itself is checked for its own shape only).
pub fn parse_language(src: &str) -> Result<Texts, ScenarioError> {
    let raw: RawFile = toml::from_str(src).map_err(|e| match e.span() {
        Some(span) => ScenarioError::at(span, e.message().to_string()),
        None => ScenarioError::whole(e.message().to_string()),
    })?;
    let find = |name: &str| raw.iter().find(|(k, _)| k.get_ref() == name);
    for section in raw.keys() {
        if !SECTIONS.contains(&section.get_ref().as_str()) {
            return Err(ScenarioError::at(
                section.span(),
                format!("unknown section `[{}]`; a language file has: {}", section.get_ref(), SECTIONS.join(", ")),
            ));
        }
    }
    let Some((_, head)) = find("language") else {
        return Err(ScenarioError::whole("the file has no `[language]` section (with `code` and `name`)"));
    };
    let value_of = |key: &str| head.iter().find(|(k, _)| k.get_ref() == key).map(|(_, v)| v);
    let code = value_of("code").ok_or_else(|| ScenarioError::whole("`[language]` has no `code`"))?;
    let language: Language = code.get_ref().parse().map_err(|e: String| {
        ScenarioError::at(code.span(), format!("{e} (adviser's advice sentences are made in these)"))
    })?;
    let name = value_of("name").ok_or_else(|| ScenarioError::whole("`[language]` has no `name`"))?;
    if name.get_ref().trim().is_empty() {
        return Err(ScenarioError::at(name.span(), "`name` is empty".to_string()));
    }
    if let Some((k, _)) = head.iter().find(|(k, _)| !["code", "name"].contains(&k.get_ref().as_str())) {
        return Err(ScenarioError::at(k.span(), format!("unknown key `{}` in `[language]`", k.get_ref())));
    }
    let reference = (language != Language::English).then(english);
    let mut sections = BTreeMap::new();
    for section in SECTIONS.iter().skip(1) {
        let Some((header, keys)) = find(section) else {
            return Err(ScenarioError::whole(format!("the file has no `[{section}]` section")));
        };
        let mut out = BTreeMap::new();
        for (key, value) in keys {
            let v = value.get_ref();
            if v.trim().is_empty() {
                return Err(ScenarioError::at(value.span(), format!("`{}` is empty", key.get_ref())));
            }
            if *section == "game"
                && let Some(c) = v.chars().find(|&c| c as u32 > 0xff || c.is_control())
            {
                return Err(ScenarioError::at(
                    value.span(),
                    format!(
                        "`{}` has {c:?} (U+{:04X}), which the game's font cannot draw: [game] is Latin-1 only \
                         (use « » or \" for quotes, - for dashes)",
                        key.get_ref(),
                        c as u32
                    ),
                ));
            }
            if let Some(reference) = reference {
                let Some(english) = reference.sections[*section].get(key.get_ref()) else {
                    return Err(ScenarioError::at(
                        key.span(),
                        format!("unknown key `{}` in `[{section}]` (en.toml has no such key)", key.get_ref()),
                    ));
                };
                let (want, got) = (placeholders(english), placeholders(v));
                if want != got {
                    let show = |s: &BTreeSet<String>| {
                        if s.is_empty() {
                            "none".to_string()
                        } else {
                            s.iter().map(|p| format!("{{{p}}}")).collect::<Vec<_>>().join(", ")
                        }
                    };
                    return Err(ScenarioError::at(
                        value.span(),
                        format!(
                            "`{}` must have the placeholders of en.toml's ({}), not {}",
                            key.get_ref(),
                            show(&want),
                            show(&got)
                        ),
                    ));
                }
            }
            out.insert(key.get_ref().clone(), v.clone());
        }
        if let Some(reference) = reference
            && let Some(missing) = reference.sections[*section].keys().find(|k| !out.contains_key(*k))
        {
            return Err(ScenarioError::at(
                header.span(),
                format!("`[{section}]` has no `{missing}` (every key of en.toml must be translated)"),
            ));
        }
        sections.insert(section.to_string(), out);
    }
    if language == Language::English {
        for o in crate::outcome::Outcome::ALL {
            if !sections["outcomes"].contains_key(o.name()) {
                return Err(ScenarioError::whole(format!("`[outcomes]` has no `{}`", o.name())));
            }
        }
    }
    Ok(Texts { language, name: name.get_ref().clone(), sections })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_files_parse_and_german_has_every_key_of_english() {
        let (en, de) = (english(), Texts::shipped(Language::German));
        assert_eq!((en.language, de.language), (Language::English, Language::German));
        assert_eq!(de.name, "Deutsch");
        let keys = |t: &Texts| t.values().map(|(s, k, _)| format!("{s}.{k}")).collect::<Vec<_>>();
        assert_eq!(keys(en), keys(de));
        assert!(en.values().count() > 150, "{}", en.values().count());
    }

    #[test]
    fn no_german_value_is_left_in_english() {
        // Words that read the same in both languages.
        let same = ["Burger", "orange", "W A S D, E waits"];
        let de = Texts::shipped(Language::German);
        for (s, k, v) in english().values() {
            let g = de.get(s, k);
            if v.len() > 8 && !same.contains(&v) {
                assert_ne!(g, v, "[{s}] {k} is English in de.toml");
            }
        }
    }

    #[test]
    fn placeholders_are_found_and_filled() {
        assert_eq!(placeholders("a {n} b {min} {n} {Not} {x-y} {"), ["min", "n"].map(String::from).into());
        assert_eq!(fill("{n} of {max}", &[("n", "2"), ("max", "3")]), "2 of 3");
        assert_eq!(english().fill("page", "refused", &[("status", "429")]), "The server refused (429).");
    }

    fn german_with(old: &str, new: &str) -> String {
        assert!(DE_TOML.contains(old), "{old}");
        DE_TOML.replacen(old, new, 1)
    }

    #[test]
    fn mistakes_are_reported_where_they_are() {
        let line_of = |src: &str, needle: &str| src[..src.rfind(needle).expect(needle)].matches('\n').count() + 1;
        let cases = [
            (german_with("back = \"Zurück\"\n", ""), "[questionnaire]", "`[questionnaire]` has no `back`"),
            (german_with("back = \"Zurück\"", "bak = \"Zurück\""), "bak =", "unknown key `bak` in `[questionnaire]`"),
            (
                german_with("Du hast {n} Versuche.", "Du hast {m} Versuche."),
                "Du hast {m}",
                "placeholders of en.toml's ({n}), not {m}",
            ),
            (german_with("Bitte wähle {n} aus.", "Bitte wähle aus."), "Bitte wähle aus.", "({n}), not none"),
            (german_with("quote = \"»{sentence}«\"", "quote = \"„{sentence}“\""), "„{sentence}“", "Latin-1 only"),
            (german_with("code = \"de\"", "code = \"sv\""), "\"sv\"", "unknown language `sv`"),
            (german_with("[outcomes]", "[outcome]"), "outcome]", "unknown section `[outcome]`"),
            (german_with("back = \"Zurück\"", "back = \" \""), "back = \" \"", "`back` is empty"),
            (german_with("back = \"Zurück\"", "back = 3"), "back = 3", "invalid type"),
        ];
        for (src, at, want) in cases {
            let e = parse_language(&src).unwrap_err();
            let text = e.render("de.toml", &src);
            assert!(text.contains(want), "{want}: {text}");
            let line = if at == "[questionnaire]" { line_of(&src, "[questionnaire]") } else { line_of(&src, at) };
            assert!(text.starts_with(&format!("de.toml:{line}:")), "{want}: {text}");
        }
        let e = parse_language(&german_with("\n[game]\n", "\n[gameX]\n")).unwrap_err();
        assert!(e.message.contains("unknown section"), "{}", e.message);
        let no_game = DE_TOML[..DE_TOML.find("\n[game]\n").unwrap()].to_string();
        assert!(parse_language(&no_game).unwrap_err().message.contains("no `[game]` section"));
    }
}
