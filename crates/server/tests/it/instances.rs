//! Several `adviser serve` instances on one PostgreSQL database: any
//! instance takes any request of a participant, a batch sent to two at once
//! is stored once, assignment is balanced over the instances' sessions
//! together, and every export is the same from either. Ignored without
//! PostgreSQL (see `store`).

use std::sync::Arc;

use kitchen::BotKind;
use loadgen::http::Client;
use serde_json::json;

use crate::store::postgres_database;
use crate::support::{TestServer, answers, create, csv_rows, lines, play, post_lines, stored, study_toml};

async fn pair() -> (TestServer, TestServer) {
    let db = postgres_database().await;
    let a = TestServer::start_on(&study_toml(""), db.clone()).await;
    let b = TestServer::start_on(&study_toml(""), db).await;
    assert!(!a.token.is_empty(), "the first instance makes the token");
    assert!(b.token.is_empty(), "the second finds it in the database and has no file of its own");
    (a, b)
}

fn with_token(c: Client, token: &str) -> Client {
    let mut c = c;
    c.authorization = Some(format!("Bearer {token}"));
    c
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn a_participant_moves_between_instances_mid_session() {
    let (a, b) = pair().await;
    let (mut ca, mut cb) = (a.client(), b.client());
    let (r, s) = create(&mut ca, "mover").await;
    assert_eq!(r.status, 201);
    let s = s.unwrap();
    // Resumed on the other instance: the same session.
    let (r, again) = create(&mut cb, "mover").await;
    assert_eq!((r.status, again.unwrap().session), (200, s.session.clone()));
    let log = lines(&play(&a.kitchen, &s, BotKind::Compliance(0.8), 120));
    // Batches alternate between the instances; each holds a cache the other makes stale.
    let mut from = 0;
    let mut turn = 0;
    while from < log.len() {
        let to = (from + 7).min(log.len());
        let c = if turn % 2 == 0 { &mut ca } else { &mut cb };
        let r = post_lines(c, &s.session, from, &log[from..to]).await;
        assert_eq!(r.status, 200, "batch at {from}: {}", String::from_utf8_lossy(&r.body));
        assert_eq!(r.json()["stored"], to);
        from = to;
        turn += 1;
    }
    assert_eq!(stored(&mut ca, &s.session).await as usize, log.len());
    let r = cb.post(&format!("/api/sessions/{}/questionnaire", s.session), &json!({ "answers": answers() })).await;
    assert_eq!(r.unwrap().status, 200);
    // Finished on the instance that did not see the answers arrive.
    let r = ca.post(&format!("/api/sessions/{}/finish", s.session), &json!({})).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let code = r.json()["completion_code"].as_str().unwrap().to_string();
    let r = cb.post(&format!("/api/sessions/{}/finish", s.session), &json!({})).await.unwrap();
    assert_eq!(r.json()["completion_code"], code, "finishing again on the other gives the same code");
    // Every export is the same from either instance (one token for both).
    let (mut ra, mut rb) = (with_token(a.client(), &a.token), with_token(b.client(), &a.token));
    for path in ["sessions.csv", "steps.csv", "sessions.json?log=true", "study.sqlite"] {
        let x = ra.get(&format!("/api/export/{path}")).await.unwrap();
        let y = rb.get(&format!("/api/export/{path}")).await.unwrap();
        assert_eq!((x.status, y.status), (200, 200), "{path}");
        assert_eq!(x.body, y.body, "{path} differs between the instances");
    }
    // The researcher page's data, from either instance.
    for path in ["overview", "funnel", "sessions?limit=10", "analysis"] {
        let x = ra.get(&format!("/api/researcher/{path}")).await.unwrap();
        let y = rb.get(&format!("/api/researcher/{path}")).await.unwrap();
        assert_eq!((x.status, y.status), (200, 200), "{path}: {}", String::from_utf8_lossy(&y.body));
        if path.starts_with("sessions") {
            assert_eq!(x.json(), y.json(), "{path}");
        }
    }
    let (h, rows) = csv_rows(&ra.get("/api/export/sessions.csv").await.unwrap().body);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][crate::support::col(&h, "status")], "finished");
    // A pilot link that one instance prints works on the other: one secret, in the database.
    assert_eq!(a.pilot_token, b.pilot_token);
    let body = json!({ "participant_id": "pilot-1", "condition": "least-limiting", "pilot": a.pilot_token });
    let r = cb.post("/api/sessions", &body).await.unwrap();
    assert_eq!((r.status, r.json()["pilot"].as_bool()), (201, Some(true)), "{}", String::from_utf8_lossy(&r.body));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn one_batch_sent_to_two_instances_at_once_is_stored_once() {
    let (a, b) = pair().await;
    let (r, s) = create(&mut a.client(), "twice").await;
    assert_eq!(r.status, 201);
    let s = s.unwrap();
    let log = Arc::new(lines(&play(&a.kitchen, &s, BotKind::Compliant, 150)));
    let mut from = 0;
    while from < log.len() {
        let to = (from + 10).min(log.len());
        let mut tasks = Vec::new();
        for addr in [a.addr, b.addr, a.addr, b.addr] {
            let (log, key) = (Arc::clone(&log), s.session.clone());
            tasks.push(tokio::spawn(async move {
                let mut c = Client::new(addr);
                post_lines(&mut c, &key, from, &log[from..to]).await
            }));
        }
        for t in tasks {
            let r = t.await.unwrap();
            // Every copy is acknowledged: stored by one, found identical by the others.
            assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
            assert_eq!(r.json()["stored"], to);
        }
        from = to;
    }
    let mut c = with_token(b.client(), &a.token);
    let all = c.get("/api/export/sessions.json?log=true").await.unwrap().json();
    let held: Vec<String> = serde_json::from_value(all[0]["log"].clone()).unwrap();
    assert_eq!(held, *log, "no line twice, none missing");
    // A different batch at a line already held is refused on either instance.
    let mut other = log[5].clone();
    other = other.replacen("\"index\":", "\"index\": ", 1);
    for addr in [a.addr, b.addr] {
        let r = post_lines(&mut Client::new(addr), &s.session, 5, &[other.clone()]).await;
        assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("conflict")));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn assignment_is_balanced_over_both_instances_and_withdrawal_reaches_both() {
    let (a, b) = pair().await;
    let mut tasks = Vec::new();
    for i in 0..60 {
        let addr = if i % 2 == 0 { a.addr } else { b.addr };
        tasks.push(tokio::spawn(async move {
            let mut c = Client::new(addr);
            let (r, s) = create(&mut c, &format!("b{i}")).await;
            assert_eq!(r.status, 201);
            (s.unwrap(), addr)
        }));
    }
    let mut per = std::collections::BTreeMap::new();
    let mut sessions = Vec::new();
    for t in tasks {
        let (s, addr) = t.await.unwrap();
        *per.entry(s.condition.name()).or_insert(0) += 1;
        sessions.push((s, addr));
    }
    assert_eq!(per.values().copied().collect::<Vec<_>>(), vec![20, 20, 20], "{per:?}");
    // B holds the session in its cache; A withdraws it; B knows at once.
    let (s, _) = &sessions[0];
    let log = lines(&play(&a.kitchen, s, BotKind::Compliant, 20));
    assert_eq!(post_lines(&mut b.client(), &s.session, 0, &log[..5]).await.status, 200);
    let r = with_token(a.client(), &a.token).request("DELETE", &format!("/api/sessions/{}", s.session), None).await;
    assert_eq!(r.unwrap().status, 200);
    let r = post_lines(&mut b.client(), &s.session, 5, &log[5..10]).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("unknown_session")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn an_instance_with_another_study_file_is_warned_about() {
    let db = postgres_database().await;
    let a = TestServer::start_on(&study_toml(""), db.clone()).await;
    let same = TestServer::start_on(&study_toml(""), db.clone()).await;
    assert!(a.warnings.is_empty() && same.warnings.is_empty(), "{:?} {:?}", a.warnings, same.warnings);
    let other = TestServer::start_on(&study_toml("max_participants = 5"), db).await;
    assert!(
        other.warnings.iter().any(|w| w.contains("every instance on one database must run the same files")),
        "{:?}",
        other.warnings
    );
}

/// A TCP proxy between a server and PostgreSQL that can cut every
/// connection (and refuse new ones) and bring the database back.
struct Proxy {
    port: u16,
    up: Arc<std::sync::atomic::AtomicBool>,
    conns: Arc<std::sync::Mutex<Vec<tokio::task::JoinHandle<()>>>>,
}

impl Proxy {
    async fn to(target: std::net::SocketAddr) -> Proxy {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let port = listener.local_addr().unwrap().port();
        let up = Arc::new(std::sync::atomic::AtomicBool::new(true));
        let conns = Arc::new(std::sync::Mutex::new(Vec::new()));
        let (up2, conns2) = (Arc::clone(&up), Arc::clone(&conns));
        tokio::spawn(async move {
            loop {
                let Ok((mut inbound, _)) = listener.accept().await else { return };
                if !up2.load(std::sync::atomic::Ordering::SeqCst) {
                    continue; // dropped: the database is away
                }
                let Ok(mut outbound) = tokio::net::TcpStream::connect(target).await else { continue };
                let h = tokio::spawn(async move {
                    let _ = tokio::io::copy_bidirectional(&mut inbound, &mut outbound).await;
                });
                conns2.lock().unwrap().push(h);
            }
        });
        Proxy { port, up, conns }
    }

    fn cut(&self) {
        self.up.store(false, std::sync::atomic::Ordering::SeqCst);
        for h in self.conns.lock().unwrap().drain(..) {
            h.abort();
        }
    }

    fn restore(&self) {
        self.up.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn a_database_outage_is_answered_503_and_nothing_is_lost() {
    let store::Database::Postgres(url) = postgres_database().await else { unreachable!() };
    // postgres://USER@HOST:PORT/DB, through the proxy.
    let (head, db) = url.rsplit_once('/').unwrap();
    let (auth, hostport) = head.rsplit_once('@').unwrap();
    let target: std::net::SocketAddr = hostport.parse().unwrap();
    let proxy = Proxy::to(target).await;
    let via = format!("{auth}@127.0.0.1:{}/{db}", proxy.port);
    let a = TestServer::start_on(&study_toml(""), store::Database::Postgres(via)).await;
    let mut c = a.client();
    let (_, s) = create(&mut c, "outage").await;
    let s = s.unwrap();
    let log = lines(&play(&a.kitchen, &s, BotKind::Compliant, 40));
    assert_eq!(post_lines(&mut c, &s.session, 0, &log[..10]).await.status, 200);
    proxy.cut();
    let r = post_lines(&mut c, &s.session, 10, &log[10..20]).await;
    assert_eq!((r.status, r.json()["code"].as_str()), (503, Some("store_unavailable")), "{}", r.json());
    assert_eq!(r.header("retry-after"), "1");
    assert_eq!(c.get("/healthz").await.unwrap().status, 503);
    proxy.restore();
    // The client sends again, as the page's outbox does, until it is stored.
    let mut tries = 0;
    loop {
        let r = post_lines(&mut c, &s.session, 10, &log[10..20]).await;
        if r.status == 200 {
            assert_eq!(r.json()["stored"], 20);
            break;
        }
        assert_eq!(r.status, 503, "{}", r.json());
        tries += 1;
        assert!(tries < 50, "the server did not reconnect");
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    assert_eq!(c.get("/healthz").await.unwrap().status, 200);
    assert_eq!(post_lines(&mut c, &s.session, 20, &log[20..]).await.status, 200);
    assert_eq!(stored(&mut c, &s.session).await as usize, log.len());
    let all = with_token(a.client(), &a.token).get("/api/export/sessions.json?log=true").await.unwrap().json();
    let held: Vec<String> = serde_json::from_value(all[0]["log"].clone()).unwrap();
    assert_eq!(held, log, "every line once, in order");
}

/// A new researcher token made on one instance (`--new-token` replaces the
/// database's hash) reaches the other within `TOKEN_REFRESH` and a second:
/// the new token works there, the old one stops.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn a_new_token_on_one_instance_reaches_the_others_within_seconds() {
    let (a, b) = pair().await;
    let old = a.token.clone();
    assert_eq!(with_token(b.client(), &old).get("/api/export/sessions.csv").await.unwrap().status, 200);
    // What `--new-token` does on instance a: a fresh token's hash replaces the database's.
    let new = "ab".repeat(32);
    assert!(a.state.store.set_meta("researcher_token_sha256", &study::ids::token_hash(&new), true).await.unwrap());
    let deadline = std::time::Instant::now() + server::token::TOKEN_REFRESH + std::time::Duration::from_secs(3);
    loop {
        let with_new = with_token(b.client(), &new).get("/api/export/sessions.csv").await.unwrap().status;
        let with_old = with_token(b.client(), &old).get("/api/export/sessions.csv").await.unwrap().status;
        if (with_new, with_old) == (200, 401) {
            break;
        }
        assert!(std::time::Instant::now() < deadline, "instance b still has new {with_new}, old {with_old}");
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    }
}
