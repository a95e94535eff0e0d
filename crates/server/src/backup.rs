//! Backups of an SQLite study database while it runs (`backup_every_s` in
//! the study file): every so often an online copy (SQLite's backup, the
//! secrets left out, mode 0600) into `DATA/backups/`, written under a
//! temporary name and renamed when complete, so that a file with a
//! backup's name is always a whole backup; the newest `backup_keep` are
//! kept. `adviser verify` checks one.

use std::path::{Path, PathBuf};
use std::time::Duration;

use store::Store;

/// A backup's file name: the study, then its UTC time to the millisecond,
/// sortable (`burger-study-20261221T054512.123Z.sqlite`).
pub fn backup_name(study: &str, now_ms: i64) -> String {
    let iso = study::rows::iso8601(now_ms); // 2026-12-21T05:45:12.123Z
    let compact: String = iso.chars().filter(|c| *c != '-' && *c != ':').collect();
    format!("{study}-{compact}.sqlite")
}

/// The backups of `study` in `dir`, oldest first.
pub fn backups(dir: &Path, study: &str) -> std::io::Result<Vec<PathBuf>> {
    let prefix = format!("{study}-");
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n.strip_prefix(&prefix)
                    .and_then(|rest| rest.strip_suffix("Z.sqlite"))
                    .is_some_and(|t| t.len() == 19 && t.as_bytes()[8] == b'T' && t.as_bytes()[15] == b'.')
            })
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Make one backup of `store` in `dir` and drop all but the newest `keep`.
pub async fn backup_once(store: &Store, dir: &Path, study: &str, keep: u32) -> Result<PathBuf, String> {
    crate::start::private_folder(dir).map_err(|e| format!("cannot make {}: {e}", dir.display()))?;
    let name = backup_name(study, study::ids::now_ms());
    let dest = dir.join(&name);
    let partial = dir.join(format!(".partial-{name}"));
    let _ = std::fs::remove_file(&partial);
    if let Err(e) = store.sqlite_copy(partial.clone()).await {
        let _ = std::fs::remove_file(&partial);
        return Err(format!("the backup into {} failed: {e}", partial.display()));
    }
    std::fs::rename(&partial, &dest).map_err(|e| format!("cannot rename {} to {}: {e}", partial.display(), name))?;
    let all = backups(dir, study).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    for old in all.iter().take(all.len().saturating_sub(keep as usize)) {
        if let Err(e) = std::fs::remove_file(old) {
            tracing::warn!("cannot remove the old backup {}: {e}", old.display());
        }
    }
    Ok(dest)
}

/// Back up every `every` until `stopping` turns true.
pub async fn run(
    store: Store,
    dir: PathBuf,
    study: String,
    every: Duration,
    keep: u32,
    mut stopping: tokio::sync::watch::Receiver<bool>,
) {
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    tick.tick().await; // the first tick is now: the first backup comes after one interval
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = stopping.wait_for(|s| *s) => return,
        }
        match backup_once(&store, &dir, &study, keep).await {
            Ok(p) => tracing::info!("backup {}", p.display()),
            Err(e) => tracing::error!("{e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backup_names_sort_by_time_and_only_they_are_listed() {
        assert_eq!(backup_name("s", 0), "s-19700101T000000.000Z.sqlite");
        let a = backup_name("s", 1_766_296_000_000);
        let b = backup_name("s", 1_766_296_001_000);
        assert!(a < b, "{a} {b}");
        let dir = tempfile::tempdir().unwrap();
        for n in [
            a.as_str(),
            b.as_str(),
            "s-notes.sqlite",
            ".partial-s-19700101T000000.000Z.sqlite",
            "t-19700101T000000.000Z.sqlite",
        ] {
            std::fs::write(dir.path().join(n), "").unwrap();
        }
        let names: Vec<String> = backups(dir.path(), "s")
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, [a, b]);
    }
}
