//! Backups while a study runs: each a whole, owner-only SQLite copy under
//! its time's name, the newest `backup_keep` kept, every one readable by
//! `adviser verify`'s opening (`Store::open_to_verify`); `backup_every_s`
//! on PostgreSQL stops the server with a pointer to pg_dump.

use kitchen::BotKind;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn backups_are_whole_private_copies_and_the_newest_are_kept() {
    let srv = TestServer::start(&study_toml("backup_every_s = 3600\nbackup_keep = 2\n")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "b-1").await;
    let a = a.unwrap();
    let log = play(&srv.kitchen, &a, BotKind::Compliance(0.9), 80);
    assert_eq!(post_lines(&mut c, &a.session, 0, &lines(&log)).await.status, 200);
    let dir = srv.dir.path().join("data/backups");
    let mut made = Vec::new();
    for _ in 0..3 {
        made.push(server::backup::backup_once(&srv.state.store, &dir, "test-study", 2).await.unwrap());
        tokio::time::sleep(std::time::Duration::from_millis(5)).await;
    }
    let kept = server::backup::backups(&dir, "test-study").unwrap();
    assert_eq!(kept, made[1..], "the newest two");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777, 0o700);
        for k in &kept {
            assert_eq!(std::fs::metadata(k).unwrap().permissions().mode() & 0o777, 0o600, "{}", k.display());
        }
    }
    assert!(
        std::fs::read_dir(&dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(".partial"))
    );
    let scratch = tempfile::tempdir().unwrap();
    let copy = store::Store::open_to_verify(&store::Database::Sqlite(kept[1].clone()), scratch.path()).await.unwrap();
    let row = copy.session(&a.session).await.unwrap().expect("the session is in the backup");
    assert_eq!(row.stored as usize, lines(&log).len());
    assert_eq!(copy.meta("secret.pilot").await.unwrap(), None, "no secrets in a backup");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs PostgreSQL: ADVISER_TEST_POSTGRES=postgres://... and --ignored (.ci/run does)"]
async fn backups_on_postgres_are_refused_with_a_pointer_to_pg_dump() {
    let db = crate::store::postgres_database().await;
    let dir = tempfile::tempdir().unwrap();
    let mut config = test_config(dir.path(), &study_toml("backup_every_s = 3600\n"));
    config.database = Some(db);
    let e = server::Server::start(config).await.err().expect("refused").to_string();
    assert!(e.contains("pg_dump") && e.contains("adviser verify"), "{e}");
}
