//! Starting the server, step by step: the study file, the tables served to
//! the game (with their compressed copies), the data folder, the record of
//! which files the instances of one database run, the researcher token,
//! the pilot secret, the listener.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use kitchen::Kitchen;
use study::Study;
use study::ids::{random_hex, token_hash};

use crate::pilot::PilotKey;

/// Why the server cannot start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// A file, folder or address that cannot be used.
    #[error("{what} {path} ({set_by}): {cause}")]
    Io {
        /// What it is for (`cannot read the study file`, ...).
        what: &'static str,
        /// The path or address.
        path: PathBuf,
        /// The option or setting that names it.
        set_by: &'static str,
        /// The operating system's error (part of the message, not a separate source).
        cause: std::io::Error,
    },
    /// A study or scenario file with an error (already rendered with position and caret).
    #[error("{0}")]
    Invalid(String),
    /// Storage.
    #[error("{0}")]
    Store(#[from] store::StoreError),
}

/// A file error's message, naming the file and the option that set it.
pub(crate) fn io<'a>(
    what: &'static str,
    path: &'a Path,
    set_by: &'static str,
) -> impl FnOnce(std::io::Error) -> StartError + 'a {
    move |cause| StartError::Io { what, path: path.to_path_buf(), set_by, cause }
}

/// What the token set-up did (for the start message).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TokenStatus {
    /// A new token; shown once.
    Created(String),
    /// The token in the file is the one the database knows.
    Existing,
    /// The database knows a token but the file is gone or differs.
    Unknown,
}

/// The study file's text and the study it describes.
pub(crate) fn read_study(path: &Path) -> Result<(String, Study), StartError> {
    let src = std::fs::read_to_string(path).map_err(io("cannot read the study file", path, "--study"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let file = path.display().to_string();
    let mut study = study::parse_study(&src, base).map_err(|e| StartError::Invalid(e.render(&file, &src)))?;
    study.load_questionnaire(base, &file, &src).map_err(StartError::Invalid)?;
    Ok((src, study))
}

/// The study's tables as the server plays and serves them.
#[derive(Clone)]
pub struct Served {
    /// The kitchen (tables indexed for stepping).
    pub kitchen: Arc<Kitchen>,
    /// The per-human index, for a study with rooms.
    pub crowd: Option<Arc<kitchen::Crowd>>,
    /// The tables' JSON, and its gzip and Brotli copies.
    pub json: String,
    pub gz: axum::body::Bytes,
    pub br: axum::body::Bytes,
}

/// The study file's scenario: its path and text.
pub(crate) fn read_scenario(scenarios: &Path, study: &Study) -> Result<(PathBuf, String), StartError> {
    let scenario_path = scenarios.join(format!("{}.toml", study.scenario));
    let ssrc = std::fs::read_to_string(&scenario_path).map_err(io(
        "cannot read the scenario file",
        &scenario_path,
        "the study's `scenario` in the folder --scenarios",
    ))?;
    Ok((scenario_path, ssrc))
}

/// Synthesize a scenario's tables (`ssrc`, named `label` in messages),
/// check that the study and the scenario agree on the number of humans and
/// that the tables hold every condition's advice, and index them. The same
/// checks for the study file's scenario at start and for one the studio
/// publishes.
pub(crate) fn build_served(
    ssrc: &str,
    label: &str,
    study_file: &Path,
    study_src: &str,
    study: &Study,
) -> Result<Served, StartError> {
    let invalid = |e: &dyn std::fmt::Display| StartError::Invalid(format!("{label}: {e}"));
    let scenario = layout::parse_scenario(ssrc).map_err(|e| StartError::Invalid(e.render(label, ssrc)))?;
    let tables = synthesis::synthesize(&scenario, &synthesis::Options::default())
        .map_err(|e| {
            StartError::Invalid(match e.diagnose() {
                synthesis::Diagnosis::Limit(m) => format!("{label}: {m}"),
                synthesis::Diagnosis::Mistake(err) => err.render(label, ssrc),
            })
        })?
        .tables;
    let json = tables.to_json();
    let scenario_humans = tables.kitchen.as_ref().map_or(1, |k| k.layout.num_humans() as u32);
    let study_humans = study.rooms.as_ref().map_or(1, |r| r.humans);
    if scenario_humans != study_humans {
        return Err(StartError::Invalid(format!(
            "{}: the study has `humans = {study_humans}` but its scenario `{}` has {scenario_humans} human{}; \
             set `humans = {scenario_humans}` in the study file, or pick a scenario for {study_humans}",
            study_file.display(),
            scenario.id,
            if scenario_humans == 1 { "" } else { "s" },
        )));
    }
    let kitchen = if study.rooms.is_some() { Kitchen::with_humans(tables) } else { Kitchen::new(tables) }
        .map_err(|e| invalid(&e))?;
    // A condition whose advice the tables do not hold would run without any.
    for &c in &study.conditions {
        kitchen.supports(c).map_err(|e| StartError::Invalid(format!("{}: {e}", study_file.display())))?;
    }
    if let Some(span) = &study.require_exact_plan
        && let Some(b) = kitchen.tables().next_move.as_ref().and_then(|p| p.bounded.as_ref())
    {
        let msg = format!(
            "the study requires the exact NextMove planner, but scenario `{}` does not fit it: {}; \
             allow the bounded planner (`next_move_planner = \"any\"`) or pick a smaller kitchen",
            scenario.id, b.exact_error
        );
        let e = layout::ScenarioError::at(span.clone(), msg);
        return Err(StartError::Invalid(e.render(&study_file.display().to_string(), study_src)));
    }
    let kitchen = Arc::new(kitchen);
    let crowd = match &study.rooms {
        Some(_) => Some(Arc::new(kitchen::Crowd::new(Arc::clone(&kitchen)).map_err(|e| invalid(&e))?)),
        None => None,
    };
    Ok(Served { kitchen, crowd, gz: gzip(&json), br: brotli(&json), json })
}

fn gzip(text: &str) -> axum::body::Bytes {
    crate::encoding::gzip(text.as_bytes(), 9)
}

/// Tables up to this size are compressed at Brotli's densest setting.
const BROTLI_DENSE_MAX: usize = 2 << 20;

fn brotli(text: &str) -> axum::body::Bytes {
    // The densest setting for tables a participant's page loads (the study
    // kitchen's: a few hundred KB); large tables (a 12-ingredient kitchen's
    // are 11 MB) at quality 9, which takes a second where 11 takes half a minute.
    crate::encoding::brotli(text.as_bytes(), if text.len() > BROTLI_DENSE_MAX { 9 } else { 11 })
}

/// On a database other instances share, every instance must serve the same
/// study: the first to start records its files' hash, the others compare
/// (a warning when they differ; this one's are recorded then).
pub(crate) async fn record_files(
    store: &store::Store,
    study: &Study,
    src: &str,
    kitchen: &Kitchen,
) -> Result<Option<String>, StartError> {
    if !store.shared() {
        return Ok(None);
    }
    let ours = token_hash(&format!("{src}\n{}", kitchen.tables().content_hash));
    let key = format!("study.{}.sha256", study.id);
    if store.set_meta(&key, &ours, false).await? || store.meta(&key).await?.as_deref() == Some(ours.as_str()) {
        return Ok(None);
    }
    store.set_meta(&key, &ours, true).await?;
    Ok(Some(format!(
        "the database's study `{}` was last started from another study file or scenario: every \
         instance on one database must run the same files (this one's are recorded now)",
        study.id
    )))
}

/// The pilot secret: the database's on a shared database (every instance
/// signs and checks with one secret), else the data folder's file.
pub(crate) async fn setup_pilot(store: &store::Store, file: &Path, renew: bool) -> Result<PilotKey, StartError> {
    if store.shared() {
        return setup_shared_pilot_secret(store, renew).await;
    }
    setup_pilot_secret(file, renew).map_err(io("cannot read or write the pilot secret", file, "--data"))
}

/// Listen on `bind`; the address it got (port 0: any free port).
pub(crate) async fn bind(bind: SocketAddr) -> Result<(tokio::net::TcpListener, SocketAddr), StartError> {
    let err = |what: &'static str| {
        move |cause| StartError::Io { what, path: PathBuf::from(bind.to_string()), set_by: "--bind", cause }
    };
    let listener = tokio::net::TcpListener::bind(bind).await.map_err(err("cannot listen on"))?;
    let addr = listener.local_addr().map_err(err("cannot read the address of"))?;
    Ok((listener, addr))
}

pub(crate) async fn setup_token(
    store: &store::Store,
    file: &Path,
    renew: bool,
) -> Result<(String, TokenStatus), StartError> {
    let known = store.meta("researcher_token_sha256").await?;
    if let Some(h) = &known
        && !renew
    {
        let matches = std::fs::read_to_string(file).is_ok_and(|t| token_hash(&t) == *h);
        return Ok((h.clone(), if matches { TokenStatus::Existing } else { TokenStatus::Unknown }));
    }
    let token = random_hex(32);
    let h = token_hash(&token);
    // Without `--new-token`, only if no other instance on a shared database
    // made one meanwhile: then that one holds.
    if !store.set_meta("researcher_token_sha256", &h, renew).await? {
        let theirs = store.meta("researcher_token_sha256").await?.unwrap_or_default();
        let matches = std::fs::read_to_string(file).is_ok_and(|t| token_hash(&t) == theirs);
        return Ok((theirs, if matches { TokenStatus::Existing } else { TokenStatus::Unknown }));
    }
    write_private(file, &format!("{token}\n")).map_err(io("cannot write the researcher token", file, "--data"))?;
    Ok((h, TokenStatus::Created(token)))
}

/// The pilot secret of a shared database: in its metadata (`secret.pilot`,
/// left out of exports), made by the first instance, read by the others.
async fn setup_shared_pilot_secret(store: &store::Store, renew: bool) -> Result<PilotKey, StartError> {
    let fresh = random_hex(32);
    store.set_meta("secret.pilot", &fresh, renew).await?;
    let secret = store.meta("secret.pilot").await?.unwrap_or(fresh);
    PilotKey::from_hex(&secret)
        .ok_or_else(|| StartError::Invalid("the database's pilot secret is not 64 hex digits".into()))
}

/// Creates the data folder owner-only (0700); an existing folder is left as
/// it is, with a warning when others can read it.
pub(crate) fn private_folder(dir: &Path) -> std::io::Result<Option<String>> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
        if !dir.exists() {
            std::fs::DirBuilder::new().recursive(true).mode(0o700).create(dir)?;
            return Ok(None);
        }
        let mode = std::fs::metadata(dir)?.permissions().mode() & 0o777;
        Ok((mode & 0o077 != 0).then(|| {
            format!(
                "the data folder {} has mode {mode:04o}: others may read participant data (chmod 700 {})",
                dir.display(),
                dir.display()
            )
        }))
    }
    #[cfg(not(unix))]
    {
        std::fs::create_dir_all(dir)?;
        Ok(None)
    }
}

/// The pilot secret: read from `file`, or made (256 random bits, owner-only)
/// when it is missing, unreadable as a secret, or `renew` is set.
fn setup_pilot_secret(file: &Path, renew: bool) -> std::io::Result<PilotKey> {
    if !renew
        && let Ok(text) = std::fs::read_to_string(file)
        && let Some(key) = PilotKey::from_hex(&text)
    {
        return Ok(key);
    }
    let secret = random_hex(32);
    write_private(file, &format!("{secret}\n"))?;
    Ok(PilotKey::from_hex(&secret).expect("64 hex digits"))
}

fn write_private(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let tmp = path.with_extension("tmp");
    let _ = std::fs::remove_file(&tmp);
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(0o600);
    }
    let mut f = opts.open(&tmp)?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    std::fs::rename(&tmp, path)
}
