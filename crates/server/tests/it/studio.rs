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
