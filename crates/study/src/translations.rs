//! The languages a study runs in: `language = "de"` or `languages = ["en",
//! "de"]` in the study file (the first is the default; a participant gets
//! another by `?lang=` or the browser's language), and per further language
//! `[translations.LANG]` with the study's own words in it: `title`,
//! `consent` and `questionnaire` (a file of the same shape as the study's;
//! without one, the paper's questionnaire in that language).
//!
//! ```
//! let src = "id = \"s\"\ntitle = \"Cooking with a robot\"\nscenario = \"burger-study\"\n\
//!            conditions = [\"no-advice\"]\nduration_s = 120\nconsent = \"I agree.\"\n\
//!            languages = [\"en\", \"de\"]\n\
//!            [translations.de]\ntitle = \"Kochen mit einem Roboter\"\nconsent = \"Ich stimme zu.\"\n";
//! let study = study::parse_study(src, std::path::Path::new(".")).unwrap();
//! let de = kitchen::words::Language::German;
//! assert_eq!(study.language_for(Some("de")), de);
//! assert_eq!(study.language_for(Some("sv")), kitchen::words::Language::English);
//! assert_eq!(study.title_in(de), "Kochen mit einem Roboter");
//! assert_eq!(study.questionnaire_in(de).pages[0].title, "Über den Roboter");
//! ```

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use kitchen::words::Language;
use layout::ScenarioError;
use serde::Deserialize;
use toml::Spanned;

use crate::questionnaire::Questionnaire;

/// The study's own words in a language other than its first.
#[derive(Clone, Debug, PartialEq)]
pub struct Translation {
    /// The title.
    pub title: String,
    /// The consent text (Markdown).
    pub consent_markdown: String,
    /// The questionnaire (the same shape as the study's).
    pub questionnaire: Questionnaire,
    /// `questionnaire = "FILE"` and the value's place in the study file.
    pub questionnaire_file: Option<(String, Range<usize>)>,
}

/// `[translations.LANG]` as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTranslation {
    title: Spanned<String>,
    consent: Spanned<String>,
    questionnaire: Option<Spanned<String>>,
}

/// The study file's language keys, as written.
pub(crate) struct RawLanguages<'a> {
    pub language: &'a Option<Spanned<String>>,
    pub languages: &'a Option<Spanned<Vec<Spanned<String>>>>,
    pub translations: &'a Option<BTreeMap<Spanned<String>, Spanned<RawTranslation>>>,
    pub language_files: &'a Option<BTreeMap<Spanned<String>, Spanned<String>>>,
    /// Whether the study names its own questionnaire file.
    pub own_questionnaire: bool,
    /// Whether the study has rooms (several humans per game).
    pub rooms: bool,
}

fn language_of(v: &Spanned<String>) -> Result<Language, ScenarioError> {
    v.get_ref().parse().map_err(|e: String| ScenarioError::at(v.span(), e))
}

/// What the study file says of languages.
pub(crate) struct Languages {
    pub languages: Vec<Language>,
    pub translations: BTreeMap<Language, Translation>,
    pub language_files: BTreeMap<Language, (String, Range<usize>)>,
}

/// The study's languages (the first the default), the translations of the
/// others and the lab's own language files. Consent files are read from `base`.
pub(crate) fn languages_of(raw: RawLanguages<'_>, base: &Path) -> Result<Languages, ScenarioError> {
    let languages = match (raw.language, raw.languages) {
        (Some(_), Some(l)) => return Err(ScenarioError::at(l.span(), "give `language` or `languages`, not both")),
        (Some(l), None) => vec![language_of(l)?],
        (None, Some(list)) => {
            if list.get_ref().is_empty() {
                return Err(ScenarioError::at(list.span(), "`languages` needs at least one language"));
            }
            let mut out = Vec::new();
            for l in list.get_ref() {
                let lang = language_of(l)?;
                if out.contains(&lang) {
                    return Err(ScenarioError::at(l.span(), format!("language `{lang}` is listed twice")));
                }
                out.push(lang);
            }
            out
        }
        (None, None) => vec![Language::English],
    };
    if raw.rooms
        && languages.len() > 1
        && let Some(l) = raw.languages
    {
        return Err(ScenarioError::at(
            l.span(),
            "a study with rooms runs in one language (a room's log and its partners' advice have one): \
             give `language`",
        ));
    }
    let mut translations = BTreeMap::new();
    for (key, t) in raw.translations.iter().flatten() {
        let lang = language_of(key)?;
        if lang == languages[0] {
            return Err(ScenarioError::at(
                key.span(),
                format!(
                    "`[translations.{lang}]`: `{lang}` is the study's first language, whose words are the file's own"
                ),
            ));
        }
        if !languages.contains(&lang) {
            return Err(ScenarioError::at(
                key.span(),
                format!("`[translations.{lang}]` is for a language the study lists in `languages`"),
            ));
        }
        let t = t.get_ref();
        if t.title.get_ref().trim().is_empty() {
            return Err(ScenarioError::at(t.title.span(), "`title` is empty"));
        }
        let consent_markdown = crate::consent::consent_text(&t.consent, base)?;
        let questionnaire_file = match &t.questionnaire {
            Some(q) if !q.get_ref().ends_with(".toml") || q.get_ref().trim() != q.get_ref() => {
                return Err(ScenarioError::at(
                    q.span(),
                    "`questionnaire` is the path of a .toml file beside the study file",
                ));
            }
            Some(q) => Some((q.get_ref().clone(), q.span())),
            None if raw.own_questionnaire => {
                return Err(ScenarioError::at(
                    key.span(),
                    format!(
                        "`[translations.{lang}]` needs `questionnaire`: the study names its own, so its {lang} \
                         words must be given too"
                    ),
                ));
            }
            None => None,
        };
        translations.insert(
            lang,
            Translation {
                title: t.title.get_ref().clone(),
                consent_markdown,
                questionnaire: Questionnaire::paper_in(lang),
                questionnaire_file,
            },
        );
    }
    if let Some(missing) = languages.iter().skip(1).find(|l| !translations.contains_key(l)) {
        let span = raw.languages.as_ref().map_or(0..0, |l| l.span());
        return Err(ScenarioError::at(
            span,
            format!("`languages` lists `{missing}`, but there is no `[translations.{missing}]`"),
        ));
    }
    let mut language_files = BTreeMap::new();
    for (key, file) in raw.language_files.iter().flatten() {
        let lang = language_of(key)?;
        if !languages.contains(&lang) {
            return Err(ScenarioError::at(
                key.span(),
                format!("`language_files.{lang}` is for a language the study runs in"),
            ));
        }
        if !file.get_ref().ends_with(".toml") || file.get_ref().trim() != file.get_ref() {
            return Err(ScenarioError::at(
                file.span(),
                "a language file is the path of a .toml file beside the study file",
            ));
        }
        language_files.insert(lang, (file.get_ref().clone(), file.span()));
    }
    Ok(Languages { languages, translations, language_files })
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "id = \"s\"\ntitle = \"Cooking\"\nscenario = \"burger-study\"\nconditions = [\"no-advice\"]\n\
                      duration_s = 120\nconsent = \"I agree.\"\n";

    fn parse(extra: &str) -> Result<crate::file::Study, ScenarioError> {
        crate::parse_study(&format!("{OK}{extra}"), Path::new("."))
    }

    #[test]
    fn one_language_or_several_with_their_translations() {
        let s = parse("").unwrap();
        assert_eq!(s.languages, [Language::English]);
        assert!(s.english_only());
        let s = parse("language = \"de\"\n").unwrap();
        assert_eq!((s.default_language(), s.english_only()), (Language::German, false));
        assert_eq!(s.questionnaire.pages[0].title, "Über den Roboter", "the paper's, in German");
        assert_eq!(s.language_for(Some("en")), Language::German, "not a language of the study");
        assert_eq!(s.session_options_in(Language::German).language, Language::German);
        let s = parse(
            "languages = [\"de\", \"en\"]\n[translations.en]\ntitle = \"Cooking EN\"\nconsent = \"# Cooking EN\\n\\nYes.\"\n",
        )
        .unwrap();
        assert_eq!(s.language_for(None), Language::German);
        assert_eq!(s.language_for(Some("en")), Language::English);
        assert_eq!(s.language_for(Some("sv,en-GB;q=0.9,de")), Language::English, "the first the study has");
        assert_eq!(s.language_for(Some("sv, fr")), Language::German, "none: the default");
        assert_eq!(s.title_in(Language::English), "Cooking EN");
        assert_eq!(s.title_in(Language::German), "Cooking");
        assert_eq!(s.consent_html_in(Language::English), "<p>Yes.</p>\n", "the repeated title is left out");
        assert_eq!(s.questionnaire_in(Language::English).pages[0].title, "About the robot");
    }

    #[test]
    fn mistakes_are_refused_where_they_are() {
        for (extra, line, want) in [
            ("language = \"sv\"\n", 7, "unknown language `sv`"),
            ("language = \"de\"\nlanguages = [\"de\"]\n", 8, "not both"),
            ("languages = []\n", 7, "at least one"),
            ("languages = [\"de\", \"de\"]\n", 7, "listed twice"),
            ("languages = [\"en\", \"de\"]\n", 7, "no `[translations.de]`"),
            ("humans = 2\nlanguages = [\"en\", \"de\"]\n", 8, "runs in one language"),
            ("[translations.de]\ntitle = \"T\"\nconsent = \"C\"\n", 7, "a language the study lists"),
            ("languages = [\"en\", \"de\"]\n[translations.en]\ntitle = \"T\"\nconsent = \"C\"\n", 8, "first language"),
            (
                "languages = [\"en\", \"de\"]\n[translations.de]\ntitle = \" \"\nconsent = \"C\"\n",
                9,
                "`title` is empty",
            ),
            ("languages = [\"en\", \"de\"]\n[translations.de]\ntitle = \"T\"\n", 8, "missing field `consent`"),
            (
                "languages = [\"en\", \"de\"]\n[translations.de]\ntitle = \"T\"\nconsent = \"C\"\nfoo = 1\n",
                11,
                "unknown field `foo`",
            ),
            (
                "questionnaire = \"q.toml\"\nlanguages = [\"en\", \"de\"]\n[translations.de]\ntitle = \"T\"\nconsent = \"C\"\n",
                9,
                "needs `questionnaire`",
            ),
        ] {
            let src = format!("{OK}{extra}");
            let e = crate::parse_study(&src, Path::new(".")).unwrap_err();
            assert!(e.message.contains(want), "{extra}: {}", e.message);
            assert_eq!(e.line_column(&src).0, line, "{extra}: {}", e.message);
        }
    }
}
