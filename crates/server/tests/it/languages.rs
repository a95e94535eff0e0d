//! A study in several languages: each participant gets the page, the
//! questionnaire, the check and the endings in their language (`?lang=` or
//! the browser's list), the session keeps it (stored, in its log's header,
//! exported); a lab's own language file replaces the shipped words; a
//! mistake in a language file or a translated questionnaire of another
//! shape stops the server at `FILE:LINE:COL`.

use kitchen::BotKind;
use kitchen::words::Language;
use loadgen::http::Client;
use serde_json::json;

use crate::support::*;

const TWO: &str = "id = \"two\"\ntitle = \"Cooking with a robot\"\nscenario = \"burger-study\"\n\
                   conditions = [\"text\"]\nduration_s = 120\nconsent = \"I agree.\"\n\
                   languages = [\"en\", \"de\"]\n[translations.de]\ntitle = \"Kochen mit einem Roboter\"\n\
                   consent = \"Ich stimme zu.\"\n";

async fn create_in(c: &mut Client, pid: &str, language: &str) -> Assigned {
    let r = c.post("/api/sessions", &json!({ "participant_id": pid, "language": language })).await.unwrap();
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    Assigned {
        session: v["session"].as_str().unwrap().into(),
        condition: v["condition"].as_str().unwrap().parse().unwrap(),
        seed: v["seed"].as_u64().unwrap(),
        pid: pid.into(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_in_two_languages_serves_each_participant_in_theirs() {
    let srv = TestServer::start(TWO).await;
    let mut c = srv.client();
    let de = c.get("/api/study?lang=de-CH,de;q=0.9,en").await.unwrap().json();
    assert_eq!((de["language"].as_str(), de["title"].as_str()), (Some("de"), Some("Kochen mit einem Roboter")));
    assert_eq!(de["languages"], json!(["en", "de"]));
    assert_eq!(de["text"]["page"]["continue"], "Weiter");
    assert_eq!(de["text"]["game"]["start"], "Los");
    assert_eq!(de["consent_html"], "<p>Ich stimme zu.</p>\n");
    let form = de["questionnaire_html"].as_str().unwrap();
    assert!(form.contains("Über den Roboter") && form.contains("Antworten absenden"), "{form}");
    // A language the study lacks: its first.
    let en = c.get("/api/study?lang=sv").await.unwrap().json();
    assert_eq!((en["language"].as_str(), en["title"].as_str()), (Some("en"), Some("Cooking with a robot")));
    let paper =
        server::pages::questionnaire_form(&study::questionnaire::Questionnaire::paper(), study::language::english());
    assert_eq!(en["questionnaire_html"].as_str(), Some(paper.as_str()), "English as before");

    // A German session: its log must be German (the header's options), and its sentences are.
    let a = create_in(&mut c, "de-1", "de").await;
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    assert_eq!(info["language"], "de");
    let english = play(&srv.kitchen, &a, BotKind::Compliant, 30);
    let r = post_lines(&mut c, &a.session, 0, &lines(&english)).await;
    assert_eq!(
        (r.status, r.json()["code"].as_str(), r.json()["field"].as_str()),
        (422, Some("header_mismatch"), Some("options")),
        "an English log for a German session"
    );
    let options = kitchen::Options { language: Language::German, ..kitchen::Options::default() };
    let german = kitchen::simulate(&srv.kitchen, a.condition, BotKind::Compliant, a.seed, &a.pid, 200, options);
    let ls = lines(&german);
    assert!(ls[0].contains("\"language\":\"de\""), "{}", ls[0]);
    assert!(ls.iter().any(|l| l.contains("\"sentence\":\"Bitte")), "German sentences in the log");
    let done = complete(&mut c, &a, &ls, 64).await;
    assert_eq!(done.status, 200, "{}", String::from_utf8_lossy(&done.body));
    assert_eq!(done.json()["ending"]["message"], "Danke für deine Teilnahme!");
    // An English one, and a decline in German.
    let b = create_in(&mut c, "en-1", "en").await;
    let done = complete(&mut c, &b, &lines(&play(&srv.kitchen, &b, BotKind::Compliant, 200)), 64).await;
    assert_eq!(done.json()["ending"]["message"], "Thank you for taking part!");
    let r = c.post("/api/declines", &json!({ "participant_id": "de-2", "language": "de" })).await.unwrap();
    assert!(r.json()["ending"]["message"].as_str().unwrap().starts_with("Du hast der Teilnahme nicht zugestimmt"));

    // The export: each session's language, last.
    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (header, rows) = csv_rows(&csv.body);
    assert_eq!(header.last().map(String::as_str), Some("language"));
    let lang_of = |pid: &str| rows.iter().find(|r| r[0] == pid).unwrap()[col(&header, "language")].clone();
    assert_eq!((lang_of("de-1"), lang_of("en-1")), ("de".to_string(), "en".to_string()));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_english_only_study_exports_no_language_column() {
    let srv = TestServer::start(&study_toml("")).await;
    let mut c = srv.client();
    let v = c.get("/api/study").await.unwrap().json();
    assert_eq!((v["language"].as_str(), v["languages"].clone()), (Some("en"), json!(["en"])));
    let a = create_in(&mut c, "p", "de").await;
    let info = c.get(&format!("/api/sessions/{}", a.session)).await.unwrap().json();
    assert_eq!(info["language"], "en", "a language the study lacks: its own");
    let csv = srv.researcher().get("/api/export/sessions.csv").await.unwrap();
    let (header, _) = csv_rows(&csv.body);
    assert!(!header.iter().any(|h| h == "language"), "{header:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_labs_language_file_replaces_the_shipped_words_and_its_mistakes_stop_the_server_where_they_are() {
    let shipped = study::language::DE_TOML;
    let own = shipped.replace("submit = \"Antworten absenden\"", "submit = \"Abschicken\"");
    assert_ne!(own, shipped);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("unser-de.toml"), &own).unwrap();
    let study = format!("{TWO}[language_files]\nde = \"unser-de.toml\"\n");
    let srv = TestServer::start_in(dir, &study).await;
    let v = srv.client().get("/api/study?lang=de").await.unwrap().json();
    let form = v["questionnaire_html"].as_str().unwrap();
    assert!(form.contains(">Abschicken</button>") && !form.contains("Antworten absenden"), "{form}");
    assert_eq!(v["text"]["page"]["continue"], "Weiter");
    drop(srv);

    // A missing key, a changed placeholder, a file for another language: each at its place.
    for (broken, want, file_line) in [
        (shipped.replace("back = \"Zurück\"\n", ""), "`[questionnaire]` has no `back`", true),
        (
            shipped.replace("Du hast {n} Versuche.", "Du hast {k} Versuche."),
            "placeholders of en.toml's ({n}), not {k}",
            true,
        ),
        (shipped.replace("code = \"de\"", "code = \"en\""), "is the `en` language file, not `de`'s", false),
    ] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("unser-de.toml"), &broken).unwrap();
        let e = match TestServer::try_start_in(dir, &study).await {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{want}: the server started"),
        };
        assert!(e.contains(want), "{e}");
        let at = if file_line { "unser-de.toml:" } else { "study.toml:" };
        assert!(e.contains(at) && e.contains('^'), "{want}: at {at} with a caret: {e}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_translated_questionnaire_must_ask_what_the_studys_does() {
    let dir = tempfile::tempdir().unwrap();
    let data = repo().join("crates/server/tests/data");
    std::fs::copy(data.join("lab-questionnaire.toml"), dir.path().join("lab.toml")).unwrap();
    std::fs::copy(data.join("lab-questionnaire.de.toml"), dir.path().join("lab.de.toml")).unwrap();
    let study = "id = \"s\"\ntitle = \"T\"\nscenario = \"burger-study\"\nconditions = [\"text\"]\nduration_s = 120\n\
                 consent = \"I agree.\"\nquestionnaire = \"lab.toml\"\nlanguages = [\"en\", \"de\"]\n\
                 [translations.de]\ntitle = \"T\"\nconsent = \"Ja.\"\nquestionnaire = \"lab.de.toml\"\n";
    let e = match TestServer::try_start_in(dir, study).await {
        Err(e) => e.to_string(),
        Ok(_) => panic!("the server started"),
    };
    assert!(e.contains("study.toml:12:17:"), "at the translation's questionnaire: {e}");
    assert!(
        e.contains("the de questionnaire does not ask what the study's does: the comprehension check differs"),
        "{e}"
    );
}
