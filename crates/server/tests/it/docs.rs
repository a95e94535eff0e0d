//! `/docs`: the book beside the study, or a clear `not_built` without one.

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_book_is_served_at_docs_and_its_absence_is_not_built() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = test_config(dir.path(), &study_toml(""));
    config.web = dir.path().join("web");
    config.docs = dir.path().join("book");
    let server = server::Server::start(config).await.unwrap();
    let addr = server.addr;
    let state = std::sync::Arc::clone(&server.state);
    let task = tokio::spawn(async move { server.serve().await.unwrap() });
    let mut c = loadgen::http::Client::new(addr);

    // No book yet: the error names the command that builds it.
    let r = c.get("/docs/").await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("not_built")));
    assert!(r.json()["message"].as_str().unwrap().contains("cargo xtask docs"));

    std::fs::create_dir_all(dir.path().join("book/study")).unwrap();
    std::fs::write(dir.path().join("book/index.html"), "<html>the book</html>").unwrap();
    std::fs::write(dir.path().join("book/study/quickstart.html"), "<html>quick start</html>").unwrap();
    // `/docs` goes to `docs/`, so that the book's relative links work.
    let r = c.get("/docs").await.unwrap();
    assert_eq!((r.status, r.header("location")), (308, "docs/"));
    let r = c.get("/docs/").await.unwrap();
    assert_eq!(r.status, 200);
    assert_eq!(&r.body[..], b"<html>the book</html>");
    assert!(r.header("content-security-policy").contains("script-src 'self' 'unsafe-inline'"));
    assert!(r.header("content-security-policy").contains("frame-ancestors 'none'"));
    let r = c.get("/docs/study/quickstart.html").await.unwrap();
    assert_eq!((r.status, &r.body[..]), (200, &b"<html>quick start</html>"[..]));
    // A page the book does not have, and a path out of it.
    let r = c.get("/docs/no-such-page.html").await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("not_found")));
    let r = c.get("/docs/../study.toml").await.unwrap();
    assert_eq!(r.status, 404);
    assert!(!String::from_utf8_lossy(&r.body).contains("duration_s"), "nothing outside the book is served");

    state.shutdown();
    task.abort();
}
