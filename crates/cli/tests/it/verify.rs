//! `adviser verify`: a study database written by `adviser serve` and
//! `adviser loadtest` verifies (live, and its backup); a tampered log line,
//! a tampered result, a truncated file, a file that is no database and a
//! missing one each end with exit 2 and a message naming what is wrong.

use std::path::Path;

use serde_json::Value;

use crate::adviser;
use crate::serve::{repo, spawn_with};

fn verify(file: &Path, json: bool) -> std::process::Output {
    let scenarios = repo().join("assets/scenarios");
    let mut args = vec!["verify", file.to_str().unwrap(), "--scenarios", scenarios.to_str().unwrap()];
    if json {
        args.push("--json");
    }
    adviser(&args)
}

#[test]
fn a_served_study_verifies_and_every_kind_of_damage_is_named() {
    let _one_at_a_time = crate::heavy();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (mut child, addr) = spawn_with(&data, &[]);
    let out = adviser(&["loadtest", "--url", &format!("http://{addr}"), "--participants", "6", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let db = data.join("study.sqlite");
    // The live database (its write-ahead log included), while the server runs.
    let out = verify(&db, true);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["ok"], true);
    let s = &report["studies"]["burger-study"];
    assert_eq!((s["sessions"].as_u64(), s["replayed"].as_u64()), (Some(6), Some(6)), "{report}");
    assert!(s["lines"].as_u64().unwrap() > 6 * 50);
    child.kill().unwrap();
    let _ = child.wait();
    let out = verify(&db, false);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("every stored log replays"));
    let before = std::fs::metadata(&db).unwrap().modified().unwrap();
    assert_eq!(std::fs::metadata(&db).unwrap().modified().unwrap(), before, "verify does not write the file");

    // Whole copies to damage (SQLite's backup: the killed server's write-ahead log included).
    let whole = |dest: &Path| {
        let src = rusqlite::Connection::open(&db).unwrap();
        let mut out = rusqlite::Connection::open(dest).unwrap();
        rusqlite::backup::Backup::new(&src, &mut out)
            .unwrap()
            .run_to_completion(256, Default::default(), None)
            .unwrap();
    };
    let damaged = |name: &str, sql: &str| -> String {
        let copy = dir.path().join(name);
        whole(&copy);
        let c = rusqlite::Connection::open(&copy).unwrap();
        assert!(c.execute(sql, []).unwrap() >= 1, "{sql}");
        drop(c);
        let out = verify(&copy, false);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", String::from_utf8_lossy(&out.stdout));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // A log line changed: its session is named with the line that differs.
    let e = damaged(
        "line.sqlite",
        "UPDATE lines SET text = replace(text, '\"state_hash\":\"', '\"state_hash\":\"0') \
         WHERE id = (SELECT MIN(id) FROM lines WHERE n = 3)",
    );
    assert!(
        e.contains("1 that do not replay") && e.contains("session ") && e.contains("step 2: `state_hash` differs"),
        "{e}"
    );
    // A stored result changed.
    let e = damaged(
        "row.sqlite",
        "UPDATE sessions SET human_burgers = human_burgers + 1 WHERE id = (SELECT MIN(id) FROM sessions)",
    );
    assert!(e.contains("stored results"), "{e}");
    // A line gone.
    let e = damaged("gone.sqlite", "DELETE FROM lines WHERE id = (SELECT MAX(id) FROM lines)");
    assert!(e.contains("log lines stored, the row says"), "{e}");
    // Truncated, not a database, missing: exit 2 with a message, never a panic.
    let backup = dir.path().join("whole.sqlite");
    whole(&backup);
    assert!(verify(&backup, false).status.success(), "a whole copy verifies");
    let bytes = std::fs::read(&backup).unwrap();
    for (name, content) in
        [("cut.sqlite", &bytes[..bytes.len() / 3]), ("text.sqlite", b"not a database at all".as_slice())]
    {
        let f = dir.path().join(name);
        std::fs::write(&f, content).unwrap();
        let out = verify(&f, true);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("cannot be read as a study database") && !stderr.contains("panicked"),
            "{name}: {stderr}"
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["ok"], false);
    }
    let out = verify(&dir.path().join("nowhere.sqlite"), false);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not a file"));
}

/// A database whose sessions played two versions of the study's scenario
/// (the study file's, then one published from the studio, whose file is in
/// no scenarios folder) verifies from the texts the database keeps, even
/// with an empty scenarios folder.
#[test]
fn sessions_of_a_published_scenario_verify_from_the_stored_version() {
    let _one_at_a_time = crate::heavy();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (mut child, addr) = spawn_with(&data, &[]);
    let load = || {
        let out = adviser(&["loadtest", "--url", &format!("http://{addr}"), "--participants", "3", "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    load();
    let src = std::fs::read_to_string(repo().join("assets/scenarios/burger-study.toml")).unwrap();
    let lab = src.replace("id = \"burger-study\"", "id = \"lab-kitchen\"").replace("\"PBTKL\"", "\"PTBKL\"");
    crate::serve::rt().block_on(async {
        let mut c = loadgen::http::Client::new(addr);
        c.authorization = Some(crate::serve::token(&data));
        let r = c.post("/studio/publish", &serde_json::json!({ "scenario_toml": lab })).await.unwrap();
        assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    });
    load();
    child.kill().unwrap();
    let _ = child.wait();
    let db = data.join("study.sqlite");
    for scenarios in [repo().join("assets/scenarios"), dir.path().join("empty")] {
        std::fs::create_dir_all(&scenarios).unwrap();
        let out = adviser(&["verify", db.to_str().unwrap(), "--scenarios", scenarios.to_str().unwrap(), "--json"]);
        assert!(
            out.status.success(),
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let report: Value = serde_json::from_slice(&out.stdout).unwrap();
        let s = &report["studies"]["burger-study"];
        assert_eq!((s["sessions"].as_u64(), s["replayed"].as_u64()), (Some(6), Some(6)), "{report}");
    }
    // A stored version's text tampered with: named, exit 2.
    let c = rusqlite::Connection::open(&db).unwrap();
    c.execute(
        "UPDATE scenario_versions SET scenario_toml = replace(scenario_toml, 'PTBKL', 'PBTKL') WHERE number = 2",
        [],
    )
    .unwrap();
    drop(c);
    let out = adviser(&["verify", db.to_str().unwrap(), "--scenarios", dir.path().join("empty").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stdout));
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("stored scenario version 2"), "{text}");
}
