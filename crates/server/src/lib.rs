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
mod arrival;
pub mod auth;
pub mod backup;
pub mod body;
pub mod check;
pub mod client;
pub mod dashboard;
pub mod docs;
pub mod encoding;
pub mod ending;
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
pub mod sound_check;
mod start;
pub mod studio;
pub mod token;
pub mod versions;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use crate::app::AppState;
use crate::start::io;
pub use crate::start::{StartError, TokenStatus};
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
    /// The built book (`cargo xtask docs`), served at `/docs`.
    pub docs: PathBuf,
    /// Where scenario files are (`<id>.toml`).
    pub scenarios: PathBuf,
    /// Where the data is stored: `None` is `study.sqlite` in the data folder.
    pub database: Option<store::Database>,
    /// Commit durability.
    pub sync: store::Durability,
    /// Replace the researcher token with a new one.
    pub new_token: bool,
    /// Reverse proxies trusted besides the study file's `trusted_proxies`.
    pub trusted_proxies: study::proxies::TrustedProxies,
    /// The path everything is served under (`--base-path`; it overrides
    /// the study file's `base_path`).
    pub base_path: Option<String>,
    /// Instances sharing the study (`--instances`): each limits new
    /// sessions per address to `sessions_per_minute / instances`, rounded up.
    pub instances: u32,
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
            docs: PathBuf::from("target/book"),
            scenarios,
            database: None,
            sync: store::Durability::Full,
            new_token: false,
            trusted_proxies: study::proxies::TrustedProxies::default(),
            base_path: None,
            instances: 1,
        }
    }
}

/// Stops a serving server's rooms in order: on a shared database their
/// leases are given up first, so that the other instances take them at
/// once instead of after the lease runs out; then the rooms' tasks and the
/// lobby end (stored rounds stay as they are).
pub struct Stopper(Arc<AppState>);

impl Stopper {
    /// Stop the rooms (the caller then ends the process).
    pub async fn stop(&self) {
        if let Some(r) = &self.0.rooms {
            r.release_all().await;
        }
        self.0.stopping.send_replace(true);
    }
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

/// Check a study without serving it: read the study file and everything
/// it names (consent, questionnaire, language files), read the scenario,
/// synthesize its tables and check that they fit the study, exactly as a
/// start does, but touch no data folder and no database. The answer is a
/// summary for people (`adviser serve --check`).
pub fn check_study(config: &Config) -> Result<String, StartError> {
    let (src, study) = start::read_study(&config.study)?;
    let (scenario_path, scenario_src) = start::read_scenario(&config.scenarios, &study)?;
    let served = start::build_served(&scenario_src, &scenario_path.display().to_string(), &config.study, &src, &study)?;
    let conditions: Vec<String> = study.conditions.iter().map(|c| c.to_string()).collect();
    let languages: Vec<String> = study.languages.iter().map(|l| l.to_string()).collect();
    Ok(format!(
        "study `{}` ({}): ok
scenario {} ({}), tables {}
conditions: {}; {} s per session; languages: {}; {}
",
        study.id,
        study.title,
        study.scenario,
        scenario_path.display(),
        served.kitchen.tables().content_hash,
        conditions.join(", "),
        study.duration_s,
        languages.join(", "),
        match &study.rooms {
            Some(r) => format!("rooms of {} humans", r.humans),
            None => "one participant per game".to_string(),
        }
    ))
}

impl Server {
    /// Read the study, synthesize its tables, open the database, set up the token, bind.
    pub async fn start(config: Config) -> Result<Server, StartError> {
        let (src, study) = start::read_study(&config.study)?;
        let (scenario_path, scenario_src) = start::read_scenario(&config.scenarios, &study)?;
        let served =
            start::build_served(&scenario_src, &scenario_path.display().to_string(), &config.study, &src, &study)?;
        let data_warning =
            start::private_folder(&config.data).map_err(io("cannot create the data folder", &config.data, "--data"))?;
        let db = config.database.clone().unwrap_or_else(|| store::Database::Sqlite(config.data.join("study.sqlite")));
        let store = store::Store::open(&db, config.sync).await?;
        if study.backup_every_s.is_some() && store.shared() {
            return Err(StartError::Invalid(
                "`backup_every_s` backs up an SQLite database; on PostgreSQL back up with pg_dump (the book: \
                 Deploy, \"Backups\") and check the restored copy with `adviser verify`"
                    .into(),
            ));
        }
        let mut warnings: Vec<String> = data_warning.into_iter().collect();
        warnings.extend(start::record_files(&store, &study, &src, &served.kitchen).await?);
        let (versions, more) =
            versions::Versions::start(&store, &study, config.study.clone(), src.clone(), (served, scenario_src))
                .await?;
        warnings.extend(more);
        let versions = Arc::new(versions);
        let token_file = config.data.join("researcher-token");
        let (token_sha256, token) = start::setup_token(&store, &token_file, config.new_token).await?;
        let pilot = start::setup_pilot(&store, &config.data.join("pilot-secret"), config.new_token).await?;
        let (listener, addr) = start::bind(config.bind).await?;
        let stopping = tokio::sync::watch::Sender::new(false);
        let rooms = match &study.rooms {
            Some(rules) => Some(Arc::new(rooms::Rooms::new(rooms::RoomCtx {
                store: store.clone(),
                study: study.id.clone(),
                conditions: study.conditions.clone(),
                rules: rules.clone(),
                versions: Arc::clone(&versions),
                options: rooms::room_options(study.duration_s, study.default_language()),
                stopping: stopping.subscribe(),
                room_failed: study.outcomes.get(&study::outcome::Outcome::RoomFailed).cloned(),
                instance: store.shared().then(|| study::ids::random_hex(8)),
            }))),
            None => None,
        };
        let proxies = study.trusted_proxies.clone().with(&config.trusted_proxies);
        let shared = store.shared();
        if let Some(b) = &config.base_path {
            study::check_base_path(b).map_err(|e| StartError::Invalid(format!("--base-path: {e}")))?;
        }
        let base_path = config.base_path.clone().or_else(|| study.base_path.clone()).unwrap_or_default();
        let state = Arc::new(AppState {
            proxies,
            base_path,
            live: live::LiveSessions::new(store.clone(), Arc::clone(&versions)),
            session_limit: ratelimit::Limiter::new(ratelimit::share(study.sessions_per_minute, config.instances)),
            study,
            versions,
            rooms,
            stopping,
            store,
            token_sha256: token::TokenHash::new(token_sha256, shared),
            web: config.web.clone(),
            docs: config.docs.clone(),
            data: config.data.clone(),
            pilot,
        });
        Ok(Server { addr, state, token, token_file, listener, warnings })
    }

    /// The lines a researcher needs: one participant URL per condition, the
    /// researcher page and where the token is.
    pub fn banner(&self) -> String {
        let mut out = String::new();
        let base = format!("http://{}{}", self.addr, self.state.base_path);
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

    /// What stops this server from outside [`Server::serve`] (a signal).
    pub fn stopper(&self) -> Stopper {
        Stopper(Arc::clone(&self.state))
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
                    Ok(n) => tracing::info!("resumed {n} room(s) from their stored logs"),
                    Err(e) => tracing::error!("cannot resume the stored rooms: {e}"),
                }
                // On a shared database: leases, take-overs and the relay between instances.
                tokio::spawn(rooms::shared::run_leases(Arc::clone(&r), st.stopping.subscribe()));
                let mut stop = st.stopping.subscribe();
                tokio::select! {
                    _ = rooms::run_lobby(r) => {}
                    _ = async { stop.wait_for(|s| *s).await.is_ok() } => {}
                }
            });
        }
        if self.state.store.shared() {
            // What another instance publishes reaches this one's new sessions within 2 s.
            let st = &self.state;
            tokio::spawn(versions::run_refresh(
                Arc::clone(&st.versions),
                st.store.clone(),
                std::time::Duration::from_secs(2),
                st.stopping.subscribe(),
            ));
        }
        if let Some(every) = self.state.study.backup_every_s {
            let st = &self.state;
            tokio::spawn(backup::run(
                st.store.clone(),
                st.data.join("backups"),
                st.study.id.clone(),
                std::time::Duration::from_secs(every as u64),
                st.study.backup_keep,
                st.stopping.subscribe(),
            ));
        }
        let app = routes::app(self.state).into_make_service_with_connect_info::<SocketAddr>();
        // Without TCP_NODELAY a room round's several small WebSocket writes
        // (and an HTTP response written in parts) wait for the client's
        // delayed ACK, about 40 ms each: Nagle's algorithm, not the database,
        // was the rounds' latency floor.
        let listener = axum::serve::ListenerExt::tap_io(self.listener, |tcp| {
            if let Err(e) = tcp.set_nodelay(true) {
                tracing::warn!("cannot set TCP_NODELAY on a connection: {e}");
            }
        });
        axum::serve(listener, app).await
    }
}
