//! The book's link check: every relative link and image of the book's
//! pages (and of README.md and ARCHITECTURE.md) names a file that exists,
//! and every `#anchor` a heading of its page.

use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};

/// A link that leads nowhere: the page, its line, the target and why.
#[derive(Debug, PartialEq, Eq)]
pub struct Broken {
    /// The page the link is on.
    pub page: PathBuf,
    /// Its line (from 1).
    pub line: usize,
    /// The target as written.
    pub target: String,
    /// What is wrong.
    pub why: String,
}

impl std::fmt::Display for Broken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: `{}`: {}", self.page.display(), self.line, self.target, self.why)
    }
}

/// The text of a page as mdBook sees it: `{{#include FILE:ANCHOR}}` lines
/// replaced by that part of FILE (the anchors' own lines left out).
pub fn expanded(page: &Path) -> std::io::Result<String> {
    let text = std::fs::read_to_string(page)?;
    let mut out = String::new();
    for line in text.lines() {
        let inc = line.trim().strip_prefix("{{#include ").and_then(|r| r.strip_suffix("}}"));
        match inc {
            Some(spec) => {
                let (file, anchor) = spec.split_once(':').map_or((spec, None), |(f, a)| (f, Some(a)));
                let src = std::fs::read_to_string(page.parent().unwrap_or(Path::new(".")).join(file))?;
                out.push_str(&included(&src, anchor));
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// The part of `src` between `ANCHOR: name` and `ANCHOR_END: name` (all of
/// it without a name), without any anchor line.
fn included(src: &str, anchor: Option<&str>) -> String {
    // The name after `ANCHOR: ` or `ANCHOR_END: ` on a line, if any.
    let mark = |line: &str, kind: &str| -> Option<String> {
        let at = line.find(&format!("{kind}: "))?;
        let name = line[at + kind.len() + 2..].split_whitespace().next()?;
        Some(name.to_string())
    };
    let mut on = anchor.is_none();
    let mut out = String::new();
    for line in src.lines() {
        let (start, end) = (mark(line, "ANCHOR"), mark(line, "ANCHOR_END"));
        if start.is_some() || end.is_some() {
            if let Some(a) = anchor {
                if start.as_deref() == Some(a) {
                    on = true;
                } else if end.as_deref() == Some(a) {
                    on = false;
                }
            }
            continue;
        }
        if on {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// mdBook's id of a heading: lower case, letters, digits, `-` and `_`
/// kept, spaces as `-`, everything else dropped.
pub fn heading_id(heading: &str) -> String {
    heading
        .trim()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c.to_lowercase().next().unwrap_or(c)),
            _ => None,
        })
        .collect()
}

/// Lines outside fenced code, with inline code blanked, numbered from 1.
fn prose(text: &str) -> Vec<(usize, String)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut clean = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            }
            clean.push(if in_code { ' ' } else { c });
        }
        out.push((i + 1, clean));
    }
    out
}

/// The ids of a page's headings (`#`-style), with mdBook's `-1`, `-2` for repeats.
pub fn anchors(text: &str) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    for (_, line) in prose(text) {
        let t = line.trim_start();
        if t.starts_with('#') {
            let title = t.trim_start_matches('#');
            if title.starts_with(' ') {
                let id = heading_id(&title.replace(['`', '*'], ""));
                let mut unique = id.clone();
                let mut n = 1;
                while ids.contains(&unique) {
                    unique = format!("{id}-{n}");
                    n += 1;
                }
                ids.insert(unique);
            }
        }
    }
    ids
}

/// The targets of the Markdown links and images on a page, with their lines.
pub fn targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in prose(text) {
        let mut rest = line.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("").to_string();
            out.push((n, target));
            rest = &after[end..];
        }
    }
    out
}

fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// Check every link of `pages` against the files they name. A page of a
/// book (below a folder holding `SUMMARY.md`) links only inside its book:
/// mdBook publishes nothing else.
pub fn check(pages: &[PathBuf]) -> std::io::Result<Vec<Broken>> {
    let mut broken = Vec::new();
    for page in pages {
        let book = book_of(page);
        let text = expanded(page)?;
        for (line, target) in targets(&text) {
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (file, anchor) = target.split_once('#').map_or((target.as_str(), None), |(f, a)| (f, Some(a)));
            let dest = if file.is_empty() {
                normalise(page)
            } else {
                normalise(&page.parent().unwrap_or(Path::new(".")).join(file))
            };
            let bad = |why: String| Broken { page: page.clone(), line, target: target.clone(), why };
            if !dest.exists() {
                broken.push(bad("no such file".into()));
                continue;
            }
            if let Some(book) = book.as_ref().filter(|b| !dest.starts_with(b)) {
                broken.push(bad(format!("outside the book ({}): the published book has no such page", book.display())));
                continue;
            }
            if let Some(a) = anchor {
                let is_md = dest.extension().is_some_and(|x| x == "md");
                if is_md && !anchors(&expanded(&dest)?).contains(a) {
                    broken.push(bad(format!("no heading `{a}` in {}", dest.display())));
                }
            }
        }
    }
    Ok(broken)
}

/// The source folder of the book `page` belongs to: the nearest folder
/// above it with a `SUMMARY.md`.
fn book_of(page: &Path) -> Option<PathBuf> {
    let page = normalise(page);
    page.ancestors().skip(1).find(|d| d.join("SUMMARY.md").is_file()).map(Path::to_path_buf)
}

/// Every `.md` file below `dir`, sorted.
pub fn pages_below(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() {
            out.extend(pages_below(&p)?);
        } else if p.extension().is_some_and(|x| x == "md") {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_ids_follow_mdbook() {
        assert_eq!(heading_id("Behind a reverse proxy"), "behind-a-reverse-proxy");
        assert_eq!(heading_id("adviser serve: the study server"), "adviser-serve-the-study-server");
        assert_eq!(heading_id("LTLf syntax (v2)"), "ltlf-syntax-v2");
    }

    #[test]
    fn links_in_code_are_not_links() {
        let text = "See [a](a.md) and `[b](b.md)`.\n```\n[c](c.md)\n```\n![pic](img/x.png \"t\")\n";
        let t: Vec<String> = targets(text).into_iter().map(|(_, t)| t).collect();
        assert_eq!(t, ["a.md", "img/x.png"]);
    }

    #[test]
    fn repeated_headings_get_numbered_ids() {
        let ids = anchors("# A\n## Options\n## Options\n");
        assert!(ids.contains("options") && ids.contains("options-1"), "{ids:?}");
    }

    #[test]
    fn a_missing_page_and_a_missing_heading_are_reported_with_their_lines() {
        let dir = tempfile_dir();
        std::fs::write(dir.join("a.md"), "# A\n\n[ok](b.md#two) [gone](c.md)\n[bad](b.md#three)\n").unwrap();
        std::fs::write(dir.join("b.md"), "# One\n## Two\n").unwrap();
        let broken = check(&[dir.join("a.md")]).unwrap();
        let found: Vec<(usize, &str)> = broken.iter().map(|b| (b.line, b.target.as_str())).collect();
        assert_eq!(found, [(3, "c.md"), (4, "b.md#three")]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_book_page_links_only_inside_its_book() {
        let dir = tempfile_dir();
        std::fs::create_dir_all(dir.join("src")).unwrap();
        std::fs::write(dir.join("src/SUMMARY.md"), "- [A](a.md)\n").unwrap();
        std::fs::write(dir.join("NOTES.md"), "# Notes\n").unwrap();
        std::fs::write(dir.join("src/a.md"), "[in](SUMMARY.md) [out](../NOTES.md)\n").unwrap();
        let broken = check(&[dir.join("src/a.md")]).unwrap();
        assert_eq!(broken.len(), 1, "{broken:?}");
        assert!(broken[0].target == "../NOTES.md" && broken[0].why.contains("outside the book"));
        // The same link from outside a book is fine.
        std::fs::write(dir.join("README.md"), "[notes](NOTES.md)\n").unwrap();
        assert!(check(&[dir.join("README.md")]).unwrap().is_empty());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn includes_are_expanded_by_anchor() {
        let dir = tempfile_dir();
        std::fs::write(dir.join("arch.md"), "# Top\n<!-- ANCHOR: map -->\n## Map\n<!-- ANCHOR_END: map -->\n## Rest\n")
            .unwrap();
        std::fs::write(dir.join("page.md"), "{{#include arch.md:map}}\n").unwrap();
        let text = expanded(&dir.join("page.md")).unwrap();
        assert_eq!(text, "## Map\n");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// The repository's own book, README and ARCHITECTURE: no broken link.
    #[test]
    fn the_book_and_the_readme_have_no_broken_links() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut pages = pages_below(&root.join("docs/src")).unwrap();
        pages.push(root.join("README.md"));
        pages.push(root.join("ARCHITECTURE.md"));
        let broken = check(&pages).unwrap();
        let list: Vec<String> = broken.iter().map(|b| b.to_string()).collect();
        assert!(list.is_empty(), "broken links:\n{}", list.join("\n"));
    }

    /// The book's pages stay short enough to read (the contributing
    /// chapters counted with ARCHITECTURE.md's parts they include).
    #[test]
    fn no_page_of_the_book_is_over_400_lines() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for page in pages_below(&root.join("docs/src")).unwrap() {
            let lines = expanded(&page).unwrap().lines().count();
            assert!(lines <= 400, "{} has {lines} lines", page.display());
        }
    }

    fn tempfile_dir() -> PathBuf {
        let n = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
        let d = std::env::temp_dir().join(format!("adviser-links-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
