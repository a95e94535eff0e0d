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
