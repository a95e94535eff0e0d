//! `adviser serve` as a process: sessions posted from `adviser simulate
//! --session-seed` logs round-trip into an export that `adviser analyze`
//! reads; a `kill -9` in the middle of 50 participants' posting loses no
//! acknowledged line, and everyone finishes after the restart.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;

use loadgen::http::Client;
use serde_json::{Value, json};

use crate::adviser;

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A running `adviser serve`: killed when dropped, so that a test that
/// fails midway leaves no server behind to slow the next one.
pub struct Served(Child);

impl std::ops::Deref for Served {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Served {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Start `adviser serve` on a free port with `data`; returns the process and its address.
fn spawn(data: &Path) -> (Served, SocketAddr) {
    spawn_with(data, &[])
}

/// [`spawn`] with more arguments (`--database URL`).
pub fn spawn_with(data: &Path, extra: &[&str]) -> (Served, SocketAddr) {
    spawn_study(&repo().join("assets/studies/burger-study.toml"), data, extra)
}

/// [`spawn_with`] for another study file.
pub fn spawn_study(study: &Path, data: &Path, extra: &[&str]) -> (Served, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_adviser"))
        .arg("serve")
        .args(extra)
        .arg("--study")
        .arg(study)
        .arg("--data")
        .arg(data)
        .args(["--bind", "127.0.0.1:0", "--web"])
        .arg(data.join("no-web"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let mut lines = BufReader::new(out).lines();
    let addr = loop {
        let l = lines.next().expect("adviser serve printed its banner").unwrap();
        if let Some(rest) = l.strip_prefix("researcher page: http://") {
            break rest.trim_end_matches("/researcher").parse().unwrap();
        }
    };
    // Keep draining stdout so the server never blocks on it.
    std::thread::spawn(move || for _ in lines {});
    (Served(child), addr)
}

pub fn token(data: &Path) -> String {
    format!("Bearer {}", std::fs::read_to_string(data.join("researcher-token")).unwrap().trim())
}

fn answers() -> Value {
    json!({ "answers": study::questionnaire::example_answers(2, 3) })
}

/// Post the questionnaire and finish; both must succeed.
async fn answer_and_finish(c: &mut Client, session: &str) {
    let r = c.post(&format!("/api/sessions/{session}/questionnaire"), &answers()).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let r = c.post(&format!("/api/sessions/{session}/finish"), &json!({})).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
}

pub fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

#[test]
fn simulated_sessions_round_trip_through_the_server_into_analyze() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (mut child, addr) = spawn(&data);
    let scenario = repo().join("assets/scenarios/burger-study.toml");
    rt().block_on(async {
        let mut c = Client::new(addr);
        let mut printed = Vec::new();
        for i in 0..6 {
            let pid = format!("sim-{i}");
            let r = c.post("/api/sessions", &json!({ "participant_id": pid, "study_id": "S1" })).await.unwrap();
            assert_eq!(r.status, 201);
            let v = r.json();
            let (session, seed, condition) = (
                v["session"].as_str().unwrap().to_string(),
                v["seed"].as_u64().unwrap(),
                v["condition"].as_str().unwrap().to_string(),
            );
            let logs = dir.path().join("logs");
            let out = adviser(&[
                "simulate",
                "--scenario",
                scenario.to_str().unwrap(),
                "--condition",
                &condition,
                "--bot",
                if i % 2 == 0 { "compliant" } else { "ignorer" },
                "--session-seed",
                &seed.to_string(),
                "--participant-id",
                &pid,
                "--study-id",
                "S1",
                "--logs",
                logs.to_str().unwrap(),
                "--json",
            ]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let row: Value = serde_json::from_slice::<Value>(&out.stdout).unwrap()["participants"][0].clone();
            assert_eq!(row["seed"], seed);
            let text = std::fs::read_to_string(logs.join(format!("{pid}.jsonl"))).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            for chunk in (0..lines.len()).step_by(10) {
                let to = (chunk + 10).min(lines.len());
                let r = c
                    .post(
                        &format!("/api/sessions/{session}/log"),
                        &json!({ "from": chunk, "lines": &lines[chunk..to] }),
                    )
                    .await
                    .unwrap();
                assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
            }
            answer_and_finish(&mut c, &session).await;
            printed.push(row);
        }
        c.authorization = Some(token(&data));
        let csv = c.get("/api/export/sessions.csv").await.unwrap();
        assert_eq!(csv.status, 200);
        let file = dir.path().join("sessions.csv");
        std::fs::write(&file, &csv.body).unwrap();
        let mut reader = csv::Reader::from_path(&file).unwrap();
        let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
        let at = |n: &str| header.iter().position(|h| h == n).unwrap();
        let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 6);
        for p in &printed {
            let row = rows.iter().find(|r| r[0] == *p["participant_id"].as_str().unwrap()).unwrap();
            for (ours, theirs) in [
                ("steps_taken", "steps_taken"),
                ("safety_violated", "safety_violated"),
                ("human_burgers", "human_burgers"),
                ("robot_burgers", "robot_burgers"),
                ("collisions", "collisions"),
                ("advice_followed", "advice_followed"),
            ] {
                assert_eq!(row[at(ours)], p[theirs].to_string(), "{ours} of {}", p["participant_id"]);
            }
            assert_eq!(&row[at("study_id")], "S1");
            assert_eq!(&row[at("attention_check")], "False", "3 minutes is not the game's 2");
        }
        let out = adviser(&["analyze", file.to_str().unwrap(), "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let report: Value = serde_json::from_slice(&out.stdout).unwrap();
        let total: u64 = printed.iter().map(|p| p["safety_violated"].as_u64().unwrap()).sum();
        let sum: u64 = report["violations_total"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
        assert_eq!(sum, total);
    });
    child.kill().unwrap();
    let _ = child.wait();
}

#[test]
fn kill_9_while_fifty_participants_post_loses_no_acknowledged_line() {
    let _one_at_a_time = crate::heavy();
    kill_9_case(&[]);
}

#[test]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
fn kill_9_on_postgres_while_fifty_participants_post_loses_no_acknowledged_line() {
    let url = crate::postgres::scratch();
    kill_9_case(&["--database", &url]);
}

/// 50 participants post; the server is killed with SIGKILL once a third of
/// the lines are acknowledged and started again (on the same database).
fn kill_9_case(db: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (mut child, addr) = spawn_with(&data, db);
    let rt = rt();
    // The tables, as the game gets them.
    let kitchen = rt.block_on(async {
        let mut c = Client::new(addr);
        let t = c.get("/tables/burger-study.json").await.unwrap();
        Arc::new(
            kitchen::Kitchen::new(synthesis::Tables::from_json(&String::from_utf8_lossy(&t.body)).unwrap()).unwrap(),
        )
    });
    // 50 participants: sessions and their whole logs.
    let people: Vec<(String, Vec<String>)> = rt.block_on(async {
        let mut c = Client::new(addr);
        let mut out = Vec::new();
        for i in 0..50 {
            let r = c.post("/api/sessions", &json!({ "participant_id": format!("k{i}") })).await.unwrap();
            let v = r.json();
            let log = kitchen::simulate(
                &kitchen,
                v["condition"].as_str().unwrap().parse().unwrap(),
                kitchen::BotKind::Compliance(0.9),
                v["seed"].as_u64().unwrap(),
                &format!("k{i}"),
                300,
                kitchen::Options::default(),
            );
            out.push((
                v["session"].as_str().unwrap().to_string(),
                log.to_jsonl().lines().map(str::to_string).collect(),
            ));
        }
        out
    });
    // Everyone posts 5-line batches; the server is killed once a third is acknowledged.
    let total: usize = people.iter().map(|p| p.1.len()).sum();
    let progress = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let acked: Vec<usize> = rt.block_on(async {
        let mut tasks = Vec::new();
        for (session, lines) in people.clone() {
            let progress = Arc::clone(&progress);
            tasks.push(tokio::spawn(async move {
                let mut c = Client::new(addr);
                let mut acked = 0usize;
                while acked < lines.len() {
                    let to = (acked + 5).min(lines.len());
                    match c
                        .post(
                            &format!("/api/sessions/{session}/log"),
                            &json!({ "from": acked, "lines": &lines[acked..to] }),
                        )
                        .await
                    {
                        Ok(r) if r.status == 200 => {
                            let now = r.json()["stored"].as_u64().unwrap() as usize;
                            progress.fetch_add(now - acked, std::sync::atomic::Ordering::Relaxed);
                            acked = now;
                        }
                        Ok(r) => panic!("refused: {}", String::from_utf8_lossy(&r.body)),
                        Err(_) => break, // the server is gone
                    }
                    tokio::time::sleep(std::time::Duration::from_millis(2)).await;
                }
                acked
            }));
        }
        while progress.load(std::sync::atomic::Ordering::Relaxed) < total / 3 {
            tokio::time::sleep(std::time::Duration::from_millis(1)).await;
        }
        child.kill().unwrap(); // SIGKILL
        let mut out = Vec::new();
        for t in tasks {
            out.push(t.await.unwrap());
        }
        out
    });
    let _ = child.wait();
    let got: usize = acked.iter().sum();
    assert!(got > 0 && got < total, "the kill should land mid-way ({got} of {total} lines acknowledged)");
    // Restart on the same data: every acknowledged line is there; everyone resumes from `stored` and finishes.
    let (mut child, addr) = spawn_with(&data, db);
    rt.block_on(async {
        let mut c = Client::new(addr);
        for ((session, lines), acked) in people.iter().zip(&acked) {
            let s = c.get(&format!("/api/sessions/{session}")).await.unwrap().json();
            let stored = s["stored"].as_u64().unwrap() as usize;
            assert!(stored >= *acked, "{session}: {acked} lines acknowledged, {stored} stored");
            let r = c
                .post(&format!("/api/sessions/{session}/log"), &json!({ "from": stored, "lines": &lines[stored..] }))
                .await
                .unwrap();
            assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
            answer_and_finish(&mut c, session).await;
        }
        // Every stored log replays and is exactly what the participant sent.
        c.authorization = Some(token(&data));
        let all = c.get("/api/export/sessions.json?log=true").await.unwrap().json();
        let arr = all.as_array().unwrap();
        assert_eq!(arr.len(), 50);
        for s in arr {
            let lines: Vec<String> = serde_json::from_value(s["log"].clone()).unwrap();
            let sent = &people.iter().find(|p| p.0 == s["session"].as_str().unwrap()).unwrap().1;
            assert_eq!(&lines, sent);
            let log = kitchen::Log::from_jsonl(&(lines.join("\n") + "\n")).unwrap();
            kitchen::replay(&kitchen, &log).unwrap();
            assert_eq!(s["status"], "finished");
        }
    });
    child.kill().unwrap();
    let _ = child.wait();
}

/// A `RUST_LOG` that does not parse stops `adviser serve` before anything
/// starts: exit 2 and a message naming the variable, no data folder made.
#[test]
fn a_rust_log_that_does_not_parse_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let out = Command::new(env!("CARGO_BIN_EXE_adviser"))
        .args(["serve", "--bind", "127.0.0.1:0", "--data", data.to_str().unwrap()])
        .env("RUST_LOG", "=bogus")
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("RUST_LOG `=bogus`"), "{err}");
    assert!(!data.exists(), "nothing is made before the log is set up");
}

/// A `--trusted-proxy` that is no address or range stops `adviser serve`
/// before anything starts: exit 2, naming the flag and what is wrong.
#[test]
fn a_trusted_proxy_that_is_no_range_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    for (bad, want) in [("10.0.0.0/99", "prefix length must be from 0 to 32"), ("proxy.lab", "not an IP address")] {
        let out = Command::new(env!("CARGO_BIN_EXE_adviser"))
            .args(["serve", "--bind", "127.0.0.1:0", "--data", data.to_str().unwrap(), "--trusted-proxy", bad])
            .current_dir(repo())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--trusted-proxy") && err.contains(want), "{err}");
        assert!(!data.exists(), "nothing is made before the flags are read");
    }
}

/// Without `--data`, the server keeps its data in `study-data/live`, made
/// 0700 inside a `study-data` that git leaves readable to all: no warning on
/// a fresh clone. An earlier version's data in `study-data/` is used where it
/// is, with a warning that says how to move it: an upgrade never leaves a
/// study's data behind.
#[cfg(unix)]
#[test]
fn the_default_data_folder_is_private_and_an_earlier_versions_data_is_kept() {
    use std::io::Read;
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let clone = dir.path();
    std::fs::create_dir(clone.join("study-data")).unwrap();
    std::fs::set_permissions(clone.join("study-data"), std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::create_dir(clone.join("web")).unwrap();
    std::fs::write(clone.join("web/index.html"), "<html></html>").unwrap();
    let run = || {
        let mut child = Command::new(env!("CARGO_BIN_EXE_adviser"))
            .arg("serve")
            .arg("--study")
            .arg(repo().join("assets/studies/burger-study.toml"))
            .args(["--bind", "127.0.0.1:0", "--web", "web"])
            .current_dir(clone)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut banner = String::new();
        for l in lines.by_ref() {
            let l = l.unwrap();
            banner.push_str(&l);
            banner.push('\n');
            if l.starts_with("researcher page:") {
                break;
            }
        }
        child.kill().unwrap();
        child.wait().unwrap();
        let mut err = String::new();
        child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        (banner, err)
    };
    let (banner, err) = run();
    let live = clone.join("study-data/live");
    assert!(live.join("study.sqlite").exists() && live.join("researcher-token").exists(), "{banner}{err}");
    assert_eq!(std::fs::metadata(&live).unwrap().permissions().mode() & 0o777, 0o700);
    assert!(
        !banner.contains("warning:") && !err.contains("warning:"),
        "a fresh clone starts without a warning:\n{banner}{err}"
    );
    // An earlier version's default: the data right in study-data/.
    for f in ["study.sqlite", "researcher-token", "pilot-secret"] {
        std::fs::rename(live.join(f), clone.join("study-data").join(f)).unwrap();
    }
    for f in std::fs::read_dir(&live).unwrap() {
        let f = f.unwrap().path();
        std::fs::rename(&f, clone.join("study-data").join(f.file_name().unwrap())).unwrap();
    }
    std::fs::remove_dir(&live).unwrap();
    let (banner, err) = run();
    assert!(!live.exists(), "the earlier data is used where it is, no new empty study is made");
    assert!(err.contains("an earlier version") && err.contains("mkdir -m 700"), "{err}");
    assert!(banner.contains("database study-data/study.sqlite"), "the earlier database is the study's: {banner}");
}

/// `adviser serve --check`: the shipped study passes with its summary; a
/// study file with a fault stops at its FILE:LINE:COL with exit 2; neither
/// creates a data folder or a database.
#[test]
fn serve_check_summarises_a_good_study_and_places_a_fault_without_touching_data() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let scenarios = repo().join("assets/scenarios");
    let check = |study: &Path| {
        let args = ["--study", study.to_str().unwrap(), "--scenarios", scenarios.to_str().unwrap()];
        adviser(&[&["serve", "--check", "--data", data.to_str().unwrap()], &args[..]].concat())
    };
    let out = check(&repo().join("assets/studies/burger-study.toml"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("study `burger-study`") && stdout.contains(": ok"), "{stdout}");
    assert!(stdout.contains("least-limiting, next-move, no-advice") && stdout.contains("tables fnv1a64:"), "{stdout}");
    assert!(!data.exists(), "a check creates no data folder");

    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "id = \"x\"\ntitle = \"T\"\nscenario = \"burger-study\"\nconditions = [\"least-limiting\", \"nope\"]\n\
         duration_s = 60\nconsent = \"ok\"\n",
    )
    .unwrap();
    let out = check(&bad);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.toml:4:33: error: unknown condition `nope`"), "{stderr}");
    assert!(!data.exists());
}
