//! The studio behind the researcher token: its files only with the token's
//! cookie, a form for the token without it, a wrong token refused and the
//! cookie not set, and the studio's files never served by the game's
//! static route.

use crate::support::{TestServer, study_toml};

#[tokio::test]
async fn the_studio_needs_the_researcher_token_and_keeps_it_in_a_cookie_for_its_path_only() {
    let s = TestServer::start(&study_toml("")).await;
    let studio = s.dir.path().join("web/studio");
    std::fs::create_dir_all(&studio).unwrap();
    std::fs::write(studio.join("index.html"), "<!doctype html><p>the studio</p>").unwrap();
    std::fs::write(studio.join("studio.js"), "export const x = 1;").unwrap();
    let mut c = s.client();
    // Without the token: the form, for every studio path; the files are not given.
    for path in ["/studio/", "/studio/studio.js", "/studio/index.html"] {
        let r = c.get(path).await.unwrap();
        let body = String::from_utf8_lossy(&r.body).to_string();
        assert_eq!(r.status, 401, "{path}");
        assert!(
            body.contains("Researcher token") && !body.contains("the studio</p>") && !body.contains("export"),
            "{path}: {body}"
        );
    }
    assert_eq!(c.get("/studio").await.unwrap().status, 308, "/studio goes to /studio/");
    // A wrong token: refused, no cookie.
    let form = |t: &str| format!("token={t}").into_bytes();
    let wrong = c
        .request_with(
            "POST",
            "/studio/login",
            Some(form("nope")),
            &[("content-type", "application/x-www-form-urlencoded")],
        )
        .await
        .unwrap();
    assert_eq!(wrong.status, 401);
    assert!(wrong.headers.get("set-cookie").is_none());
    assert!(String::from_utf8_lossy(&wrong.body).contains("not the researcher token"));
    // The right one: a cookie for the studio's path only, and back to the studio.
    let right = c
        .request_with(
            "POST",
            "/studio/login",
            Some(form(&s.token)),
            &[("content-type", "application/x-www-form-urlencoded")],
        )
        .await
        .unwrap();
    assert_eq!(right.status, 303, "{}", String::from_utf8_lossy(&right.body));
    let cookie = right.header("set-cookie").to_string();
    assert!(
        cookie.contains("Path=/studio") && cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"),
        "{cookie}"
    );
    let pair = cookie.split(';').next().unwrap().to_string();
    let page = c.request_with("GET", "/studio/", None, &[("cookie", &pair)]).await.unwrap();
    assert_eq!((page.status, String::from_utf8_lossy(&page.body).as_ref()), (200, "<!doctype html><p>the studio</p>"));
    let js = c.request_with("GET", "/studio/studio.js", None, &[("cookie", &pair)]).await.unwrap();
    assert_eq!(js.status, 200);
    assert!(js.header("content-type").contains("javascript"), "{}", js.header("content-type"));
    // A cookie with another token does not open it.
    let other = c.request_with("GET", "/studio/", None, &[("cookie", "adviser_studio=0123; x=y")]).await.unwrap();
    assert_eq!(other.status, 401);
    // A path out of the studio's folder is not served.
    let up = c.request_with("GET", "/studio/../researcher-token", None, &[("cookie", &pair)]).await.unwrap();
    assert_ne!(up.status, 200);
}

/// The study kitchen with its trays in another order and an id of its
/// own: other tables, and a session played with the wrong kitchen would not
/// replay.
fn lab_kitchen() -> String {
    let src = std::fs::read_to_string(crate::support::repo().join("assets/scenarios/burger-study.toml")).unwrap();
    let out = src.replace("id = \"burger-study\"", "id = \"lab-kitchen\"").replace("\"PBTKL\"", "\"PTBKL\"");
    assert_ne!(out, src);
    out
}

fn publish_body(toml: &str) -> serde_json::Value {
    serde_json::json!({ "scenario_toml": toml, "file": "lab.toml" })
}

async fn versions(s: &TestServer) -> Vec<store::ScenarioVersion> {
    s.state.store.scenario_versions("test-study").await.unwrap()
}

/// The kitchen of the tables the server serves at `path`.
async fn served_kitchen(c: &mut loadgen::http::Client, path: &str) -> std::sync::Arc<kitchen::Kitchen> {
    let r = c.get(path).await.unwrap();
    assert_eq!(r.status, 200, "{path}");
    let t = tables::Tables::from_json_as_written(&String::from_utf8_lossy(&r.body)).unwrap();
    std::sync::Arc::new(kitchen::Kitchen::new(t).unwrap())
}

#[tokio::test]
async fn a_published_scenario_goes_to_new_sessions_while_sessions_in_progress_keep_theirs_across_a_restart() {
    use crate::support::{complete, create, lines, play, post_lines};
    let s = TestServer::start(&study_toml("")).await;
    let old_hash = s.kitchen.tables().content_hash.clone();
    let mut p = s.client();
    // A session begun before the publish, half played.
    let (_, before) = create(&mut p, "before").await;
    let before = before.unwrap();
    let before_lines = lines(&play(&s.kitchen, &before, kitchen::BotKind::Compliant, 40));
    let half = before_lines.len() / 2;
    assert_eq!(post_lines(&mut p, &before.session, 0, &before_lines[..half]).await.status, 200);
    assert_eq!(versions(&s).await.len(), 1, "the study file's scenario is version 1");

    // A wrong token: refused, nothing stored.
    let mut wrong = s.client();
    wrong.authorization = Some("Bearer not-the-token".into());
    let r = wrong.post("/studio/publish", &publish_body(&lab_kitchen())).await.unwrap();
    assert_eq!((r.status, r.json()["code"].as_str()), (401, Some("unauthorized")));
    let r = s.client().post("/studio/publish", &publish_body(&lab_kitchen())).await.unwrap();
    assert_eq!(r.status, 401, "no token at all");
    // A mistake: its place in the file, nothing stored.
    let mut res = s.researcher();
    let broken = lab_kitchen().replace("F buns_r &&", "F (buns_r &&");
    let r = res.post("/studio/publish", &publish_body(&broken)).await.unwrap();
    let msg = r.json()["message"].as_str().unwrap_or_default().to_string();
    assert_eq!((r.status, r.json()["code"].as_str()), (422, Some("scenario_invalid")), "{msg}");
    assert!(msg.starts_with("lab.toml:") && msg.contains('^'), "{msg}");
    let unknown = lab_kitchen().replace("F tomato_r", "F onion_r");
    let r = res.post("/studio/publish", &publish_body(&unknown)).await.unwrap();
    assert_eq!(r.status, 422, "{}", String::from_utf8_lossy(&r.body));
    assert!(r.json()["message"].as_str().unwrap().contains("onion_r"));
    assert_eq!(versions(&s).await.len(), 1, "refusals store nothing");
    assert_eq!(s.state.versions.current().hash(), old_hash);

    // Published: version 2, current.
    let r = res.post("/studio/publish", &publish_body(&lab_kitchen())).await.unwrap();
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    assert_eq!(
        (v["number"].as_u64(), v["scenario"].as_str(), v["new"].as_bool()),
        (Some(2), Some("lab-kitchen"), Some(true))
    );
    let new_hash = v["tables_hash"].as_str().unwrap().to_string();
    assert_ne!(new_hash, old_hash);
    assert_eq!(p.get("/api/study").await.unwrap().json()["tables_hash"].as_str(), Some(new_hash.as_str()));
    // A new session gets it, and the page is told where its tables are.
    let r = p.post("/api/sessions", &serde_json::json!({ "participant_id": "after" })).await.unwrap();
    let info = r.json();
    assert_eq!(
        (info["tables_hash"].as_str(), info["scenario"].as_str()),
        (Some(new_hash.as_str()), Some("lab-kitchen"))
    );
    let path = format!("/{}", info["tables"].as_str().unwrap());
    let new_kitchen = served_kitchen(&mut p, &path).await;
    assert_eq!(new_kitchen.tables().content_hash, new_hash);
    assert_eq!(served_kitchen(&mut p, "/tables/burger-study.json").await.tables().content_hash, new_hash);
    let after = crate::support::Assigned {
        session: info["session"].as_str().unwrap().into(),
        condition: info["condition"].as_str().unwrap().parse().unwrap(),
        seed: info["seed"].as_u64().unwrap(),
        pid: "after".into(),
    };
    let after_lines = lines(&play(&new_kitchen, &after, kitchen::BotKind::Compliant, 40));
    assert_eq!(complete(&mut p, &after, &after_lines, 50).await.status, 200);
    assert_eq!(
        served_kitchen(&mut p, &format!("/tables/{}.json", old_hash.rsplit(':').next().unwrap()))
            .await
            .tables()
            .content_hash,
        old_hash,
        "the old version's tables are still served"
    );

    // Published again: the same version, current again (200).
    let r = res.post("/studio/publish", &publish_body(&lab_kitchen())).await.unwrap();
    assert_eq!((r.status, r.json()["number"].as_u64(), r.json()["new"].as_bool()), (200, Some(2), Some(false)));
    // The researcher page: the versions and each session's.
    let page = res.get("/api/researcher/overview").await.unwrap();
    let html = String::from_utf8_lossy(&page.body).to_string();
    assert!(html.contains("id=\"versions\"") && html.contains("data-version=\"2\""), "{html}");
    assert!(html.contains("(version 2)"), "{html}");
    let v2 = res.get("/api/researcher/versions/2").await.unwrap().json();
    assert_eq!((v2["scenario_toml"].as_str(), v2["current"].as_bool()), (Some(lab_kitchen().as_str()), Some(true)));
    assert_eq!(res.get("/api/researcher/versions/9").await.unwrap().status, 404);
    let list = res.get("/api/researcher/sessions?limit=10").await.unwrap().json();
    let version_of = |pid: &str| {
        list["sessions"].as_array().unwrap().iter().find(|r| r["participant_id"] == pid).unwrap()["version"].as_u64()
    };
    assert_eq!((version_of("before"), version_of("after")), (Some(1), Some(2)));

    // A restart: version 2 stays current (the study file's is known), and
    // the old session goes on with its own tables, rebuilt from the store.
    let dir = s.stop().await;
    let s = TestServer::start_in(dir, &study_toml("")).await;
    assert_eq!(s.state.versions.current().hash(), new_hash, "a restart does not undo a publish");
    assert_eq!(versions(&s).await.len(), 2);
    let mut p = s.client();
    let r = p.get(&format!("/api/sessions/{}", before.session)).await.unwrap();
    assert_eq!(
        (r.json()["playable"].as_bool(), r.json()["tables_hash"].as_str()),
        (Some(true), Some(old_hash.as_str()))
    );
    let r = post_lines(&mut p, &before.session, half, &before_lines[half..]).await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // Through to its code, on version 1.
    assert_eq!(complete(&mut p, &before, &before_lines, 500).await.status, 200);
}
