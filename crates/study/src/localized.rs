//! A study's words per language: its languages' accessors on [`Study`]
//! (the default, the one a participant asks for, the title, consent,
//! questionnaire, adviser's own words and session options in each), and
//! the loading of the translations' questionnaires and the lab's language
//! files (second phase of reading a study file, with their own positions).

use std::path::Path;

use kitchen::words::Language;
use layout::ScenarioError;

use crate::file::Study;
use crate::language::Texts;
use crate::questionnaire::Questionnaire;
use crate::translations::Translation;

impl Study {
    /// Read the lab's language files (from `base`), each checked against
    /// the English reference, at its own `FILE:LINE:COL` (the study file's
    /// when it cannot be read or is for another language).
    pub(crate) fn load_language_files(&mut self, base: &Path, study_file: &str, study_src: &str) -> Result<(), String> {
        for (lang, (rel, span)) in &self.language_files {
            let path = base.join(rel);
            let shown = path.display().to_string();
            let src = std::fs::read_to_string(&path).map_err(|e| {
                ScenarioError::at(span.clone(), format!("cannot read the language file {shown}: {e}"))
                    .render(study_file, study_src)
            })?;
            let texts = crate::language::parse_language(&src).map_err(|e| e.render(&shown, &src))?;
            if texts.language != *lang {
                return Err(ScenarioError::at(
                    span.clone(),
                    format!("{shown} is the `{}` language file, not `{lang}`'s", texts.language),
                )
                .render(study_file, study_src));
            }
            self.words.insert(*lang, texts);
        }
        Ok(())
    }

    /// The study's first language, its default.
    pub fn default_language(&self) -> Language {
        self.languages[0]
    }

    /// The language a participant gets who asks for `requested`: a code
    /// from `?lang=`, or the browser's list best first (`de-CH,de;q=0.9,en`):
    /// the first the study runs in, else the study's default.
    pub fn language_for(&self, requested: Option<&str>) -> Language {
        requested
            .into_iter()
            .flat_map(|r| r.split(','))
            .filter_map(|tag| {
                let primary = tag.split(';').next()?.trim().split(['-', '_']).next()?.to_ascii_lowercase();
                primary.parse::<Language>().ok()
            })
            .find(|l| self.languages.contains(l))
            .unwrap_or_else(|| self.default_language())
    }

    /// Whether the study runs in English only (its exports then leave the
    /// language out, as before there were languages).
    pub fn english_only(&self) -> bool {
        self.languages == [Language::English]
    }

    /// adviser's own words in `lang` (the lab's language file's, if the
    /// study file names one; a language the study lacks: the shipped ones).
    pub fn texts(&self, lang: Language) -> &Texts {
        self.words.get(&lang).unwrap_or_else(|| Texts::shipped(lang))
    }

    fn translation(&self, lang: Language) -> Option<&Translation> {
        self.translations.get(&lang)
    }

    /// The title in `lang` (the default's for a language the study lacks).
    pub fn title_in(&self, lang: Language) -> &str {
        self.translation(lang).map_or(&self.title, |t| &t.title)
    }

    /// The questionnaire in `lang`.
    pub fn questionnaire_in(&self, lang: Language) -> &Questionnaire {
        self.translation(lang).map_or(&self.questionnaire, |t| &t.questionnaire)
    }

    /// The consent text in `lang`, as HTML (see [`Study::consent_html`]).
    pub fn consent_html_in(&self, lang: Language) -> String {
        match self.translation(lang) {
            Some(t) => crate::consent::consent_html_of(&t.consent_markdown, &t.title),
            None => self.consent_html(),
        }
    }

    /// The session options of a session in `lang`.
    pub fn session_options_in(&self, lang: Language) -> kitchen::Options {
        kitchen::Options { language: lang, ..self.session_options() }
    }

    /// Read each translation's questionnaire file (from `base`) and check
    /// that it has the study's questionnaire's shape. Errors are rendered
    /// as `FILE:LINE:COL`: in the study file when a file cannot be read or
    /// has another shape, in the questionnaire file when it has a mistake.
    pub(crate) fn load_translated_questionnaires(
        &mut self,
        base: &Path,
        study_file: &str,
        study_src: &str,
    ) -> Result<(), String> {
        let main = self.questionnaire.clone();
        for (lang, t) in &mut self.translations {
            if let Some((rel, span)) = &t.questionnaire_file {
                let path = base.join(rel);
                let src = std::fs::read_to_string(&path).map_err(|e| {
                    ScenarioError::at(
                        span.clone(),
                        format!("cannot read the questionnaire file {}: {e}", path.display()),
                    )
                    .render(study_file, study_src)
                })?;
                t.questionnaire = crate::questionnaire::parse_questionnaire(&src)
                    .map_err(|e| e.render(&path.display().to_string(), &src))?;
            }
            if let Err(why) = main.same_shape(&t.questionnaire) {
                let span = t.questionnaire_file.as_ref().map_or(0..0, |(_, s)| s.clone());
                return Err(ScenarioError::at(
                    span,
                    format!("the {lang} questionnaire does not ask what the study's does: {why}"),
                )
                .render(study_file, study_src));
            }
        }
        Ok(())
    }
}
