//! A test server, participants that play through the API, and helpers.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use kitchen::{BotKind, Condition, Kitchen, Log};
use loadgen::http::{Client, Reply};
use serde_json::{Value, json};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A study file for tests (inline consent), with extra lines appended.
pub fn study_toml(extra: &str) -> String {
    format!(
        "id = \"test-study\"\ntitle = \"Test study\"\nscenario = \"burger-study\"\n\
         conditions = [\"least-limiting\", \"next-move\", \"no-advice\"]\nduration_s = 120\n\
         consent = \"I agree <b>now</b>.\"\n{extra}\n"
    )
}

/// Write `study` as `DIR/study.toml` and configure a server for it: data in
/// `DIR/data`, a free loopback port, the shipped scenarios.
pub fn test_config(dir: &Path, study: &str) -> server::Config {
    let path = dir.join("study.toml");
    std::fs::write(&path, study).unwrap();
    let mut config = server::Config::new(&path, dir.join("data"));
    config.bind = "127.0.0.1:0".parse().unwrap();
    config.scenarios = repo().join("assets/scenarios");
    config
}

pub struct TestServer {
    pub addr: SocketAddr,
    pub token: String,
    pub dir: tempfile::TempDir,
    pub kitchen: Arc<Kitchen>,
    /// The pilot link token for the study's first condition.
    pub pilot_token: String,
    /// What the server warned about at start.
    pub warnings: Vec<String>,
    /// What `adviser serve` would print at start.
    pub banner: String,
    pub state: Arc<server::AppState>,
    task: tokio::task::JoinHandle<()>,
}

impl TestServer {
    pub async fn start(study: &str) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        TestServer::start_in(dir, study).await
    }

    pub async fn start_in(dir: tempfile::TempDir, study: &str) -> TestServer {
        TestServer::start_with(dir, study, None).await
    }

    /// A server on `database` (another instance's, say), data in a folder of its own.
    pub async fn start_on(study: &str, database: store::Database) -> TestServer {
        TestServer::start_with(tempfile::tempdir().unwrap(), study, Some(database)).await
    }

    /// [`TestServer::start_in`], or why the server refused to start.
    pub async fn try_start_in(dir: tempfile::TempDir, study: &str) -> Result<TestServer, server::StartError> {
        TestServer::try_start_with(dir, study, None).await
    }

    async fn start_with(dir: tempfile::TempDir, study: &str, database: Option<store::Database>) -> TestServer {
        TestServer::try_start_with(dir, study, database).await.unwrap()
    }

    async fn try_start_with(
        dir: tempfile::TempDir,
        study: &str,
        database: Option<store::Database>,
    ) -> Result<TestServer, server::StartError> {
        let mut config = test_config(dir.path(), study);
        config.web = dir.path().join("web");
        config.database = database;
        let s = server::Server::start(config).await?;
        // A second instance on a shared database has no token file of its own (the first made the token).
        let token = std::fs::read_to_string(dir.path().join("data/researcher-token"))
            .map(|t| t.trim().to_string())
            .unwrap_or_default();
        let addr = s.addr;
        let kitchen = Arc::clone(s.state.versions.current().kitchen());
        let pilot_token = s.state.pilot.token(&s.state.study.id, s.state.study.conditions[0]);
        let warnings = s.warnings.clone();
        let banner = s.banner();
        let state = Arc::clone(&s.state);
        let task = tokio::spawn(async move {
            s.serve().await.unwrap();
        });
        Ok(TestServer { addr, token, dir, kitchen, pilot_token, warnings, banner, state, task })
    }

    /// Stop serving and hand back the data folder.
    pub async fn stop(self) -> tempfile::TempDir {
        self.state.shutdown();
        self.task.abort();
        let _ = self.task.await;
        // Let the writer finish what it has (it stops when the state is dropped).
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        self.dir
    }

    pub fn client(&self) -> Client {
        Client::new(self.addr)
    }

    pub fn researcher(&self) -> Client {
        let mut c = Client::new(self.addr);
        c.authorization = Some(format!("Bearer {}", self.token));
        c
    }
}

/// A participant's session as the server assigned it.
#[derive(Clone, Debug)]
pub struct Assigned {
    pub session: String,
    pub condition: Condition,
    pub seed: u64,
    pub pid: String,
}

pub async fn create(c: &mut Client, pid: &str) -> (Reply, Option<Assigned>) {
    let r = c.post("/api/sessions", &json!({ "participant_id": pid })).await.unwrap();
    let v = r.json();
    let a = v["session"].as_str().map(|s| Assigned {
        session: s.to_string(),
        condition: v["condition"].as_str().unwrap().parse().unwrap(),
        seed: v["seed"].as_u64().unwrap(),
        pid: pid.to_string(),
    });
    (r, a)
}

/// The log a bot plays for an assigned session (what the game would send).
pub fn play(kitchen: &Arc<Kitchen>, a: &Assigned, bot: BotKind, steps: u32) -> Log {
    kitchen::simulate(kitchen, a.condition, bot, a.seed, &a.pid, steps, kitchen::Options::default())
}

pub fn lines(log: &Log) -> Vec<String> {
    log.to_jsonl().lines().map(str::to_string).collect()
}

pub async fn post_lines(c: &mut Client, session: &str, from: usize, lines: &[String]) -> Reply {
    c.post(&format!("/api/sessions/{session}/log"), &json!({ "from": from, "lines": lines })).await.unwrap()
}

pub fn answers() -> Value {
    let mut a = study::questionnaire::example_answers(4, 2);
    a.insert("Age".into(), 33.into());
    a.insert("Gender".into(), "Female".into());
    Value::Object(a)
}

/// Pass a sound session's sound check: the tones it asks for, heard.
pub async fn hear_sound_check(c: &mut Client, a: &Assigned) {
    let path = format!("/api/sessions/{}/sound-check", a.session);
    let tones = c.get(&path).await.unwrap().json()["tones"].as_u64().expect("a sound check");
    let r = c.post(&path, &json!({ "answer": tones, "audio": "running" })).await.unwrap();
    assert_eq!((r.status, r.json()["heard"].as_bool()), (200, Some(true)), "{}", String::from_utf8_lossy(&r.body));
}

/// Post a whole log in batches, answer, finish; returns the completion reply.
pub async fn complete(c: &mut Client, a: &Assigned, lines: &[String], batch: usize) -> Reply {
    let mut from = 0;
    while from < lines.len() {
        let to = (from + batch).min(lines.len());
        let r = post_lines(c, &a.session, from, &lines[from..to]).await;
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        from = to;
    }
    let r =
        c.post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": answers() })).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    c.post(&format!("/api/sessions/{}/finish", a.session), &json!({})).await.unwrap()
}

pub async fn stored(c: &mut Client, session: &str) -> u64 {
    c.get(&format!("/api/sessions/{session}")).await.unwrap().json()["stored"].as_u64().unwrap()
}

/// Parse CSV text into header and rows.
pub fn csv_rows(text: &[u8]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_reader(text);
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r.records().map(|x| x.unwrap().iter().map(str::to_string).collect()).collect();
    (header, rows)
}

pub fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}
