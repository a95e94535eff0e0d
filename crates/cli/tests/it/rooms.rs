//! Rooms through the `adviser` binary: kill -9 while fifty rooms play, a
//! restart, every acknowledged round still there, every room finishing; the
//! room logs replay with `adviser replay`.

use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use loadgen::http::Client;
use loadgen::socket::{RoomClient, cycle_move};
use serde_json::json;

use crate::serve::{repo, rt, spawn_study, token};

const STUDY: &str = "id = \"duo-kill\"\ntitle = \"Two cooks\"\nscenario = \"burger-duo\"\n\
    conditions = [\"least-limiting\", \"no-advice\"]\nduration_s = 24\nhumans = 2\nlobby_timeout_s = 60\n\
    round_deadline_ms = 300\nreconnect_grace_s = 8\nconsent = \"I agree.\"\n";

fn spawn_rooms(dir: &Path) -> (crate::serve::Served, SocketAddr) {
    let study = dir.join("duo.toml");
    std::fs::write(&study, STUDY).unwrap();
    let scenarios = repo().join("assets/scenarios");
    spawn_study(&study, &dir.join("data"), &["--scenarios", scenarios.to_str().unwrap()])
}

/// Play one seat until the room ends (`true`) or the connection fails
/// (`false`); `seen` holds the rounds this seat was shown.
async fn play_seat(addr: SocketAddr, session: String, seen: Arc<AtomicU32>, shown: Arc<AtomicU32>) -> bool {
    let Ok(mut ws) = RoomClient::connect(addr, &session).await else { return false };
    let mut seat = 0u32;
    loop {
        let v = match ws.next(Duration::from_secs(30)).await {
            Ok(v) => v,
            Err(_) => return false,
        };
        let (round, view, seats) = match v["type"].as_str().unwrap_or("") {
            "matched" => {
                seat = v["seat"].as_u64().unwrap() as u32;
                let _ = ws.ready().await;
                continue;
            }
            "state" if v["started"] == true => (v["round"].as_u64().unwrap() as u32, &v["view"], &v["seats"]),
            "round" => {
                let r = v["record"]["index"].as_u64().unwrap() as u32 + 1;
                let before = seen.fetch_max(r, Ordering::SeqCst);
                if r > before {
                    shown.fetch_add(r - before, Ordering::SeqCst);
                }
                (r, &v["view"], &v["seats"])
            }
            "error" if v["code"] == "move_does_nothing" => {
                let _ = ws.send_move(seen.load(Ordering::SeqCst), "wait").await;
                continue;
            }
            "end" => return true,
            _ => continue,
        };
        let h = seat as usize;
        if view["withdrawing"][h] == true || seats[h]["pending"] == true {
            continue;
        }
        tokio::time::sleep(Duration::from_millis(30)).await;
        if ws.send_move(round, cycle_move(round, seat)).await.is_err() {
            return false;
        }
    }
}

#[test]
fn kill_9_while_fifty_rooms_play_loses_no_acknowledged_round_and_every_room_finishes() {
    let _one_at_a_time = crate::heavy();
    let dir = tempfile::tempdir().unwrap();
    let (mut child, addr) = spawn_rooms(dir.path());
    let rt = rt();
    // 50 rooms: 100 participants, matched by arrival.
    let sessions: Vec<String> = rt.block_on(async {
        let mut c = Client::new(addr);
        let mut out = Vec::new();
        for i in 0..100 {
            let r = c.post("/api/sessions", &json!({ "participant_id": format!("r{i}") })).await.unwrap();
            assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
            out.push(r.json()["session"].as_str().unwrap().to_string());
        }
        out
    });
    let seen: Vec<Arc<AtomicU32>> = sessions.iter().map(|_| Arc::new(AtomicU32::new(0))).collect();
    let shown = Arc::new(AtomicU32::new(0));
    // Play; kill -9 once about a third of the rounds (of the room's duration) are acknowledged.
    rt.block_on(async {
        let tasks: Vec<_> = sessions
            .iter()
            .zip(&seen)
            .map(|(s, n)| tokio::spawn(play_seat(addr, s.clone(), Arc::clone(n), Arc::clone(&shown))))
            .collect();
        tokio::time::sleep(Duration::from_secs(8)).await;
        child.kill().unwrap(); // SIGKILL
        for t in tasks {
            assert!(!t.await.unwrap(), "no room ended before the kill");
        }
    });
    let _ = child.wait();
    let before: Vec<u32> = seen.iter().map(|n| n.load(Ordering::SeqCst)).collect();
    assert!(before.iter().all(|&n| n > 0), "every room played before the kill: {before:?}");
    // Restart on the same data: the rooms resume from their logs, the participants reconnect.
    let (mut child, addr) = spawn_rooms(dir.path());
    let data = dir.path().join("data");
    rt.block_on(async {
        let mut c = Client::new(addr);
        for (s, &n) in sessions.iter().zip(&before) {
            let v = c.get(&format!("/api/sessions/{s}")).await.unwrap().json();
            let stored = v["room"]["rounds"].as_u64().unwrap() as u32;
            assert!(stored >= n, "{s}: shown {n} rounds, {stored} stored");
        }
        let tasks: Vec<_> = sessions
            .iter()
            .zip(&seen)
            .map(|(s, n)| tokio::spawn(play_seat(addr, s.clone(), Arc::clone(n), Arc::clone(&shown))))
            .collect();
        for t in tasks {
            assert!(t.await.unwrap(), "every room reaches its end");
        }
        // Every room's log: what its participants were shown, then more, and an end line.
        c.authorization = Some(token(&data));
        let r = c.get("/api/export/rooms.csv").await.unwrap();
        let text = String::from_utf8(r.body.to_vec()).unwrap();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(rows.len(), 50, "{text}");
        for row in rows {
            let room = row.split(',').next().unwrap();
            assert!(row.contains(",finished,"), "{row}");
            let log = c.get(&format!("/api/export/rooms/{room}/log")).await.unwrap();
            let path = dir.path().join(format!("room-{room}.jsonl"));
            std::fs::write(&path, &log.body).unwrap();
        }
    });
    child.kill().unwrap();
    let _ = child.wait();
    // `adviser replay` replays each room's log (every seat, every round).
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "jsonl") {
            let out = crate::adviser(&[
                "replay",
                "--scenario",
                repo().join("assets/scenarios/burger-duo.toml").to_str().unwrap(),
                p.to_str().unwrap(),
            ]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        }
    }
    // `adviser verify` replays every room log in the database, after the kill and the restart.
    let db = dir.path().join("data/study.sqlite");
    let scenarios = repo().join("assets/scenarios");
    let out = crate::adviser(&["verify", db.to_str().unwrap(), "--scenarios", scenarios.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["studies"]["duo-kill"];
    assert_eq!((s["rooms"].as_u64(), s["rooms_replayed"].as_u64()), (Some(50), Some(50)), "{v}");
}

/// Play one seat until its room ends, through whichever of `addrs` answers
/// (as a proxy with two upstreams would: a dead one's participants
/// reconnect to the other). `false` if the room did not end within two minutes.
async fn play_over(addrs: [SocketAddr; 2], first: usize, session: String, seen: Arc<AtomicU32>) -> bool {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    let mut at = first;
    while tokio::time::Instant::now() < deadline {
        let shown = Arc::new(AtomicU32::new(0));
        if play_seat(addrs[at], session.clone(), Arc::clone(&seen), shown).await {
            return true;
        }
        // The socket failed or closed before the end: the other upstream, after a pause.
        at = 1 - at;
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    false
}

/// The largest gap between two stored rounds of a room log (ms of the room's clock).
fn largest_gap_ms(log: &str) -> f64 {
    let times: Vec<f64> = log
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["time_ms"].as_f64())
        .collect();
    times.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
}

#[test]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
fn two_instances_one_killed_while_a_hundred_rooms_play_store_every_round_once_and_every_room_finishes() {
    let _one_at_a_time = crate::heavy();
    let url = crate::postgres::scratch();
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("duo.toml");
    std::fs::write(&study, STUDY).unwrap();
    let scenarios = repo().join("assets/scenarios");
    let args = ["--database", url.as_str(), "--scenarios", scenarios.to_str().unwrap()];
    let (data_a, data_b) = (dir.path().join("a"), dir.path().join("b"));
    let (mut a, addr_a) = spawn_study(&study, &data_a, &args);
    let (mut b, addr_b) = spawn_study(&study, &data_b, &args);
    std::fs::copy(data_a.join("researcher-token"), data_b.join("researcher-token")).unwrap();
    let addrs = [addr_a, addr_b];
    let rt = rt();
    // 100 rooms: 200 participants, every other one on each instance, matched by arrival in one lobby.
    let n = 200;
    let sessions: Vec<String> = rt.block_on(async {
        let mut cs = [Client::new(addr_a), Client::new(addr_b)];
        let mut out = Vec::new();
        for i in 0..n {
            let r = cs[i % 2].post("/api/sessions", &json!({ "participant_id": format!("x{i}") })).await.unwrap();
            assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
            out.push(r.json()["session"].as_str().unwrap().to_string());
        }
        out
    });
    let seen: Vec<Arc<AtomicU32>> = sessions.iter().map(|_| Arc::new(AtomicU32::new(0))).collect();
    let finished = rt.block_on(async {
        let tasks: Vec<_> = sessions
            .iter()
            .zip(&seen)
            .enumerate()
            .map(|(i, (s, k))| {
                let (s, k) = (s.clone(), Arc::clone(k));
                tokio::spawn(async move {
                    // Arrivals 15 ms apart, alternating: one lobby pairs participants of both instances.
                    tokio::time::sleep(Duration::from_millis(15 * i as u64)).await;
                    play_over(addrs, i % 2, s, k).await
                })
            })
            .collect();
        // Kill A once every room has played a while (the last arrived 3 s in; rooms last 24 s).
        tokio::time::sleep(Duration::from_secs(11)).await;
        a.kill().unwrap(); // SIGKILL
        let mut all = Vec::new();
        for t in tasks {
            all.push(t.await.unwrap());
        }
        all
    });
    let _ = a.wait();
    assert!(finished.iter().all(|&f| f), "every participant's room reaches its end");
    let data = data_b.clone();
    let mut gaps = Vec::new();
    let mut mixed = 0;
    let mut first_header = None;
    rt.block_on(async {
        let mut c = Client::new(addr_b);
        // Every round a participant was shown is stored.
        for (s, k) in sessions.iter().zip(&seen) {
            let v = c.get(&format!("/api/sessions/{s}")).await.unwrap().json();
            let stored = v["room"]["rounds"].as_u64().unwrap() as u32;
            let shown = k.load(Ordering::SeqCst);
            assert!(stored >= shown && shown > 0, "{s}: shown {shown} rounds, {stored} stored");
        }
        c.authorization = Some(token(&data));
        let text = String::from_utf8(c.get("/api/export/rooms.csv").await.unwrap().body.to_vec()).unwrap();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(rows.len(), 100, "{text}");
        for row in rows {
            assert!(row.contains(",finished,"), "{row}");
            let room = row.split(',').next().unwrap();
            let log = String::from_utf8(c.get(&format!("/api/export/rooms/{room}/log")).await.unwrap().body.to_vec())
                .unwrap();
            // Each round once, in order: the records' indices are 0, 1, 2, ...
            let indices: Vec<u64> = log
                .lines()
                .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
                .filter_map(|v| v["index"].as_u64().filter(|_| v.get("inputs").is_some()))
                .collect();
            assert!(!indices.is_empty(), "{room}");
            assert!(indices.iter().enumerate().all(|(i, &x)| x == i as u64), "{room}: rounds {indices:?}");
            gaps.push(largest_gap_ms(&log));
            // Which instance each participant started on (x0, x2, ... on A).
            let header: serde_json::Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
            let pids: Vec<usize> = header["participant_ids"]
                .as_array()
                .unwrap()
                .iter()
                .filter_map(|p| p.as_str()?.strip_prefix('x')?.parse::<usize>().ok())
                .map(|i| i % 2)
                .collect();
            if pids.contains(&0) && pids.contains(&1) {
                mixed += 1;
            }
            first_header.get_or_insert(header);
        }
    });
    assert!(mixed > 0, "some room had participants on both instances: {first_header:?}");
    gaps.sort_by(f64::total_cmp);
    eprintln!(
        "two instances, one killed: 100 rooms finished ({mixed} with participants on both instances); the longest \
         time between two rounds of a room (its time without a runner): median {:.0} ms, max {:.0} ms",
        gaps[gaps.len() / 2],
        gaps[gaps.len() - 1]
    );
    // `adviser verify` replays every room log in the database.
    let out = crate::adviser(&["verify", &url, "--scenarios", scenarios.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["studies"]["duo-kill"];
    assert_eq!((s["rooms"].as_u64(), s["rooms_replayed"].as_u64()), (Some(100), Some(100)), "{v}");
    b.kill().unwrap();
    let _ = b.wait();
}
