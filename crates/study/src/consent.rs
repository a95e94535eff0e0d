//! The consent text: inline Markdown in the study file or a `.md` file
//! beside it, and its HTML (raw HTML shown as text, never interpreted).

use std::path::Path;

use layout::ScenarioError;
use toml::Spanned;

/// The consent text of a `consent` value: inline Markdown, or a `.md` file
/// beside the study file (in `base`); not empty.
pub(crate) fn consent_text(consent: &Spanned<String>, base: &Path) -> Result<String, ScenarioError> {
    let value = consent.get_ref();
    let markdown = if !value.contains('\n') && value.trim_end().ends_with(".md") {
        let path = base.join(value.trim());
        std::fs::read_to_string(&path).map_err(|e| {
            ScenarioError::at(consent.span(), format!("cannot read the consent file {}: {e}", path.display()))
        })?
    } else {
        value.clone()
    };
    if markdown.trim().is_empty() {
        return Err(ScenarioError::at(consent.span(), "`consent` is empty"));
    }
    Ok(markdown)
}

/// `markdown` as HTML; raw HTML in it is shown as text, never interpreted.
/// A heading that opens the text and repeats `title` is left out (the page
/// shows the title already).
pub fn consent_html_of(markdown: &str, title: &str) -> String {
    use pulldown_cmark::{Event, Parser, Tag, TagEnd, html};
    let mut events: Vec<Event<'_>> = Parser::new(markdown)
        .map(|e| match e {
            Event::Html(t) | Event::InlineHtml(t) => Event::Text(t),
            e => e,
        })
        .collect();
    if let Some(Event::Start(Tag::Heading { .. })) = events.first()
        && let Some(end) = events.iter().position(|e| matches!(e, Event::End(TagEnd::Heading(_))))
    {
        let text: String = events[1..end]
            .iter()
            .filter_map(|e| match e {
                Event::Text(t) | Event::Code(t) => Some(t.as_ref()),
                _ => None,
            })
            .collect();
        if text.trim().eq_ignore_ascii_case(title.trim()) {
            events.drain(..=end);
        }
    }
    let mut out = String::new();
    html::push_html(&mut out, events.into_iter());
    out
}
