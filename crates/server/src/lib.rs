//! The study server: a study file, the participant flow's API (sessions,
//! log batches checked by server-side replay, the questionnaire, the
//! completion code), durable storage in embedded SQLite, streaming exports
//! in the original study's columns, and the researcher page.
//!
//! Participants' logs arrive in batches while they play; every new step is
//! re-simulated through `kitchen` before it is stored, so what the database
//! holds is exactly what the kitchen's rules produce, and every result row is
//! derived from the stored log, never taken from the client.
//!
//! ```no_run
//! # async fn run() -> Result<(), Box<dyn std::error::Error>> {
//! let config = server::Config::new("assets/studies/burger-study.toml", "study-data");
//! let server = server::Server::start(config).await?;
//! println!("listening on {}", server.addr);
//! server.serve().await?;
//! # Ok(()) }
//! ```

pub mod api;
pub mod app;
pub mod auth;
pub mod batch;
pub mod body;
pub mod dashboard;
pub mod error;
pub mod export;
pub mod export_rooms;
pub mod files;
pub mod live;
pub mod pages;
pub mod pilot;
pub mod ratelimit;
pub mod rooms;
pub mod routes;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use kitchen::Kitchen;
use study::ids::{random_hex, token_hash};

pub use crate::app::AppState;
pub use study::{Completion, Study, parse_study};

/// How to run the server.
#[derive(Clone, Debug)]
pub struct Config {
    /// The study file.
    pub study: PathBuf,
    /// The data folder (database, researcher token).
    pub data: PathBuf,
    /// Address to listen on.
    pub bind: SocketAddr,
    /// The built game (`cargo xtask web`), served at `/`.
    pub web: PathBuf,
    /// Where scenario files are (`<id>.toml`).
    pub scenarios: PathBuf,
    /// Where the data is stored: `None` is `study.sqlite` in the data folder.
    pub database: Option<store::Database>,
    /// Commit durability.
    pub sync: store::Durability,
    /// Replace the researcher token with a new one.
    pub new_token: bool,
}

impl Config {
    /// Defaults for a study file and data folder: 127.0.0.1:8080, `target/web`,
    /// scenarios next to the study folder (`../scenarios`), `synchronous=FULL`.
    pub fn new(study: impl Into<PathBuf>, data: impl Into<PathBuf>) -> Config {
        let study: PathBuf = study.into();
        let scenarios =
            study.parent().and_then(Path::parent).map_or_else(|| PathBuf::from("scenarios"), |p| p.join("scenarios"));
        Config {
            study,
            data: data.into(),
            bind: SocketAddr::from(([127, 0, 0, 1], 8080)),
            web: PathBuf::from("target/web"),
            scenarios,
            database: None,
            sync: store::Durability::Full,
            new_token: false,
        }
    }
}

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

fn io<'a>(what: &'static str, path: &'a Path, set_by: &'static str) -> impl FnOnce(std::io::Error) -> StartError + 'a {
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

/// A bound server, not yet serving.
pub struct Server {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// Shared state.
    pub state: Arc<AppState>,
    /// The token.
    pub token: TokenStatus,
    /// Where the researcher token is.
    pub token_file: PathBuf,
    /// Things the researcher should know at start (a data folder others can read).
    pub warnings: Vec<String>,
    listener: tokio::net::TcpListener,
}

impl Server {
    /// Read the study, synthesize its tables, open the database, set up the token, bind.
    pub async fn start(config: Config) -> Result<Server, StartError> {
        let src = std::fs::read_to_string(&config.study).map_err(io(
            "cannot read the study file",
            &config.study,
            "--study",
        ))?;
        let base = config.study.parent().unwrap_or(Path::new("."));
        let study = parse_study(&src, base)
            .map_err(|e| StartError::Invalid(e.render(&config.study.display().to_string(), &src)))?;
        let study_limit = study.sessions_per_minute;
        let scenario_path = config.scenarios.join(format!("{}.toml", study.scenario));
        let ssrc = std::fs::read_to_string(&scenario_path).map_err(io(
            "cannot read the scenario file",
            &scenario_path,
            "the study's `scenario` in the folder --scenarios",
        ))?;
        let scenario = layout::parse_scenario(&ssrc)
            .map_err(|e| StartError::Invalid(e.render(&scenario_path.display().to_string(), &ssrc)))?;
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default())
            .map_err(|e| StartError::Invalid(format!("{}: {e}", scenario_path.display())))?
            .tables;
        let tables_json = tables.to_json();
        let tables_gz = {
            let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
            std::io::Write::write_all(&mut enc, tables_json.as_bytes()).expect("writing to memory");
            axum::body::Bytes::from(enc.finish().expect("writing to memory"))
        };
        let tables_br = {
            let mut out = Vec::new();
            let params = brotli::enc::BrotliEncoderParams { quality: 11, lgwin: 22, ..Default::default() };
            brotli::BrotliCompress(&mut tables_json.as_bytes(), &mut out, &params).expect("writing to memory");
            axum::body::Bytes::from(out)
        };
        let scenario_humans = tables.kitchen.as_ref().map_or(1, |k| k.layout.num_humans() as u32);
        let study_humans = study.rooms.as_ref().map_or(1, |r| r.humans);
        if scenario_humans != study_humans {
            return Err(StartError::Invalid(format!(
                "{}: the study has `humans = {study_humans}` but its scenario `{}` has {scenario_humans} human{}; \
                 set `humans = {scenario_humans}` in the study file, or pick a scenario for {study_humans}",
                config.study.display(),
                study.scenario,
                if scenario_humans == 1 { "" } else { "s" },
            )));
        }
        let kitchen = if study.rooms.is_some() { Kitchen::with_humans(tables) } else { Kitchen::new(tables) }
            .map_err(|e| StartError::Invalid(format!("{}: {e}", scenario_path.display())))?;
        let kitchen = Arc::new(kitchen);
        let crowd = match &study.rooms {
            Some(_) => Some(Arc::new(
                kitchen::Crowd::new(Arc::clone(&kitchen))
                    .map_err(|e| StartError::Invalid(format!("{}: {e}", scenario_path.display())))?,
            )),
            None => None,
        };
        let data_warning =
            private_folder(&config.data).map_err(io("cannot create the data folder", &config.data, "--data"))?;
        let db = config.database.clone().unwrap_or_else(|| store::Database::Sqlite(config.data.join("study.sqlite")));
        let store = store::Store::open(&db, config.sync).await?;
        let mut warnings: Vec<String> = data_warning.into_iter().collect();
        if store.shared() {
            // Every instance on one database must serve the same study: the
            // first to start records its files' hash, the others compare.
            let ours = token_hash(&format!("{src}\n{}", kitchen.tables().content_hash));
            let key = format!("study.{}.sha256", study.id);
            if !store.set_meta(&key, &ours, false).await? && store.meta(&key).await?.as_deref() != Some(ours.as_str()) {
                warnings.push(format!(
                    "the database's study `{}` was last started from another study file or scenario: every \
                     instance on one database must run the same files (this one's are recorded now)",
                    study.id
                ));
                store.set_meta(&key, &ours, true).await?;
            }
        }
        let token_file = config.data.join("researcher-token");
        let (token_sha256, token) = setup_token(&store, &token_file, config.new_token).await?;
        let pilot_file = config.data.join("pilot-secret");
        let pilot = if store.shared() {
            // Every instance on the database signs and checks with one secret.
            setup_shared_pilot_secret(&store, config.new_token).await?
        } else {
            setup_pilot_secret(&pilot_file, config.new_token).map_err(io(
                "cannot read or write the pilot secret",
                &pilot_file,
                "--data",
            ))?
        };
        let listener = tokio::net::TcpListener::bind(config.bind).await.map_err(|cause| StartError::Io {
            what: "cannot listen on",
            path: PathBuf::from(config.bind.to_string()),
            set_by: "--bind",
            cause,
        })?;
        let addr = listener.local_addr().map_err(|cause| StartError::Io {
            what: "cannot read the address of",
            path: PathBuf::from(config.bind.to_string()),
            set_by: "--bind",
            cause,
        })?;
        let stopping = tokio::sync::watch::Sender::new(false);
        let rooms = match (&study.rooms, crowd) {
            (Some(rules), Some(crowd)) => Some(Arc::new(rooms::Rooms::new(rooms::RoomCtx {
                store: store.clone(),
                study: study.id.clone(),
                conditions: study.conditions.clone(),
                rules: rules.clone(),
                crowd,
                options: rooms::room_options(study.duration_s),
                duration_s: study.duration_s,
                stopping: stopping.subscribe(),
            }))),
            _ => None,
        };
        let live = live::LiveSessions::new(store.clone(), Arc::clone(&kitchen));
        let state = Arc::new(AppState {
            study,
            kitchen,
            rooms,
            stopping,
            tables_json,
            tables_gz,
            tables_br,
            store,
            token_sha256,
            web: config.web.clone(),
            data: config.data.clone(),
            live,
            pilot,
            session_limit: ratelimit::Limiter::new(study_limit),
        });
        Ok(Server { addr, state, token, token_file, listener, warnings })
    }

    /// The lines a researcher needs: one participant URL per condition, the
    /// researcher page and where the token is.
    pub fn banner(&self) -> String {
        let mut out = String::new();
        let base = format!("http://{}", self.addr);
        out.push_str(&format!(
            "study `{}` ({}), database {} ({})\n",
            self.state.study.id,
            self.state.study.title,
            self.state.store.describe(),
            self.state.store.backend()
        ));
        for w in &self.warnings {
            out.push_str(&format!("warning: {w}\n"));
        }
        out.push_str(&format!("participants (condition assigned by the server): {base}/?PROLIFIC_PID=<id>\n"));
        out.push_str("pilot links (marked pilot, kept out of balance and counts; a new secret with --new-token):\n");
        for &c in &self.state.study.conditions {
            let token = self.state.pilot.token(&self.state.study.id, c);
            out.push_str(&format!("{base}/?pilot={token}&condition={c}\n"));
        }
        out.push_str(&format!("researcher page: {base}/researcher\n"));
        match &self.token {
            TokenStatus::Created(t) => out.push_str(&format!(
                "researcher token (shown once; also in {} with mode 0600): {t}\n",
                self.token_file.display()
            )),
            TokenStatus::Existing => out.push_str(&format!("researcher token: in {}\n", self.token_file.display())),
            TokenStatus::Unknown if self.state.store.shared() => out.push_str(&format!(
                "researcher token: {} is missing or not the database's token; it is the token of the instance that \
                 made it (copy its researcher-token here), or start one instance with --new-token\n",
                self.token_file.display()
            )),
            TokenStatus::Unknown => out.push_str(&format!(
                "researcher token: {} is missing or not the database's token; start with --new-token to make a new one\n",
                self.token_file.display()
            )),
        }
        out
    }

    /// Serve until the process ends.
    pub async fn serve(self) -> std::io::Result<()> {
        if self.state.rooms.is_some() {
            // Rooms that were playing when the last process stopped go on
            // from their stored logs; the lobby matches from now on.
            let st = Arc::clone(&self.state);
            tokio::spawn(async move {
                let Some(r) = st.rooms.clone() else { return };
                match r.resume_all().await {
                    Ok(0) => {}
                    Ok(n) => eprintln!("resumed {n} room(s) from their stored logs"),
                    Err(e) => eprintln!("cannot resume the stored rooms: {e}"),
                }
                let mut stop = st.stopping.subscribe();
                tokio::select! {
                    _ = rooms::run_lobby(r) => {}
                    _ = async { stop.wait_for(|s| *s).await.is_ok() } => {}
                }
            });
        }
        let app = routes::router(self.state).into_make_service_with_connect_info::<SocketAddr>();
        // Without TCP_NODELAY a room round's several small WebSocket writes
        // (and an HTTP response written in parts) wait for the client's
        // delayed ACK, about 40 ms each: Nagle's algorithm, not the database,
        // was the rounds' latency floor.
        let listener = axum::serve::ListenerExt::tap_io(self.listener, |tcp| {
            if let Err(e) = tcp.set_nodelay(true) {
                eprintln!("cannot set TCP_NODELAY on a connection: {e}");
            }
        });
        axum::serve(listener, app).await
    }
}

async fn setup_token(store: &store::Store, file: &Path, renew: bool) -> Result<(String, TokenStatus), StartError> {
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
async fn setup_shared_pilot_secret(store: &store::Store, renew: bool) -> Result<pilot::PilotKey, StartError> {
    let fresh = random_hex(32);
    store.set_meta("secret.pilot", &fresh, renew).await?;
    let secret = store.meta("secret.pilot").await?.unwrap_or(fresh);
    pilot::PilotKey::from_hex(&secret)
        .ok_or_else(|| StartError::Invalid("the database's pilot secret is not 64 hex digits".into()))
}

/// Creates the data folder owner-only (0700); an existing folder is left as
/// it is, with a warning when others can read it.
fn private_folder(dir: &Path) -> std::io::Result<Option<String>> {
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
fn setup_pilot_secret(file: &Path, renew: bool) -> std::io::Result<pilot::PilotKey> {
    if !renew
        && let Ok(text) = std::fs::read_to_string(file)
        && let Some(key) = pilot::PilotKey::from_hex(&text)
    {
        return Ok(key);
    }
    let secret = random_hex(32);
    write_private(file, &format!("{secret}\n"))?;
    Ok(pilot::PilotKey::from_hex(&secret).expect("64 hex digits"))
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
