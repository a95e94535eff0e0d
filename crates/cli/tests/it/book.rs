//! The book (`docs/`): its generated reference pages match the code, and
//! every shell example in it runs.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn the_reference_pages_are_what_the_code_generates() {
    let dir = root().join("docs/src/reference");
    let out = super::adviser(&["reference", "--check", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "the book's reference pages are stale; run `cargo xtask docs`:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A fenced `sh` block: its page, first line and text, and whether a
/// `<!-- not run: why -->` line above it exempts it (with a reason).
#[derive(Debug)]
struct Example {
    page: PathBuf,
    line: usize,
    script: String,
    not_run: Option<String>,
}

fn examples(page: &Path) -> Vec<Example> {
    let text = std::fs::read_to_string(page).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() == "```sh" {
            let start = i;
            let mut script = String::new();
            i += 1;
            while i < lines.len() && lines[i].trim() != "```" {
                script.push_str(lines[i]);
                script.push('\n');
                i += 1;
            }
            let not_run = start
                .checked_sub(1)
                .and_then(|p| lines[p].trim().strip_prefix("<!-- not run:"))
                .map(|r| r.trim_end_matches("-->").trim().to_string());
            out.push(Example { page: page.to_path_buf(), line: start + 1, script, not_run });
        }
        i += 1;
    }
    out
}

fn pages(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(pages(&p));
        } else if p.extension().is_some_and(|x| x == "md") {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn every_shell_example_in_the_book_runs_or_says_why_not() {
    let root = root().canonicalize().unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_adviser")).parent().unwrap().to_path_buf();
    let all: Vec<Example> = pages(&root.join("docs/src")).iter().flat_map(|p| examples(p)).collect();
    assert!(all.len() >= 15, "the book has its shell examples ({} found)", all.len());
    let mut ran = 0;
    let mut failures = Vec::new();
    // A page's examples run in order in one scratch folder (a walkthrough's
    // later steps use the files its earlier ones made), with the
    // repository's assets and example data.
    let mut scratch: Option<(PathBuf, tempfile::TempDir)> = None;
    for ex in &all {
        let at = format!("{}:{}", ex.page.strip_prefix(&root).unwrap_or(&ex.page).display(), ex.line);
        if let Some(why) = &ex.not_run {
            assert!(!why.is_empty(), "{at}: a `not run` mark needs its reason");
            continue;
        }
        if scratch.as_ref().is_none_or(|(page, _)| *page != ex.page) {
            let dir = tempfile::tempdir().unwrap();
            for shared in ["assets", "study-data"] {
                std::os::unix::fs::symlink(root.join(shared), dir.path().join(shared)).unwrap();
            }
            scratch = Some((ex.page.clone(), dir));
        }
        let dir = &scratch.as_ref().unwrap().1;
        let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
        let out = Command::new("bash")
            .args(["-euo", "pipefail", "-c", &ex.script])
            .current_dir(dir.path())
            .env("PATH", path)
            .output()
            .expect("bash runs");
        ran += 1;
        if !out.status.success() {
            failures.push(format!(
                "{at}: exited with {}\n{}\n{}",
                out.status,
                ex.script,
                String::from_utf8_lossy(&out.stderr)
            ));
        }
    }
    assert!(failures.is_empty(), "book examples that fail:\n{}", failures.join("\n"));
    assert!(ran >= 5, "at least the quick start's, the kitchen's, the simulation's and the analysis's examples run");
}
