//! `cargo xtask docs`: the book. Regenerates its reference pages from the
//! code (`adviser reference`), checks every internal link, and builds it
//! with mdBook into `target/book` (which `adviser serve` serves at `/docs`).

use std::path::PathBuf;
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::cmd::{adviser, root, run};
use crate::links;

/// Build the book; returns its folder.
pub fn docs() -> Result<PathBuf> {
    let root = root();
    let adviser = adviser(&root)?;
    run(Command::new(&adviser).arg("reference").arg(root.join("docs/src/reference")))?;
    let mut pages = links::pages_below(&root.join("docs/src")).context("reading docs/src")?;
    pages.push(root.join("README.md"));
    pages.push(root.join("ARCHITECTURE.md"));
    let broken = links::check(&pages)?;
    if !broken.is_empty() {
        for b in &broken {
            eprintln!("{b}");
        }
        bail!("{} broken link(s) in the book", broken.len());
    }
    let out = book()?;
    println!("built {} ({} pages checked, no broken link)", out.display(), pages.len());
    Ok(out)
}

/// Build the book as it is (no regeneration, no link check) into `target/book`.
pub fn book() -> Result<PathBuf> {
    let root = root();
    let book =
        mdbook_driver::MDBook::load(root.join("docs")).map_err(|e| anyhow::anyhow!("loading the book: {e:#}"))?;
    book.build().map_err(|e| anyhow::anyhow!("building the book: {e:#}"))?;
    let out = root.join("target/book");
    if !out.join("index.html").is_file() {
        bail!("mdBook wrote no {}", out.join("index.html").display());
    }
    Ok(out)
}
