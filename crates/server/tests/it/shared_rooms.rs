//! The PostgreSQL store's parts for rooms across instances: a room's lease
//! has one holder and fences the appends of any other, expired leases are
//! taken by exactly one of several instances at once, the lobby is matched
//! once however many instances match together, and notifications arrive
//! whole and in order. Ignored without PostgreSQL (see `store`).

use std::collections::BTreeSet;

use study::rows::{Appended, Claim, LobbyEntry, RoomAppend, RoomCreated, RoomRow};

use crate::store::{created, fresh, new_room, new_session};

fn append(rid: i64, from: u32, runner: &str) -> RoomAppend {
    RoomAppend {
        rid,
        from,
        lines: vec![format!("{{\"line\":{from}}}")],
        ended: false,
        seats: vec![],
        now_ms: 1_000,
        runner: Some(runner.to_string()),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn a_room_lease_has_one_holder_and_a_runner_without_it_stores_nothing() {
    let f = fresh("postgres").await;
    let pg = f.store.coordination().expect("postgres coordinates").clone();
    let a = created(&f.store, new_session("la", 1)).await.session;
    let RoomCreated::New(r) = f.store.create_room(new_room(&[Some(&a), None], 0)).await.unwrap() else { panic!() };
    let lease = 5_000;
    assert!(matches!(pg.claim_room(&r.room, "aaaa", 10_000, lease).await.unwrap(), Claim::Claimed(_)));
    assert_eq!(pg.claim_room(&r.room, "bbbb", 12_000, lease).await.unwrap(), Claim::Held { runner: "aaaa".into() });
    // Only the holder's appends hold.
    assert!(matches!(f.store.append_room(append(r.id, 0, "bbbb")).await.unwrap(), Appended::Moved { stored: 0 }));
    assert_eq!(f.store.append_room(append(r.id, 0, "aaaa")).await.unwrap(), Appended::Stored);
    // Renewed, it holds on; run out, another takes it and the old holder is fenced off.
    assert_eq!(pg.renew_leases("aaaa", &[r.id], 14_000, lease).await.unwrap(), vec![r.id]);
    assert!(matches!(pg.claim_room(&r.room, "bbbb", 18_999, lease).await.unwrap(), Claim::Held { .. }));
    assert!(matches!(pg.claim_room(&r.room, "bbbb", 19_001, lease).await.unwrap(), Claim::Claimed(_)));
    assert!(matches!(f.store.append_room(append(r.id, 1, "aaaa")).await.unwrap(), Appended::Moved { stored: 1 }));
    assert!(pg.renew_leases("aaaa", &[r.id], 19_500, lease).await.unwrap().is_empty(), "the lease is b's");
    assert_eq!(f.store.append_room(append(r.id, 1, "bbbb")).await.unwrap(), Appended::Stored);
    assert_eq!(f.store.room_lines(r.id).await.unwrap().len(), 2);
    assert_eq!(
        pg.runners(std::slice::from_ref(&r.room), 20_000).await.unwrap(),
        vec![(r.room.clone(), Some("bbbb".into()))]
    );
    // Given up, it is free at once; an ended room is nobody's.
    pg.release_leases("bbbb", &[r.id]).await.unwrap();
    assert_eq!(pg.runners(std::slice::from_ref(&r.room), 20_001).await.unwrap(), vec![(r.room.clone(), None)]);
    let end = RoomAppend { ended: true, ..append(r.id, 2, "bbbb") };
    assert!(matches!(pg.claim_room(&r.room, "bbbb", 20_002, lease).await.unwrap(), Claim::Claimed(_)));
    assert_eq!(f.store.append_room(end).await.unwrap(), Appended::Stored);
    assert_eq!(pg.claim_room(&r.room, "cccc", 99_000, lease).await.unwrap(), Claim::Closed);
    assert!(pg.take_expired("s", "cccc", 99_000, lease, 10).await.unwrap().is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn rooms_whose_lease_ran_out_are_taken_over_by_exactly_one_instance() {
    let f = fresh("postgres").await;
    let pg = f.store.coordination().unwrap().clone();
    let mut rooms = Vec::new();
    for i in 0..30u64 {
        let s = created(&f.store, new_session(&format!("t{i}"), i)).await.session;
        let RoomCreated::New(r) = f.store.create_room(new_room(&[Some(&s), None], i)).await.unwrap() else { panic!() };
        assert!(matches!(pg.claim_room(&r.room, "dead", 1_000, 5_000).await.unwrap(), Claim::Claimed(_)));
        rooms.push(r.room);
    }
    // Not yet run out: nobody takes them.
    assert!(pg.take_expired("s", "x", 5_999, 5_000, 100).await.unwrap().is_empty());
    // Three instances at once, 8 rooms a look each, until none is left.
    let mut taken: Vec<(String, String)> = Vec::new();
    loop {
        let looks: Vec<_> = ["x", "y", "z"]
            .into_iter()
            .map(|me| {
                let pg = pg.clone();
                tokio::spawn(async move { (me, pg.take_expired("s", me, 7_000, 5_000, 8).await.unwrap()) })
            })
            .collect();
        let mut any = false;
        for l in looks {
            let (me, rows) = l.await.unwrap();
            any |= !rows.is_empty();
            taken.extend(rows.into_iter().map(|r| (r.room, me.to_string())));
        }
        if !any {
            break;
        }
    }
    let once: BTreeSet<&String> = taken.iter().map(|t| &t.0).collect();
    assert_eq!((taken.len(), once.len()), (30, 30), "each room taken once: {taken:?}");
    for (room, me) in &taken {
        assert_eq!(pg.runners(std::slice::from_ref(room), 8_000).await.unwrap()[0].1.as_deref(), Some(me.as_str()));
    }
}

fn entry(session: &str, since_ms: i64) -> LobbyEntry {
    LobbyEntry { session: session.into(), participant_id: format!("p-{session}"), pilot: false, forced: None, since_ms }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn the_lobby_is_one_for_every_instance_and_matched_once() {
    let f = fresh("postgres").await;
    let pg = f.store.coordination().unwrap().clone();
    let mut keys = Vec::new();
    for i in 0..12u64 {
        keys.push(created(&f.store, new_session(&format!("w{i}"), i)).await.session);
    }
    // Six wait on each instance, arriving in turn.
    let on = |inst: usize| -> Vec<LobbyEntry> {
        keys.iter().enumerate().filter(|(i, _)| i % 2 == inst).map(|(i, k)| entry(k, 100 + i as i64)).collect()
    };
    pg.lobby_refresh("s", "aaaa", &on(0), 1_000, 0).await.unwrap();
    let all = pg.lobby_refresh("s", "bbbb", &on(1), 1_000, 0).await.unwrap();
    let order: Vec<&str> = all.iter().map(|e| e.session.as_str()).collect();
    assert_eq!(order, keys.iter().map(String::as_str).collect::<Vec<_>>(), "first arrival first, both instances");
    // A reconnect on the other instance keeps the first arrival.
    let moved = pg.lobby_refresh("s", "aaaa", &[entry(&keys[1], 5_000)], 1_100, 0).await.unwrap();
    assert_eq!(moved.iter().find(|e| e.session == keys[1]).unwrap().since_ms, 101);
    // Stale rows are not waiting.
    assert_eq!(pg.lobby_refresh("s", "aaaa", &[], 1_200, 1_050).await.unwrap().len(), 1);
    pg.lobby_refresh("s", "aaaa", &on(0), 2_000, 0).await.unwrap();
    pg.lobby_refresh("s", "bbbb", &on(1), 2_000, 0).await.unwrap();
    // Both instances match at once, each pairing everyone it sees: one of them matches each participant.
    let pair_all = |all: &[LobbyEntry]| {
        all.chunks(2)
            .filter(|c| c.len() == 2)
            .enumerate()
            .map(|(i, c)| new_room(&[Some(&c[0].session), Some(&c[1].session)], i as u64))
            .collect::<Vec<_>>()
    };
    let (x, y) = tokio::join!(
        pg.lobby_match("s", "aaaa", 1_500, 2_000, 5_000, pair_all),
        pg.lobby_match("s", "bbbb", 1_500, 2_000, 5_000, pair_all)
    );
    let made: Vec<_> = x.unwrap().into_iter().chain(y.unwrap()).collect();
    assert_eq!(made.len(), 6, "{made:?}");
    let seated: BTreeSet<String> = made.iter().flat_map(|r| r.seats.iter().filter_map(|s| s.session.clone())).collect();
    assert_eq!(seated.len(), 12);
    assert_eq!(pg.seated(&keys).await.unwrap().len(), 12);
    assert!(pg.lobby_refresh("s", "aaaa", &[], 2_100, 0).await.unwrap().is_empty(), "the matched left the lobby");
    // The matcher runs them.
    let runners = pg.runners(&made.iter().map(|r| r.room.clone()).collect::<Vec<_>>(), 2_100).await.unwrap();
    assert!(runners.iter().all(|(_, r)| r.is_some()), "{runners:?}");
    // Leaving takes only this instance's row.
    pg.lobby_refresh("s", "aaaa", &[entry("gone", 1)], 3_000, 0).await.unwrap();
    pg.lobby_leave("gone", "bbbb").await.unwrap();
    assert_eq!(pg.lobby_refresh("s", "aaaa", &[], 3_000, 0).await.unwrap().len(), 1);
    pg.lobby_leave("gone", "aaaa").await.unwrap();
    assert!(pg.lobby_refresh("s", "aaaa", &[], 3_000, 0).await.unwrap().is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn notifications_arrive_whole_and_in_order() {
    let f = fresh("postgres").await;
    let pg = f.store.coordination().unwrap().clone();
    let mut l = pg.listen("adviser_test_ch").await.unwrap();
    assert!(pg.listen("Bad Name").await.is_err());
    let n = pg.notifier();
    let big: String = "ü".repeat(12_000);
    let sent: Vec<String> = (0..300).map(|i| if i % 50 == 7 { format!("{i}{big}") } else { format!("m{i}") }).collect();
    for m in &sent {
        n.send("adviser_test_ch", m);
    }
    n.send("adviser_nobody", "dropped, nobody listens");
    let mut got = Vec::new();
    while got.len() < sent.len() {
        let m = tokio::time::timeout(std::time::Duration::from_secs(10), l.next()).await.unwrap().unwrap();
        got.push(m);
    }
    assert!(got == sent, "in order, whole");
    assert_eq!(n.failures(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn migrate_copies_rooms_with_their_seats_and_logs_and_checks_them() {
    let (src, dst) = (fresh("sqlite").await, fresh("postgres").await);
    let a = created(&src.store, new_session("ma", 1)).await.session;
    let b = created(&src.store, new_session("mb", 2)).await.session;
    let RoomCreated::New(r) = src.store.create_room(new_room(&[Some(&a), Some(&b)], 0)).await.unwrap() else {
        panic!()
    };
    let RoomCreated::New(lone) = src.store.create_room(new_room(&[None, None], 1)).await.unwrap() else { panic!() };
    for from in 0..3 {
        let a = RoomAppend { runner: None, ended: from == 2, ..append(r.id, from, "-") };
        assert_eq!(src.store.append_room(a).await.unwrap(), Appended::Stored);
    }
    let report = store::copy_store(&src.store, &dst.store).await.unwrap();
    let s = &report.studies["s"];
    assert_eq!((s.sessions, s.rooms, s.rooms_copied), (2, 2, 2), "{report:?}");
    let copied = dst.store.room(&r.room).await.unwrap().unwrap();
    assert_eq!(
        RoomRow { id: 0, ..copied.clone() },
        RoomRow { id: 0, ..src.store.room(&r.room).await.unwrap().unwrap() }
    );
    assert_eq!(dst.store.room_lines(copied.id).await.unwrap(), src.store.room_lines(r.id).await.unwrap());
    assert_eq!(dst.store.room_of(&b).await.unwrap().unwrap().room, r.room);
    assert!(dst.store.room(&lone.room).await.unwrap().is_some());
    // Again: nothing copied twice, the same hash.
    let again = store::copy_store(&src.store, &dst.store).await.unwrap();
    assert_eq!((again.studies["s"].rooms_copied, &again.studies["s"].rooms_hash), (0, &s.rooms_hash));
    // The PostgreSQL store's portable SQLite copy holds the rooms too.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("copy.sqlite");
    dst.store.sqlite_copy(file.clone()).await.unwrap();
    let back = store::Store::open(&store::Database::Sqlite(file), study::rows::Durability::Full).await.unwrap();
    assert_eq!(back.room_lines(back.room(&r.room).await.unwrap().unwrap().id).await.unwrap().len(), 3);
    // A destination whose room differs is named.
    let other = fresh("sqlite").await;
    let tampered = RoomRow { seed: 12345, ..src.store.room(&lone.room).await.unwrap().unwrap() };
    assert!(other.store.import_room(tampered, vec![]).await.unwrap());
    let e = store::copy_store(&src.store, &other.store).await.unwrap_err().to_string();
    assert!(e.contains(&format!("room {} of `s` differs", lone.room)), "{e}");
}
