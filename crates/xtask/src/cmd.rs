//! What every task shares: the workspace root, running a command, building
//! the `adviser` binary, listing a folder's files.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

/// The workspace's root folder.
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("workspace root")
}

/// Run a command; its failure is an error naming it.
pub(crate) fn run(cmd: &mut Command) -> Result<()> {
    let status = cmd.status().with_context(|| format!("cannot run {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

/// Build the `adviser` binary (release) and give its path.
pub(crate) fn adviser(root: &Path) -> Result<PathBuf> {
    run(Command::new(env!("CARGO")).args(["build", "--release", "-p", "adviser-cli", "--locked"]).current_dir(root))?;
    Ok(root.join("target/release/adviser"))
}

/// Every file below `dir`, sorted.
pub(crate) fn walk(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() { out.extend(walk(&p)?) } else { out.push(p) }
    }
    out.sort();
    Ok(out)
}
