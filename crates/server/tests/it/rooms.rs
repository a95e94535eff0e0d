//! Rooms of a study with two humans, over the real WebSocket: matching,
//! rounds, refusals, a dropped participant, a lone participant, a restart,
//! and that every room's stored log replays.

use std::sync::Arc;
use std::time::Duration;

use kitchen::BotKind;
use kitchen::crowd::{Crowd, CrowdBot, CrowdLog, CrowdOutcome, CrowdRecord, CrowdSession};
use loadgen::socket::RoomClient;
use serde_json::{Value, json};
use server::rooms::room_options;

use crate::support::{Assigned, TestServer, answers, col, create, csv_rows, test_config};

const SECS: Duration = Duration::from_secs(15);

/// A study of two humans in the duo kitchen: short lobby, deadline and grace for tests.
pub fn duo_study(extra: &str) -> String {
    format!(
        "id = \"duo-study\"\ntitle = \"Two cooks\"\nscenario = \"burger-duo\"\n\
         conditions = [\"least-limiting\", \"no-advice\"]\nduration_s = 10\nhumans = 2\n\
         lobby_timeout_s = 2\nround_deadline_ms = 200\nreconnect_grace_s = 1\nstart_timeout_s = 3\n\
         consent = \"I agree.\"\n{extra}\n"
    )
}

fn input_name(i: layout::HumanInput) -> &'static str {
    use layout::{Dir, HumanInput};
    match i {
        HumanInput::Key(Dir::Up) => "up",
        HumanInput::Key(Dir::Down) => "down",
        HumanInput::Key(Dir::Left) => "left",
        HumanInput::Key(Dir::Right) => "right",
        HumanInput::Wait | HumanInput::None => "wait",
    }
}

/// A participant in a room: a mirror of the room's session (stepped with
/// the broadcast inputs, checked against each record's state hash) and a
/// compliant bot choosing its moves.
pub struct Seat {
    pub ws: RoomClient,
    pub seat: u32,
    pub room: String,
    pub condition: String,
    mirror: Option<CrowdSession>,
    bot: CrowdBot,
    pub rounds: u32,
    pub records: Vec<CrowdRecord>,
    pub refusals: Vec<String>,
    /// The last view and seats seen (to move again after a pause).
    last: Option<(Value, Value)>,
}

pub fn crowd_of(s: &TestServer) -> Arc<Crowd> {
    Arc::new(Crowd::new(Arc::clone(&s.kitchen)).unwrap())
}

impl Seat {
    /// The seat `matched` (a `matched` message) gave on `ws`, its moves cycling through the keys.
    fn matched(ws: RoomClient, m: &Value) -> Seat {
        Seat {
            ws,
            seat: m["seat"].as_u64().unwrap() as u32,
            room: m["room"].as_str().unwrap().into(),
            condition: m["condition"].as_str().unwrap().into(),
            mirror: None,
            bot: CrowdBot::new(BotKind::Compliant, 0, 1),
            rounds: 0,
            records: Vec::new(),
            refusals: Vec::new(),
            last: None,
        }
    }

    /// Connect, wait for the match, say ready.
    pub async fn join(s: &TestServer, a: &Assigned) -> Seat {
        let mut ws = RoomClient::connect(s.addr, &a.session).await.unwrap();
        let m = ws.next_of("matched", SECS).await.unwrap();
        let seat = m["seat"].as_u64().unwrap() as u32;
        ws.ready().await.unwrap();
        Seat {
            ws,
            seat,
            room: m["room"].as_str().unwrap().to_string(),
            condition: m["condition"].as_str().unwrap().to_string(),
            mirror: None,
            bot: CrowdBot::new(BotKind::Compliant, seat as usize, 7 + seat as u64),
            rounds: 0,
            records: Vec::new(),
            refusals: Vec::new(),
            last: None,
        }
    }

    /// Move for the current round with the last view seen.
    pub async fn move_now(&mut self) {
        if let Some((view, seats)) = self.last.clone() {
            self.maybe_move(&view, &seats).await;
        }
    }

    fn start_mirror(&mut self, crowd: &Arc<Crowd>, seed_from_log: Option<u64>) {
        let cond = self.condition.parse().unwrap();
        self.mirror = seed_from_log.map(|seed| {
            CrowdSession::new(Arc::clone(crowd), cond, seed, room_options(10, kitchen::words::Language::English))
                .unwrap()
        });
    }

    /// Play until the room ends (or `stop_after` rounds), moving when it is this seat's turn. Returns the last message.
    pub async fn play(&mut self, stop_after: Option<u32>) -> Value {
        loop {
            let v = self.ws.next(SECS).await.unwrap();
            match v["type"].as_str().unwrap() {
                "state" => {
                    assert_eq!(v["seat"], self.seat);
                    self.rounds = v["round"].as_u64().unwrap() as u32;
                    if v["started"] == true {
                        self.maybe_move(&v["view"], &v["seats"]).await;
                    }
                }
                "round" => {
                    let rec: CrowdRecord = serde_json::from_value(v["record"].clone()).unwrap();
                    if let Some(m) = self.mirror.as_mut() {
                        let CrowdOutcome::Stepped(r) = m.step_at(&rec.inputs, rec.time_ms) else { panic!("ignored") };
                        assert_eq!(r.state_hash, rec.state_hash, "the broadcast round is the kitchen's step");
                    }
                    assert_eq!(rec.index, self.rounds, "rounds arrive in order, none skipped");
                    self.rounds = rec.index + 1;
                    self.records.push(rec);
                    if stop_after.is_some_and(|n| self.rounds >= n) {
                        self.last = Some((v["view"].clone(), v["seats"].clone()));
                        return v;
                    }
                    self.maybe_move(&v["view"], &v["seats"]).await;
                }
                "error" => {
                    let code = v["code"].as_str().unwrap().to_string();
                    if code == "move_does_nothing" && self.mirror.is_none() {
                        // A key into a wall: a person presses another.
                        self.ws.send_move(self.rounds, "wait").await.unwrap();
                    } else if code == "room_ended" {
                        // A move sent as the clock ran out: the end message follows.
                    } else {
                        self.refusals.push(code);
                    }
                }
                "end" => return v,
                _ => {}
            }
        }
    }

    async fn maybe_move(&mut self, view: &Value, seats: &Value) {
        self.last = Some((view.clone(), seats.clone()));
        let h = self.seat as usize;
        if view["withdrawing"][h] == true || seats[h]["pending"] == true {
            return;
        }
        let input = match &self.mirror {
            Some(m) => input_name(self.bot.choose(m)),
            None => ["up", "left", "down", "right"][(self.rounds as usize + h) % 4],
        };
        self.ws.send_move(self.rounds, input).await.unwrap();
    }
}

async fn two(s: &TestServer, a: &str, b: &str) -> (Assigned, Assigned) {
    let (_, x) = create(&mut s.client(), a).await;
    let (_, y) = create(&mut s.client(), b).await;
    (x.unwrap(), y.unwrap())
}

async fn room_log(s: &TestServer, room: &str) -> String {
    let r = s.researcher().get(&format!("/api/export/rooms/{room}/log")).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    String::from_utf8(r.body.to_vec()).unwrap()
}

async fn finish(s: &TestServer, a: &Assigned) {
    let mut c = s.client();
    let r =
        c.post(&format!("/api/sessions/{}/questionnaire", a.session), &json!({ "answers": answers() })).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let r = c.post(&format!("/api/sessions/{}/finish", a.session), &json!({})).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
}

#[tokio::test]
async fn two_participants_are_matched_play_to_the_end_and_their_room_log_replays() {
    two_participants_case(TestServer::start(&duo_study("")).await).await;
}

#[tokio::test]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn two_participants_play_a_room_on_postgres() {
    let db = crate::store::postgres_database().await;
    two_participants_case(TestServer::start_on(&duo_study(""), db).await).await;
}

/// A room in the next-move condition: each seat is shown its own next move
/// (the bounded planner's for several humans), and two followers never
/// violate, collide or block each other.
#[tokio::test]
async fn two_participants_follow_their_own_next_moves_in_a_room() {
    let study = duo_study("").replace("[\"least-limiting\", \"no-advice\"]", "[\"next-move\"]");
    assert!(study.contains("[\"next-move\"]"));
    let (records, results) = two_participants_case(TestServer::start(&study).await).await;
    for r in &records {
        assert!(r.advice.iter().all(|a| matches!(a, kitchen::Advice::NextMove { .. })), "{:?}", r.advice);
    }
    // The first round is played blind (before the seats mirror the room);
    // from the second on, both follow.
    for r in &records[1..] {
        assert_eq!(r.followed, vec![Some(true); 2], "round {}", r.index);
        assert!(!r.violations.iter().any(|&v| v) && !r.collisions.iter().any(|&c| c), "round {}", r.index);
    }
    for r in &results {
        assert_eq!((r.collisions, r.blocked), (0, 0), "{r:?}");
        assert!(r.burgers > 0 && r.robot_burgers > 0, "{r:?}");
    }
}

/// Two participants (compliant bots mirroring the room) play a room to the
/// end; its rounds and per-human results.
async fn two_participants_case(s: TestServer) -> (Vec<CrowdRecord>, Vec<kitchen::crowd::CrowdResult>) {
    let crowd = crowd_of(&s);
    let (a, b) = two(&s, "p-one", "p-two").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    assert_eq!(x.room, y.room, "matched into one room");
    assert_ne!(x.seat, y.seat);
    // The mirrors start from the stored header's seed once the clock starts.
    let (ex, ey) = tokio::join!(x.play(Some(1)), y.play(Some(1)));
    let log = room_log(&s, &x.room).await;
    let header: Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    let seed = header["seed"].as_u64().unwrap();
    let _ = (ex, ey);
    x.start_mirror(&crowd, Some(seed));
    y.start_mirror(&crowd, Some(seed));
    // Catch the mirrors up with the rounds seen so far.
    for seat in [&mut x, &mut y] {
        let m = seat.mirror.as_mut().unwrap();
        for r in &seat.records {
            let CrowdOutcome::Stepped(_) = m.step_at(&r.inputs, r.time_ms) else { panic!() };
        }
    }
    x.move_now().await;
    y.move_now().await;
    let (ex, ey) = tokio::join!(x.play(None), y.play(None));
    assert_eq!((ex["type"].as_str(), ey["type"].as_str()), (Some("end"), Some("end")));
    assert!(x.rounds > 5, "they played: {} rounds; refused {:?} {:?}", x.rounds, x.refusals, y.refusals);
    assert_eq!(x.records, y.records, "both saw the same rounds");
    assert!(x.refusals.is_empty() && y.refusals.is_empty(), "{:?} {:?}", x.refusals, y.refusals);
    // The stored log is every round they saw, and replays.
    let log = CrowdLog::from_jsonl(&room_log(&s, &x.room).await).unwrap();
    assert!(log.end.is_some());
    let seen: Vec<_> = x.records.iter().map(|r| r.state_hash.clone()).collect();
    let stored: Vec<_> = log.steps.iter().map(|r| r.state_hash.clone()).collect();
    assert_eq!(seen, stored);
    let results = kitchen::crowd::replay_crowd(&crowd, &log).unwrap();
    assert_eq!(results.len(), 2);
    // Each goes on to the questionnaire and gets a code.
    finish(&s, &a).await;
    finish(&s, &b).await;
    let r = s.researcher().get("/api/export/rooms.csv").await.unwrap();
    let (h, rows) = csv_rows(&r.body);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][col(&h, "status")], "finished");
    assert_eq!(rows[0][col(&h, "simulated_seats")], "0");
    let r = s.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (h, rows) = csv_rows(&r.body);
    assert_eq!(rows.len(), 2);
    for row in &rows {
        assert_eq!(row[col(&h, "room")], x.room);
        assert_eq!(row[col(&h, "status")], "finished");
        let partner = if row[col(&h, "participant_id")] == "p-one" { "p-two" } else { "p-one" };
        assert_eq!(row[col(&h, "partner_id")], partner);
        assert_eq!(row[col(&h, "steps_taken")], log.steps.len().to_string());
    }
    // `adviser analyze` reads its columns (one room is one condition, too few to compare: said as such).
    match analysis::read_csv(&r.body[..], &analysis::Options::default()) {
        Err(analysis::DataError::TooFewConditions(1)) => {}
        other => panic!("{other:?}"),
    }
    let r = s.researcher().get("/api/export/steps.csv").await.unwrap();
    let (_, rows) = csv_rows(&r.body);
    assert_eq!(rows.len(), 2 * log.steps.len(), "one row per round and seat");
    (x.records, results)
}

#[tokio::test]
async fn a_lone_participant_plays_with_a_simulated_partner_after_the_lobby_timeout() {
    let s = TestServer::start(&duo_study("")).await;
    let (_, a) = create(&mut s.client(), "alone").await;
    let a = a.unwrap();
    let t = std::time::Instant::now();
    let mut ws = RoomClient::connect(s.addr, &a.session).await.unwrap();
    let lobby = ws.next_of("lobby", SECS).await.unwrap();
    assert_eq!(lobby["waiting"], 1);
    let m = ws.next_of("matched", SECS).await.unwrap();
    let waited = t.elapsed();
    assert!(waited >= Duration::from_millis(1900), "matched after the timeout, not before: {waited:?}");
    assert_eq!(m["simulated"], json!([false, true]));
    let mut x = Seat::matched(ws, &m);
    x.ws.ready().await.unwrap();
    let end = x.play(None).await;
    assert_eq!(end["type"], "end");
    let log = CrowdLog::from_jsonl(&room_log(&s, &x.room).await).unwrap();
    assert!(log.steps.iter().all(|r| r.seats[1].controller == kitchen::crowd::Controller::Bot));
    kitchen::crowd::replay_crowd(&crowd_of(&s), &log).unwrap();
    let r = s.researcher().get("/api/export/rooms.csv").await.unwrap();
    let (h, rows) = csv_rows(&r.body);
    assert_eq!(rows[0][col(&h, "simulated_seats")], "1");
    // The researcher page counts it: finished, with a simulated partner.
    let page = s.researcher().get("/api/researcher/overview").await.unwrap();
    let html = String::from_utf8_lossy(&page.body);
    let cond = &x.condition;
    assert!(
        html.contains(&format!(
            "<tr data-condition=\"{cond}\"><td>{cond}</td><td>0</td><td>0</td><td>1</td><td>1</td><td>0</td></tr>"
        )),
        "{html}"
    );
    assert!(html.contains(&format!("data-export=\"rooms/{}/log\"", x.room)), "{html}");
}

#[tokio::test]
async fn bad_moves_are_refused_with_a_code_and_never_applied() {
    let s = TestServer::start(&duo_study("")).await;
    let (a, b) = two(&s, "r-one", "r-two").await;
    let mut xa = RoomClient::connect(s.addr, &a.session).await.unwrap();
    let mut xb = RoomClient::connect(s.addr, &b.session).await.unwrap();
    let ma = xa.next_of("matched", SECS).await.unwrap();
    xb.next_of("matched", SECS).await.unwrap();
    let seat = ma["seat"].as_u64().unwrap();
    let code = |v: Value| v["code"].as_str().unwrap().to_string();
    // Before the start.
    xa.send_move(0, "up").await.unwrap();
    assert_eq!(code(xa.next_of("error", SECS).await.unwrap()), "not_started");
    xa.ready().await.unwrap();
    xb.ready().await.unwrap();
    let st = xa.next_of("state", SECS).await.unwrap();
    assert_eq!(st["started"], true);
    for (frame, want) in [
        ("not json".to_string(), "malformed"),
        (json!({"type": "move", "round": 0, "input": "jump"}).to_string(), "malformed"),
        (json!({"type": "fly"}).to_string(), "malformed"),
        (json!({"type": "move", "round": 5, "input": "wait"}).to_string(), "stale_round"),
        (json!({"type": "move", "round": 0, "input": "wait", "seat": 1 - seat}).to_string(), "wrong_seat"),
    ] {
        xa.send_text(&frame).await.unwrap();
        assert_eq!(code(xa.next_of("error", SECS).await.unwrap()), want, "{frame}");
    }
    // A move into a wall: the start cell's walls are found by trying each.
    let mut refused_wall = false;
    for input in ["up", "down", "left", "right"] {
        xa.send_move(0, input).await.unwrap();
        let v = loop {
            let v = xa.next(SECS).await.unwrap();
            if v["type"] == "error" || (v["type"] == "pending" && v["seat"] == seat) {
                break v;
            }
        };
        if v["type"] == "error" {
            assert_eq!(code(v), "move_does_nothing");
            refused_wall = true;
        } else {
            // Accepted: a second move for the round is refused.
            xa.send_move(0, "wait").await.unwrap();
            assert_eq!(code(xa.next_of("error", SECS).await.unwrap()), "already_moved");
            break;
        }
    }
    let _ = refused_wall;
    // Nothing refused reached the log: the round resolves at the deadline with the partner defaulted.
    let r = xa.next_of("round", SECS).await.unwrap();
    assert_eq!(r["record"]["index"], 0);
    assert_eq!(r["record"]["seats"][1 - seat as usize]["defaulted"], true);
    assert_eq!(r["record"]["seats"][seat as usize]["defaulted"], false);
    // The room goes on.
    xb.send_move(1, "wait").await.unwrap();
    let r = loop {
        let r = xb.next_of("round", SECS).await.unwrap();
        if r["record"]["index"] != 0 {
            break r;
        }
    };
    assert_eq!(r["record"]["index"], 1);
}

#[tokio::test]
async fn a_dropped_participant_gets_the_bot_after_the_grace_and_the_seat_back_on_return() {
    let s = TestServer::start(&duo_study("")).await;
    let (a, b) = two(&s, "d-one", "d-two").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    tokio::join!(x.play(Some(1)), y.play(Some(1)));
    let gone = x.seat as usize;
    let (x_seat, x_room) = (x.seat, x.room.clone());
    x.ws.close().await;
    let t = std::time::Instant::now();
    // The partner sees the seat disconnected, then the bot take it within grace + 1 s.
    loop {
        let v = y.ws.next_of("seats", SECS).await.unwrap();
        if v["seats"][gone]["controller"] == "bot" {
            break;
        }
    }
    let took = t.elapsed();
    assert!(took < Duration::from_secs(2), "the bot took the seat after {took:?} (grace 1 s)");
    assert!(took >= Duration::from_millis(900), "not before the grace: {took:?}");
    // The partner plays on; the bot answers every round at once.
    y.move_now().await;
    let v = y.play(Some(4)).await;
    assert_eq!(v["record"]["seats"][gone]["controller"], "bot");
    // The participant comes back to the same seat with the whole state.
    let mut back = RoomClient::connect(s.addr, &a.session).await.unwrap();
    let st = back.next_of("state", SECS).await.unwrap();
    assert_eq!(st["seat"], x_seat);
    assert_eq!(st["room"], x_room.as_str());
    assert!(st["round"].as_u64().unwrap() >= 3);
    assert_eq!(st["seats"][gone]["controller"], "human", "the seat is given back");
    let round = st["round"].as_u64().unwrap() as u32;
    drop(y);
    let _ = round;
    let log = CrowdLog::from_jsonl(&room_log(&s, &x_room).await).unwrap();
    assert!(log.steps.iter().any(|r| r.seats[gone].controller == kitchen::crowd::Controller::Bot));
    assert!(log.steps.last().unwrap().seats[gone].disconnects >= 1);
    kitchen::crowd::replay_crowd(&crowd_of(&s), &log).unwrap();
}

#[tokio::test]
async fn rooms_resume_from_their_stored_logs_after_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let study = duo_study("");
    let s = TestServer::start_in(dir, &study).await;
    let (a, b) = two(&s, "k-one", "k-two").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    x.move_now().await;
    tokio::join!(x.play(Some(4)), y.play(Some(4)));
    let room = x.room.clone();
    let before = CrowdLog::from_jsonl(&room_log(&s, &room).await).unwrap();
    assert!(before.steps.len() >= 4);
    drop((x, y));
    let dir = s.stop().await;
    // A new process on the same data: the room resumes from its log.
    let config = test_config(dir.path(), &study);
    let server2 = server::Server::start(config).await.unwrap();
    let addr = server2.addr;
    let token = std::fs::read_to_string(dir.path().join("data/researcher-token")).unwrap().trim().to_string();
    tokio::spawn(async move { server2.serve().await.unwrap() });
    let mut xa = RoomClient::connect(addr, &a.session).await.unwrap();
    let st = xa.next_of("state", SECS).await.unwrap();
    assert_eq!(st["room"], room.as_str());
    assert_eq!(st["round"].as_u64().unwrap() as usize, before.steps.len(), "every acknowledged round is there");
    xa.send_move(st["round"].as_u64().unwrap() as u32, "wait").await.unwrap();
    // It plays on to the end.
    let end = loop {
        let v = xa.next(SECS).await.unwrap();
        if v["type"] == "end" {
            break v;
        }
        if v["type"] == "round" || v["type"] == "state" {
            let round = if v["type"] == "round" {
                v["record"]["index"].as_u64().unwrap() + 1
            } else {
                v["round"].as_u64().unwrap()
            };
            xa.send_move(round as u32, "wait").await.unwrap();
        }
    };
    assert_eq!(end["type"], "end");
    let mut c = loadgen::http::Client::new(addr);
    c.authorization = Some(format!("Bearer {token}"));
    let r = c.get(&format!("/api/export/rooms/{room}/log")).await.unwrap();
    let after = CrowdLog::from_jsonl(std::str::from_utf8(&r.body).unwrap()).unwrap();
    assert_eq!(after.steps[..before.steps.len()], before.steps[..], "the stored rounds are kept as they were");
    assert!(after.end.is_some());
}

#[tokio::test]
async fn a_study_with_two_humans_refuses_a_one_human_scenario_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let study = duo_study("").replace("burger-duo", "burger-study");
    let e = server::Server::start(test_config(dir.path(), &study)).await.err().expect("refused").to_string();
    assert!(e.contains("humans = 2") && e.contains("1 human"), "{e}");
}

/// Guards `Server::serve`'s TCP_NODELAY. Without it a round's small
/// WebSocket writes wait for the client's delayed ACK (40 ms on Linux)
/// whenever the previous write is unacknowledged: one room whose seats move
/// 20 ms after each round then takes about 64 ms a round instead of about
/// 23 ms (157 rounds in its 10 s instead of 440, measured here with the
/// option off and on). The bound sits between the two, more than twice the
/// cadence with the option set, so a busy machine does not trip it and the
/// floor's return does.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn room_rounds_do_not_wait_for_delayed_acks() {
    let s = TestServer::start(&duo_study("")).await;
    let report = loadgen::rooms::run(loadgen::rooms::Options {
        url: format!("http://{}", s.addr),
        rooms: 1,
        humans: 2,
        think_ms: 20,
        max_seconds: 30,
    })
    .await
    .unwrap();
    assert_eq!(report.rounds_lost, 0, "{report:?}");
    assert_eq!(report.rooms_finished, 1, "{report:?}");
    let per_round_ms = report.seconds * 1000.0 / report.rounds.max(1) as f64;
    assert!(
        per_round_ms < 50.0,
        "a round takes {per_round_ms:.1} ms with 20 ms of thinking: the delayed-ACK floor is back ({report:?})"
    );
}

/// A room whose partner left (the bot took the seat) ends at the study's
/// partner-lost code; its status in sessions.csv says so.
#[tokio::test]
async fn a_participant_whose_partner_left_finishes_at_the_partner_lost_code() {
    let s = TestServer::start(&duo_study("[outcomes.partner-lost]\ncode = \"LOST\"\n")).await;
    let (a, b) = two(&s, "l-one", "l-two").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    tokio::join!(x.play(Some(1)), y.play(Some(1)));
    let gone = x.seat as usize;
    x.ws.close().await;
    loop {
        let v = y.ws.next_of("seats", SECS).await.unwrap();
        if v["seats"][gone]["controller"] == "bot" {
            break;
        }
    }
    y.move_now().await;
    y.play(None).await;
    let mut c = s.client();
    let r =
        c.post(&format!("/api/sessions/{}/questionnaire", b.session), &json!({ "answers": answers() })).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let r = c.post(&format!("/api/sessions/{}/finish", b.session), &json!({})).await.unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    assert_eq!((v["completion_code"].as_str(), v["ending"]["outcome"].as_str()), (Some("LOST"), Some("partner-lost")));
    let again = c.post(&format!("/api/sessions/{}/finish", b.session), &json!({})).await.unwrap().json();
    assert_eq!(again["ending"]["outcome"], "partner-lost", "the same ending again");
    let csv = s.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&csv.body);
    let row = rows.iter().find(|r| r[col(&header, "participant_id")] == "l-two").unwrap();
    assert_eq!(row[col(&header, "status")], "partner-lost");
}

/// A room whose stored log no longer replays (here: a round changed in the
/// database while the server was down) cannot go on: it is marked failed,
/// its participants' sessions end as room-failed at the study's code, and
/// the exports say so.
#[tokio::test]
async fn a_room_whose_log_does_not_replay_fails_with_its_own_outcome() {
    let dir = tempfile::tempdir().unwrap();
    let study = duo_study("[outcomes.room-failed]\ncode = \"RFAIL\"\n");
    let s = TestServer::start_in(dir, &study).await;
    let (a, b) = two(&s, "f-one", "f-two").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    x.move_now().await;
    tokio::join!(x.play(Some(3)), y.play(Some(3)));
    let room = x.room.clone();
    drop((x, y));
    let dir = s.stop().await;
    let db = rusqlite::Connection::open(dir.path().join("data/study.sqlite")).unwrap();
    let n = db
        .execute(
            "UPDATE room_lines SET text = replace(text, '\"state_hash\":\"', '\"state_hash\":\"0') \
             WHERE n = 2 AND rid = (SELECT id FROM rooms WHERE room = ?1)",
            [&room],
        )
        .unwrap();
    assert_eq!(n, 1);
    drop(db);
    let s = TestServer::start_in(dir, &study).await;
    let mut xa = RoomClient::connect(s.addr, &a.session).await.unwrap();
    let end = xa.next_of("end", SECS).await.unwrap();
    assert_eq!(end["room"], room.as_str());
    let mut c = s.client();
    for key in [&a.session, &b.session] {
        let v = c.get(&format!("/api/sessions/{key}")).await.unwrap().json();
        assert_eq!(v["ending"]["outcome"], "room-failed", "{v}");
        assert_eq!(v["ending"]["completion_code"], "RFAIL");
        let r = c.post(&format!("/api/sessions/{key}/questionnaire"), &json!({ "answers": answers() })).await.unwrap();
        assert_eq!((r.status, r.json()["code"].as_str()), (409, Some("session_ended")));
    }
    let mut res = s.researcher();
    let rooms = res.get("/api/export/rooms.csv").await.unwrap();
    let (header, rows) = csv_rows(&rooms.body);
    assert_eq!(rows[0][col(&header, "status")], "failed");
    let sessions = res.get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&sessions.body);
    assert!(rows.iter().all(|r| r[col(&header, "status")] == "room-failed"), "{rows:?}");
}

/// The duo kitchen with its trays in another order: other tables.
fn lab_duo() -> String {
    let src = std::fs::read_to_string(crate::support::repo().join("assets/scenarios/burger-duo.toml")).unwrap();
    let out = src.replace("id = \"burger-duo\"", "id = \"lab-duo\"").replace("\"#PBTKL#\"", "\"#PTBKL#\"");
    assert_ne!(out, src);
    out
}

#[tokio::test]
async fn a_published_scenario_plays_in_new_rooms_while_a_room_in_play_keeps_its_own() {
    let s = TestServer::start(&duo_study("")).await;
    let old = crowd_of(&s);
    // A room playing before the publish.
    let (a, b) = two(&s, "early-1", "early-2").await;
    let (mut x, mut y) = tokio::join!(Seat::join(&s, &a), Seat::join(&s, &b));
    x.move_now().await;
    tokio::join!(x.play(Some(3)), y.play(Some(3)));
    // One human's scenario for a study of two: refused, with why.
    let one = std::fs::read_to_string(crate::support::repo().join("assets/scenarios/burger-study.toml")).unwrap();
    let body = |t: &str| json!({ "scenario_toml": t, "file": "lab.toml" });
    let r = s.researcher().post("/studio/publish", &body(&one)).await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (422, Some("scenario_invalid")));
    assert!(r.json()["message"].as_str().unwrap().contains("humans = 2"), "{}", r.json());
    // The duo kitchen, changed: version 2.
    let r = s.researcher().post("/studio/publish", &body(&lab_duo())).await.unwrap();
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let tables = r.json()["tables"].as_str().unwrap().to_string();
    let mut c = s.client();
    let t = c.get(&format!("/{tables}")).await.unwrap();
    let new_tables = tables::Tables::from_json_as_written(&String::from_utf8_lossy(&t.body)).unwrap();
    let new = Arc::new(Crowd::new(Arc::new(kitchen::Kitchen::with_humans(new_tables).unwrap())).unwrap());
    // A new participant: a room of the new version (told where its tables are).
    let (_, lone) = create(&mut s.client(), "late").await;
    let lone = lone.unwrap();
    let mut ws = RoomClient::connect(s.addr, &lone.session).await.unwrap();
    let m = ws.next_of("matched", SECS).await.unwrap();
    assert_eq!(m["tables"].as_str(), Some(tables.as_str()), "{m}");
    ws.ready().await.unwrap();
    let mut z = Seat::matched(ws, &m);
    // Both rooms play to the end, each replaying with its own version's tables.
    x.move_now().await;
    y.move_now().await;
    let (ex, _, ez) = tokio::join!(x.play(None), y.play(None), z.play(None));
    assert_eq!((ex["type"].as_str(), ez["type"].as_str()), (Some("end"), Some("end")));
    let early = CrowdLog::from_jsonl(&room_log(&s, &x.room).await).unwrap();
    let late = CrowdLog::from_jsonl(&room_log(&s, &z.room).await).unwrap();
    kitchen::crowd::replay_crowd(&old, &early).expect("the early room plays version 1");
    kitchen::crowd::replay_crowd(&new, &late).expect("the late room plays version 2");
    assert!(kitchen::crowd::replay_crowd(&old, &late).is_err(), "the versions differ");
    let rows = s.state.store.rooms("duo-study", false).await.unwrap();
    let hash_of = |k: &str| rows.iter().find(|r| r.room == k).unwrap().tables_hash.clone();
    assert_eq!(hash_of(&x.room).as_deref(), Some(old.kitchen().tables().content_hash.as_str()));
    assert_eq!(hash_of(&z.room).as_deref(), Some(new.kitchen().tables().content_hash.as_str()));
    // steps.csv names each room's trays by its own version.
    let r = s.researcher().get("/api/export/steps.csv").await.unwrap();
    assert_eq!(r.status, 200);
}

/// The page preloads the game build its sessions play: a study of rooms
/// the `seat` build (no session of several humans on one screen, which only
/// pilots play), a one-human study the `game` build (which holds no code of
/// several humans), with the repository's own page.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_preloads_the_build_its_sessions_play() {
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../index.html")).unwrap();
    assert!(page.contains("href=\"game_bg.wasm\"") && page.contains("href=\"game.js\""), "the page's preloads moved");
    for (study, build, other) in [(duo_study(""), "seat", "game"), (crate::support::study_toml(""), "game", "seat")] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("web")).unwrap();
        std::fs::write(dir.path().join("web/index.html"), &page).unwrap();
        let s = TestServer::start_in(dir, &study).await;
        let served = String::from_utf8_lossy(&s.client().get("/").await.unwrap().body).into_owned();
        assert!(served.contains(&format!("href=\"{build}_bg.wasm\"")), "{build}: {served}");
        assert!(served.contains(&format!("href=\"{build}.js\"")), "{build}: {served}");
        assert!(!served.contains(&format!("href=\"{other}_bg.wasm\"")), "{build}: {served}");
        assert!(!served.contains("crowd"), "no study preloads the pilots' build: {served}");
    }
}
