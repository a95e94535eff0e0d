//! `adviser serve --database postgres://...` as processes: two instances on
//! one database under `adviser loadtest`, one killed with SIGKILL mid-load
//! while the clients carry on against the other; `adviser migrate` from a
//! study's SQLite file; clear errors for addresses that cannot be used.
//! The PostgreSQL tests are ignored unless run with `--ignored` and
//! `ADVISER_TEST_POSTGRES` (`.ci/run` starts a throwaway cluster).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};

use loadgen::http::Client;
use serde_json::Value;

use crate::adviser;
use crate::serve::{rt, spawn_with, token};

/// A database of its own on the test server.
pub fn scratch() -> String {
    let base = std::env::var("ADVISER_TEST_POSTGRES").unwrap_or_else(|_| {
        panic!("this test needs PostgreSQL: set ADVISER_TEST_POSTGRES=postgres://USER@HOST:PORT/DB (.ci/pg-cluster)")
    });
    rt().block_on(store::scratch_database(&base, "adviser_cli")).unwrap()
}

fn export(addr: std::net::SocketAddr, data: &Path, path: &str) -> Vec<u8> {
    rt().block_on(async {
        let mut c = Client::new(addr);
        c.authorization = Some(token(data));
        let r = c.get(&format!("/api/export/{path}")).await.unwrap();
        assert_eq!(r.status, 200, "{path}: {}", String::from_utf8_lossy(&r.body));
        r.body.to_vec()
    })
}

/// Sessions per condition in a sessions.csv export.
fn per_condition(csv_text: &[u8]) -> BTreeMap<String, usize> {
    let mut r = csv::Reader::from_reader(csv_text);
    let at = r.headers().unwrap().iter().position(|h| h == "condition").unwrap();
    let mut out = BTreeMap::new();
    for rec in r.records() {
        *out.entry(rec.unwrap()[at].to_string()).or_insert(0) += 1;
    }
    out
}

#[test]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
fn two_instances_one_killed_mid_load_lose_nothing_and_stay_balanced() {
    let url = scratch();
    let dir = tempfile::tempdir().unwrap();
    let (data_a, data_b) = (dir.path().join("a"), dir.path().join("b"));
    let (mut a, addr_a) = spawn_with(&data_a, &["--database", &url]);
    let (mut b, addr_b) = spawn_with(&data_b, &["--database", &url]);
    // One token for both: the first instance made it, the second reads its hash from the database.
    std::fs::copy(data_a.join("researcher-token"), data_b.join("researcher-token")).unwrap();
    let participants = 90;
    let load = Command::new(env!("CARGO_BIN_EXE_adviser"))
        .args(["loadtest", "--url", &format!("http://{addr_a},http://{addr_b}")])
        .args(["--participants", &participants.to_string(), "--concurrency", "30", "--batch", "5"])
        .args(["--interval-ms", "20", "--max-seconds", "240", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Kill A once half of the participants have sessions: the first wave has finished, the next is posting.
    let started = std::time::Instant::now();
    loop {
        let n = per_condition(&export(addr_b, &data_b, "sessions.csv")).values().sum::<usize>();
        if n >= participants / 2 {
            break;
        }
        assert!(started.elapsed().as_secs() < 120, "the load did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    a.kill().unwrap(); // SIGKILL, mid-load
    let _ = a.wait();
    let out = load.wait_with_output().unwrap();
    let report: Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(report["lines_lost"], 0, "{report}");
    assert_eq!(report["completed"], participants, "every session finishes: {report}");
    assert!(report["retries"].as_u64().unwrap() > 0, "the kill was felt: {report}");
    // A comes back; both instances export the same bytes.
    let (mut a, addr_a) = spawn_with(&data_a, &["--database", &url]);
    for path in ["sessions.csv", "steps.csv", "sessions.json?log=true"] {
        assert!(export(addr_a, &data_a, path) == export(addr_b, &data_b, path), "{path} differs between instances");
    }
    // Assignment stayed balanced over both instances' sessions (all finished, so all count).
    let per = per_condition(&export(addr_b, &data_b, "sessions.csv"));
    assert_eq!(per.values().copied().collect::<Vec<_>>(), vec![30, 30, 30], "{per:?}");
    // Every stored log replays (the server checked each line; the export holds them whole).
    let all: Value = serde_json::from_slice(&export(addr_a, &data_a, "sessions.json?log=true")).unwrap();
    assert_eq!(all.as_array().unwrap().len(), participants);
    for s in all.as_array().unwrap() {
        assert_eq!(s["status"], "finished", "{}", s["session"]);
    }
    for c in [&mut a, &mut b] {
        c.kill().unwrap();
        let _ = c.wait();
    }
}

#[test]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
fn migrate_copies_a_sqlite_study_to_postgres_checked() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    // A study on SQLite: 12 participants through the server.
    let (mut child, addr) = spawn_with(&data, &[]);
    let out = adviser(&["loadtest", "--url", &format!("http://{addr}"), "--participants", "12", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let before: Vec<Vec<u8>> =
        ["sessions.csv", "steps.csv", "sessions.json?log=true"].iter().map(|p| export(addr, &data, p)).collect();
    child.kill().unwrap();
    let _ = child.wait();
    let url = scratch();
    let db = data.join("study.sqlite");
    let out = adviser(&["migrate", "--from", db.to_str().unwrap(), "--to", &url, "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &report["studies"]["burger-study"];
    assert_eq!((s["sessions"].as_u64(), s["copied"].as_u64(), s["present"].as_u64()), (Some(12), Some(12), Some(0)));
    assert!(s["lines"].as_u64().unwrap() > 12 * 100);
    // Again: nothing copied twice, and the check passes.
    let out = adviser(&["migrate", "--from", db.to_str().unwrap(), "--to", &url]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("0 copied, 12 there already"));
    // The same data folder on PostgreSQL: the token and the pilot links still hold, the exports are the same.
    let (mut child, addr) = spawn_with(&data, &["--database", &url]);
    let after: Vec<Vec<u8>> =
        ["sessions.csv", "steps.csv", "sessions.json?log=true"].iter().map(|p| export(addr, &data, p)).collect();
    assert!(before == after, "the exports differ after the migration");
    let secret = std::fs::read_to_string(data.join("pilot-secret")).unwrap();
    let key = server::pilot::PilotKey::from_hex(&secret).unwrap();
    rt().block_on(async {
        let mut c = Client::new(addr);
        let body = serde_json::json!({
            "participant_id": "pilot-after-migrate",
            "condition": "no-advice",
            "pilot": key.token("burger-study", kitchen::Condition::NoAdvice),
        });
        let r = c.post("/api/sessions", &body).await.unwrap();
        assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    });
    child.kill().unwrap();
    let _ = child.wait();
}

#[test]
fn database_addresses_that_cannot_be_used_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let study = crate::serve::repo().join("assets/studies/burger-study.toml");
    let serve = |db: &str| {
        Command::new(env!("CARGO_BIN_EXE_adviser"))
            .args(["serve", "--bind", "127.0.0.1:0", "--database", db, "--study"])
            .arg(&study)
            .arg("--data")
            .arg(&data)
            .output()
            .unwrap()
    };
    let out = serve("mysql://root:hunter2@localhost/db");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("expected postgres://") && !err.contains("hunter2"), "{err}");
    // Nothing listens on port 1.
    let out = serve("postgres://adviser:pw@127.0.0.1:1/study");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot connect to postgres://adviser:***@127.0.0.1:1/study"), "{err}");
    let out = adviser(&["migrate", "--from", "/nonexistent/study.sqlite", "--to", "copy.sqlite"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
    let out = adviser(&["migrate", "--from", "a.sqlite", "--to", "a.sqlite"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("the same database"));
}
