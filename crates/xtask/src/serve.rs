//! `cargo xtask serve`: the game and the book, then the study server in the foreground.

use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::cmd::{adviser, root};
use crate::web::web;

/// `cargo xtask serve [PORT] [ADVISER SERVE OPTIONS]`: the game, then the study server.
pub fn serve(args: &[String]) -> Result<()> {
    let root = root();
    let web = web()?;
    // The book at /docs; the study runs without it.
    if let Err(e) = crate::docs::book() {
        eprintln!("warning: the book is not built ({e:#}); /docs answers not_built");
    }
    let adviser = adviser(&root)?;
    let mut cmd = Command::new(adviser);
    cmd.arg("serve").arg("--web").arg(&web).current_dir(&root);
    let mut rest = args;
    if let Some(port) = args.first().and_then(|p| p.parse::<u16>().ok()) {
        cmd.arg("--bind").arg(format!("127.0.0.1:{port}"));
        rest = &args[1..];
    }
    cmd.args(rest);
    // Run it in the foreground; its exit status is ours.
    let status = cmd.status().context("adviser serve")?;
    if !status.success() {
        bail!("adviser serve exited with {status}");
    }
    Ok(())
}
