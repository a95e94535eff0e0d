//! What keeps a study's data whole and private: canonical stored lines,
//! owner-only files, security and caching headers, clear start errors.

use kitchen::BotKind;

use crate::support::*;

/// Regression: a step line sent pretty-printed (the same record, only
/// whitespace differs) passed the field check and was stored verbatim, line
/// breaks included, so the exported log no longer replayed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pretty_printed_line_is_refused_and_the_stored_log_stays_json_lines() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "pretty").await;
    let a = a.unwrap();
    let all = lines(&play(&srv.kitchen, &a, BotKind::Compliant, 12));
    assert_eq!(post_lines(&mut c, &a.session, 0, &all[..4]).await.status, 200);
    let v: serde_json::Value = serde_json::from_str(&all[4]).unwrap();
    let pretty = serde_json::to_string_pretty(&v).unwrap();
    let r = post_lines(&mut c, &a.session, 4, &[pretty]).await;
    assert_eq!(
        (r.status, r.json()["code"].as_str(), r.json()["line"].as_u64()),
        (422, Some("malformed_line"), Some(4))
    );
    assert_eq!(stored(&mut c, &a.session).await, 4, "nothing of the refused batch is stored");
    // The rest as written; every stored line is one line, and the export replays.
    assert_eq!(post_lines(&mut c, &a.session, 4, &all[4..]).await.status, 200);
    let mut res = srv.researcher();
    let sessions = res.get("/api/export/sessions.json?log=true").await.unwrap().json();
    let log: Vec<String> =
        sessions[0]["log"].as_array().unwrap().iter().map(|l| l.as_str().unwrap().to_string()).collect();
    assert_eq!(log, all);
    assert!(log.iter().all(|l| !l.contains('\n') && !l.contains('\r')));
    let parsed = kitchen::Log::from_jsonl(&(log.join("\n") + "\n")).unwrap();
    assert!(kitchen::replay(&srv.kitchen, &parsed).is_ok());
}

#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_data_folder_and_every_database_file_are_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let (_, a) = create(&mut c, "m").await;
    let a = a.unwrap();
    let all = lines(&play(&srv.kitchen, &a, BotKind::Compliant, 3));
    assert_eq!(post_lines(&mut c, &a.session, 0, &all).await.status, 200);
    let data = srv.dir.path().join("data");
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&data), 0o700);
    for f in ["study.sqlite", "study.sqlite-wal", "study.sqlite-shm", "researcher-token", "pilot-secret"] {
        let p = data.join(f);
        assert!(p.exists(), "{f}");
        assert_eq!(mode(&p), 0o600, "{f}");
    }
}

#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_wider_data_folder_is_reported_and_its_database_narrowed() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::set_permissions(&data, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::write(data.join("study.sqlite"), b"").unwrap();
    std::fs::set_permissions(data.join("study.sqlite"), std::fs::Permissions::from_mode(0o644)).unwrap();
    let s = server::Server::start(test_config(dir.path(), &study_toml(""))).await.unwrap();
    let banner = s.banner();
    assert!(banner.contains("warning: the data folder") && banner.contains("0755"), "{banner}");
    assert_eq!(std::fs::metadata(data.join("study.sqlite")).unwrap().permissions().mode() & 0o777, 0o600);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn responses_carry_security_and_caching_headers() {
    let dir = tempfile::tempdir().unwrap();
    let web = dir.path().join("web");
    std::fs::create_dir_all(&web).unwrap();
    std::fs::write(web.join("index.html"), "<!doctype html><html><head></head><body></body></html>").unwrap();
    std::fs::write(web.join("game.js"), "export {};").unwrap();
    std::fs::write(web.join("game.js.br"), b"brotli bytes").unwrap();
    let srv = TestServer::start_in(dir, &study_toml("")).await;
    let mut c = srv.client();
    let page = c.get("/").await.unwrap();
    assert_eq!(page.status, 200);
    let csp = page.header("content-security-policy").to_string();
    assert!(csp.contains("script-src 'self' 'wasm-unsafe-eval';"), "{csp}");
    assert!(!csp.split(';').any(|d| d.contains("script-src") && d.contains("unsafe-inline")), "{csp}");
    assert_eq!(page.header("x-content-type-options"), "nosniff");
    assert_eq!(page.header("referrer-policy"), "no-referrer");
    assert_eq!(page.header("cache-control"), "no-store");
    let rp = c.get("/researcher").await.unwrap();
    assert!(rp.header("content-security-policy").contains("frame-ancestors 'none'"));
    assert!(!String::from_utf8_lossy(&rp.body).contains("<script>"), "no inline script on the researcher page");
    let js = c.get("/researcher.js").await.unwrap();
    assert_eq!((js.status, js.header("content-type")), (200, "text/javascript; charset=utf-8"));
    let api = c.get("/api/study").await.unwrap();
    assert_eq!((api.header("cache-control"), api.header("x-content-type-options")), ("no-store", "nosniff"));
    // Static files revalidate; a reload gets 304.
    let f = c.get("/game.js").await.unwrap();
    assert_eq!(f.header("cache-control"), "no-cache");
    let modified = f.header("last-modified").to_string();
    assert!(!modified.is_empty());
    let again = c.request_with("GET", "/game.js", None, &[("if-modified-since", &modified)]).await.unwrap();
    assert_eq!(again.status, 304);
    // Brotli to browsers that take it.
    let br = c.request_with("GET", "/game.js", None, &[("accept-encoding", "gzip, br")]).await.unwrap();
    assert_eq!((br.header("content-encoding"), br.body.as_ref()), ("br", b"brotli bytes".as_ref()));
    // The tables: validated by their hash, Brotli that decodes to the JSON.
    let t = c.request_with("GET", "/tables/burger-study.json", None, &[("accept-encoding", "br")]).await.unwrap();
    assert_eq!((t.status, t.header("content-encoding"), t.header("cache-control")), (200, "br", "no-cache"));
    let mut json = Vec::new();
    brotli::BrotliDecompress(&mut t.body.as_ref(), &mut json).unwrap();
    assert_eq!(String::from_utf8(json).unwrap(), srv.kitchen.tables().to_json());
    let etag = t.header("etag").to_string();
    assert_eq!(etag, format!("\"{}\"", srv.kitchen.tables().content_hash));
    let t2 = c.request_with("GET", "/tables/burger-study.json", None, &[("if-none-match", &etag)]).await.unwrap();
    assert_eq!(t2.status, 304);
}

/// The page and `/api/study` (bodies made per request, most of a page
/// load's bytes besides the game) come compressed to a client that takes
/// it, Brotli before gzip, each decoding to the plain body; `Vary` says so.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_the_study_come_compressed_to_clients_that_take_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("web")).unwrap();
    let page =
        "<!doctype html><html><head><title>adviser</title></head><body>".to_string() + &"<p>words</p>".repeat(200);
    std::fs::write(dir.path().join("web/index.html"), page + "</body></html>").unwrap();
    let srv = TestServer::start_in(dir, &study_toml("")).await;
    let mut c = srv.client();
    for path in ["/", "/api/study?lang=en"] {
        let plain = c.get(path).await.unwrap();
        assert_eq!((plain.status, plain.header("content-encoding")), (200, ""), "{path}");
        assert!(plain.body.len() > 1000, "{path}: a body worth compressing");
        let br = c.request_with("GET", path, None, &[("accept-encoding", "gzip, deflate, br")]).await.unwrap();
        assert_eq!((br.status, br.header("content-encoding"), br.header("vary")), (200, "br", "accept-encoding"));
        assert_eq!(br.header("cache-control"), "no-store", "{path}");
        let mut decoded = Vec::new();
        brotli::BrotliDecompress(&mut br.body.as_ref(), &mut decoded).unwrap();
        assert_eq!(decoded, plain.body.as_ref(), "{path}: Brotli decodes to the plain body");
        assert!(br.body.len() * 2 < plain.body.len(), "{path}: {} of {} bytes", br.body.len(), plain.body.len());
        let gz = c.request_with("GET", path, None, &[("accept-encoding", "gzip")]).await.unwrap();
        assert_eq!(gz.header("content-encoding"), "gzip", "{path}");
        let mut decoded = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(gz.body.as_ref()), &mut decoded).unwrap();
        assert_eq!(decoded, plain.body.as_ref(), "{path}: gzip decodes to the plain body");
        let refused = c.request_with("GET", path, None, &[("accept-encoding", "br;q=0, gzip;q=0")]).await.unwrap();
        assert_eq!((refused.header("content-encoding"), refused.body.as_ref()), ("", plain.body.as_ref()), "{path}");
    }
}

/// Regression: a missing scenario printed the OS error twice and did not say
/// which option sets the path.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_missing_file_names_its_path_once_and_the_option_that_sets_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = test_config(dir.path(), &study_toml(""));
    config.scenarios = dir.path().join("nowhere");
    let Err(e) = server::Server::start(config).await else { panic!("started without its scenario") };
    // The message with its whole source chain, as `anyhow` prints it.
    let mut chain = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        chain.push_str(&format!(": {s}"));
        source = s.source();
    }
    assert_eq!(chain.matches("os error 2").count(), 1, "{chain}");
    assert!(chain.contains("nowhere/burger-study.toml") && chain.contains("--scenarios"), "{chain}");
}

/// Session creation is limited per client address (seen here through a
/// mocked remote address: the test server itself is on loopback, which is
/// never limited).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn too_many_sessions_from_one_address_get_429_with_retry_after() {
    use axum::extract::connect_info::MockConnectInfo;
    let dir = tempfile::tempdir().unwrap();
    let s = server::Server::start(test_config(dir.path(), &study_toml("sessions_per_minute = 3"))).await.unwrap();
    let remote: std::net::SocketAddr = "203.0.113.9:40000".parse().unwrap();
    let app = server::routes::router(std::sync::Arc::clone(&s.state)).layer(MockConnectInfo(remote));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let task = tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    let mut c = loadgen::http::Client::new(addr);
    for i in 0..3 {
        let (r, _) = create(&mut c, &format!("p{i}")).await;
        assert_eq!(r.status, 201);
    }
    let (r, _) = create(&mut c, "p3").await;
    assert_eq!((r.status, r.json()["code"].as_str()), (429, Some("too_many_sessions")));
    let wait: u64 = r.header("retry-after").parse().unwrap();
    assert!((1..=20).contains(&wait), "{wait}");
    assert_eq!(r.json()["retry_after_s"], wait);
    // The same server on its real (loopback) socket is not limited.
    let local = s.addr;
    tokio::spawn(async move { s.serve().await.unwrap() });
    let mut l = loadgen::http::Client::new(local);
    for i in 0..5 {
        let (r, _) = create(&mut l, &format!("local{i}")).await;
        assert_eq!(r.status, 201);
    }
    task.abort();
}

/// Behind a trusted reverse proxy (here the test's loopback client), the
/// session limit counts the forwarded client address (`X-Forwarded-For` or
/// `Forwarded`, right-most untrusted hop); a forged left part does not
/// count, and without `trusted_proxies` the headers are ignored.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn behind_a_trusted_proxy_the_limit_counts_the_forwarded_client() {
    async fn create_via(c: &mut loadgen::http::Client, pid: &str, header: (&str, &str)) -> u16 {
        let body = serde_json::to_vec(&serde_json::json!({ "participant_id": pid })).unwrap();
        c.request_with("POST", "/api/sessions", Some(body), &[header]).await.unwrap().status
    }
    let srv =
        TestServer::start(&study_toml("sessions_per_minute = 2\ntrusted_proxies = [\"127.0.0.1\", \"::1\"]")).await;
    let mut c = srv.client();
    let a = ("x-forwarded-for", "203.0.113.9");
    assert_eq!([create_via(&mut c, "a1", a).await, create_via(&mut c, "a2", a).await], [201, 201]);
    assert_eq!(create_via(&mut c, "a3", a).await, 429, "the forwarded client's third session in a minute");
    // Another client behind the same proxy has its own bucket, whatever it puts in front.
    let b = ("x-forwarded-for", "203.0.113.9, 198.51.100.4");
    assert_eq!(create_via(&mut c, "b1", b).await, 201);
    // RFC 7239's header, with a port: the same client as `a`.
    assert_eq!(create_via(&mut c, "a4", ("forwarded", "for=\"203.0.113.9:5555\";proto=https")).await, 429);
    // The proxy's own requests (no header) are loopback's: never limited.
    for i in 0..3 {
        assert_eq!(create(&mut c, &format!("local{i}")).await.0.status, 201);
    }
    // Without trusted proxies the header is a client's claim, ignored: loopback is never limited.
    let plain = TestServer::start(&study_toml("sessions_per_minute = 2")).await;
    let mut p = plain.client();
    for i in 0..4 {
        assert_eq!(create_via(&mut p, &format!("p{i}"), a).await, 201, "an untrusted peer's header is ignored");
    }
}

/// Under a base path (`base_path = "/burger"`): the page, its assets, the
/// API and the researcher page answer there, `/burger` redirects to
/// `/burger/`, the banner's links carry the prefix, and nothing answers
/// outside it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn everything_is_served_under_the_base_path() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("web")).unwrap();
    std::fs::write(dir.path().join("web/index.html"), "<html><head></head><body>game</body></html>").unwrap();
    std::fs::write(dir.path().join("web/flow.js"), "// flow").unwrap();
    let srv = TestServer::start_in(dir, &study_toml("base_path = \"/burger\"")).await;
    let mut c = srv.client();
    let r = c.get("/burger").await.unwrap();
    assert_eq!((r.status, r.header("location")), (308, "/burger/"), "the page needs its slash");
    let page = c.get("/burger/").await.unwrap();
    assert_eq!(page.status, 200, "{}", String::from_utf8_lossy(&page.body));
    assert!(String::from_utf8_lossy(&page.body).contains("game"));
    assert_eq!(c.get("/burger/flow.js").await.unwrap().status, 200);
    assert_eq!(c.get("/burger/api/study").await.unwrap().json()["id"], "test-study");
    assert_eq!(c.get("/burger/healthz").await.unwrap().status, 200);
    assert_eq!(c.get("/burger/researcher").await.unwrap().status, 200);
    let (r, a) = {
        let r = c.post("/burger/api/sessions", &serde_json::json!({ "participant_id": "based" })).await.unwrap();
        let s = r.json()["session"].as_str().map(String::from);
        (r, s)
    };
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    assert!(a.is_some());
    let mut res = srv.researcher();
    assert_eq!(res.get("/burger/api/export/sessions.csv").await.unwrap().status, 200);
    // Nothing answers outside the base path.
    for path in ["/", "/api/study", "/healthz", "/researcher", "/burgers/", "/flow.js"] {
        let r = c.get(path).await.unwrap();
        assert_eq!((r.status, r.json()["code"].as_str()), (404, Some("not_found")), "{path}");
    }
    let banner = srv.banner.clone();
    assert!(banner.contains("/burger/?pilot=") && banner.contains("/burger/researcher"), "{banner}");
}
