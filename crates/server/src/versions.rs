//! The versions of the study's scenario the server plays. The study file's
//! scenario is recorded as a version when the server starts; the studio's
//! "publish" adds one, checked by the same code (`start::build_served`).
//! New sessions get the current version (the newest `current_ms`); a
//! session keeps the version it began with, found by its `tables_hash` and
//! rebuilt from the stored text when this process has not built it yet (a
//! session begun before a restart, or on another instance).
//!
//! **Invariant:** a version's tables are rebuilt from its stored text and
//! must have its stored hash; one that does not is never played (the
//! session is then not playable, as when tables changed before schema 9).

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, RwLock};

use kitchen::Kitchen;
use store::{ScenarioVersion, Store, VersionOrigin};
use study::Study;

use crate::error::{AppError, ErrorCode};
use crate::start::{Served, StartError, build_served};

/// One version: its stored row and its tables as the server plays and serves them.
pub struct Version {
    /// As stored (number, text, times).
    pub row: ScenarioVersion,
    /// The tables, indexed, and their served copies.
    pub served: Served,
}

impl Version {
    /// The kitchen (tables indexed for stepping).
    pub fn kitchen(&self) -> &Arc<Kitchen> {
        &self.served.kitchen
    }

    /// The tables' content hash (`fnv1a64:…`).
    pub fn hash(&self) -> &str {
        &self.row.tables_hash
    }

    /// The name its tables are served under: `/tables/<file_key>.json`.
    pub fn file_key(&self) -> &str {
        file_key(&self.row.tables_hash)
    }
}

/// The part of a tables hash that names its file (the digits after the
/// algorithm's name): safe in a URL path.
pub fn file_key(hash: &str) -> &str {
    hash.rsplit(':').next().unwrap_or(hash)
}

/// What a version is checked against: the study, as its file says.
struct Rules {
    study: Study,
    study_file: PathBuf,
    study_src: String,
}

struct Inner {
    current: Arc<Version>,
    from_file: Arc<Version>,
    built: HashMap<String, Arc<Version>>,
}

/// The study's versions held by this instance.
pub struct Versions {
    rules: Arc<Rules>,
    inner: RwLock<Inner>,
}

/// What a publish did.
pub struct Published {
    /// The version as stored.
    pub row: ScenarioVersion,
    /// The study had no version with these tables before.
    pub new: bool,
}

fn invalid(e: StartError) -> AppError {
    AppError::new(ErrorCode::ScenarioInvalid, e.to_string())
}

impl Versions {
    /// Record the study file's scenario (a new version if its tables are new
    /// to the study: an edited scenario file is current from this start on)
    /// and take up the current version. The versions, and warnings for the start message.
    pub(crate) async fn start(
        store: &Store,
        study: &Study,
        study_file: PathBuf,
        study_src: String,
        file: (Served, String),
    ) -> Result<(Versions, Vec<String>), StartError> {
        let (served, toml) = file;
        let now = study::ids::now_ms();
        let row = store
            .record_version(
                ScenarioVersion {
                    study: study.id.clone(),
                    tables_hash: served.kitchen.tables().content_hash.clone(),
                    number: 0,
                    scenario: served.kitchen.tables().scenario.id.clone(),
                    scenario_toml: toml,
                    origin: VersionOrigin::StudyFile,
                    recorded_ms: now,
                    current_ms: now,
                },
                false,
            )
            .await?;
        let from_file = Arc::new(Version { row, served });
        let rules = Arc::new(Rules { study: study.clone(), study_file, study_src });
        let mut built = HashMap::new();
        built.insert(from_file.hash().to_string(), Arc::clone(&from_file));
        let versions = Versions {
            rules,
            inner: RwLock::new(Inner { current: Arc::clone(&from_file), from_file: Arc::clone(&from_file), built }),
        };
        let mut warnings = Vec::new();
        if let Some(newest) = newest(store.scenario_versions(&study.id).await?)
            && newest.tables_hash != from_file.hash()
        {
            match versions.build(newest.clone()).await {
                Ok(v) => versions.set_current(v),
                Err(e) => warnings.push(format!(
                    "the study's current scenario version {} (published {}) cannot be played by this study \
                     file, so new sessions get the study file's scenario (version {}): {e}",
                    newest.number,
                    study::rows::iso8601(newest.current_ms),
                    from_file.row.number
                )),
            }
        }
        Ok((versions, warnings))
    }

    /// The version new sessions get.
    pub fn current(&self) -> Arc<Version> {
        Arc::clone(&self.inner.read().expect("versions").current)
    }

    /// The study file's scenario as this process started with it.
    pub fn from_file(&self) -> Arc<Version> {
        Arc::clone(&self.inner.read().expect("versions").from_file)
    }

    /// A version this instance has built, by tables hash.
    pub fn built(&self, hash: &str) -> Option<Arc<Version>> {
        self.inner.read().expect("versions").built.get(hash).cloned()
    }

    /// A version this instance has built, by the name its tables are served under.
    pub fn built_by_key(&self, key: &str) -> Option<Arc<Version>> {
        self.inner.read().expect("versions").built.values().find(|v| v.file_key() == key).cloned()
    }

    /// The version with tables `hash`: built here, or rebuilt from its
    /// stored text. `None`: the study has no such version (tables of a
    /// session stored before versions were kept).
    pub async fn find(&self, store: &Store, hash: &str) -> Result<Option<Arc<Version>>, AppError> {
        if let Some(v) = self.built(hash) {
            return Ok(Some(v));
        }
        let rows = store.scenario_versions(&self.rules.study.id).await?;
        match rows.into_iter().find(|r| r.tables_hash == hash) {
            Some(row) => Ok(self.built_or_rebuilt(row).await),
            None => Ok(None),
        }
    }

    /// Every stored version of the study this instance can play (rebuilding
    /// those it has not built), by number.
    pub async fn all(&self, store: &Store) -> Result<Vec<Arc<Version>>, AppError> {
        let mut out = Vec::new();
        for row in store.scenario_versions(&self.rules.study.id).await? {
            out.extend(self.built_or_rebuilt(row).await);
        }
        Ok(out)
    }

    /// The stored version `row`: built here, or rebuilt from its text
    /// (`None`, logged, if it cannot be).
    async fn built_or_rebuilt(&self, row: ScenarioVersion) -> Option<Arc<Version>> {
        if let Some(v) = self.built(&row.tables_hash) {
            return Some(v);
        }
        let hash = row.tables_hash.clone();
        self.build(row)
            .await
            .map_err(|e| tracing::error!("scenario version with tables {hash} cannot be rebuilt: {e}"))
            .ok()
    }

    /// The version whose tables are served as `/tables/<key>.json` (built
    /// here, or rebuilt from its stored text).
    pub async fn find_by_key(&self, store: &Store, key: &str) -> Result<Option<Arc<Version>>, AppError> {
        if let Some(v) = self.built_by_key(key) {
            return Ok(Some(v));
        }
        let rows = store.scenario_versions(&self.rules.study.id).await?;
        match rows.into_iter().find(|r| file_key(&r.tables_hash) == key) {
            Some(row) => Ok(self.built_or_rebuilt(row).await),
            None => Ok(None),
        }
    }

    /// Take up the newest version another instance published (a shared database).
    pub async fn refresh(&self, store: &Store) -> Result<(), AppError> {
        let Some(newest) = newest(store.scenario_versions(&self.rules.study.id).await?) else { return Ok(()) };
        let current = self.current();
        if newest.tables_hash == current.hash() && newest.current_ms == current.row.current_ms {
            return Ok(());
        }
        let v = match self.built(&newest.tables_hash) {
            Some(v) => v,
            None => self.build(newest.clone()).await.map_err(invalid)?,
        };
        // Its row as stored now (it may have become current again).
        let v = if v.row == newest { v } else { self.replace_row(&v, newest) };
        self.set_current(v);
        Ok(())
    }

    /// Check a scenario's text as the study file's would be checked, store
    /// it as a version (or make the known version with those tables current
    /// again) and give it to new sessions from now on. A refusal changes
    /// nothing.
    pub async fn publish(&self, store: &Store, toml: String, label: &str) -> Result<Published, AppError> {
        let served =
            self.synthesize(toml.clone(), label.to_string()).await.map_err(AppError::internal)?.map_err(invalid)?;
        let now = study::ids::now_ms();
        let hash = served.kitchen.tables().content_hash.clone();
        let before = store.scenario_versions(&self.rules.study.id).await?;
        let new = !before.iter().any(|r| r.tables_hash == hash);
        let row = store
            .record_version(
                ScenarioVersion {
                    study: self.rules.study.id.clone(),
                    tables_hash: hash.clone(),
                    number: 0,
                    scenario: served.kitchen.tables().scenario.id.clone(),
                    scenario_toml: toml,
                    origin: VersionOrigin::Studio,
                    recorded_ms: now,
                    current_ms: now,
                },
                true,
            )
            .await?;
        let v = match self.built(&hash) {
            Some(old) => self.replace_row(&old, row.clone()),
            None => {
                let v = Arc::new(Version { row: row.clone(), served });
                self.inner.write().expect("versions").built.insert(hash, Arc::clone(&v));
                v
            }
        };
        self.set_current(v);
        Ok(Published { row, new })
    }

    /// A scenario's text checked against the study and synthesized, on a
    /// blocking thread (synthesis takes milliseconds to seconds).
    async fn synthesize(
        &self,
        text: String,
        label: String,
    ) -> Result<Result<Served, StartError>, tokio::task::JoinError> {
        let r = Arc::clone(&self.rules);
        tokio::task::spawn_blocking(move || build_served(&text, &label, &r.study_file, &r.study_src, &r.study)).await
    }

    /// Build a stored version's tables and keep it; its tables must have its
    /// stored hash.
    async fn build(&self, row: ScenarioVersion) -> Result<Arc<Version>, StartError> {
        let label = format!("scenario version {} of study `{}`", row.number, row.study);
        let served = self
            .synthesize(row.scenario_toml.clone(), label)
            .await
            .map_err(|e| StartError::Invalid(e.to_string()))??;
        let got = &served.kitchen.tables().content_hash;
        if *got != row.tables_hash {
            return Err(StartError::Invalid(format!(
                "scenario version {} was stored with tables {} but its text gives {got}",
                row.number, row.tables_hash
            )));
        }
        let v = Arc::new(Version { row, served });
        let mut inner = self.inner.write().expect("versions");
        Ok(Arc::clone(inner.built.entry(v.hash().to_string()).or_insert(v)))
    }

    /// The built version `v` with its row as stored now (the tables are shared).
    fn replace_row(&self, v: &Arc<Version>, row: ScenarioVersion) -> Arc<Version> {
        let v = Arc::new(Version { row, served: v.served.clone() });
        self.inner.write().expect("versions").built.insert(v.hash().to_string(), Arc::clone(&v));
        v
    }

    fn set_current(&self, v: Arc<Version>) {
        let mut inner = self.inner.write().expect("versions");
        if inner.current.hash() != v.hash() {
            tracing::info!("new sessions get scenario version {} (tables {})", v.row.number, v.hash());
        }
        inner.current = v;
    }
}

/// The version new sessions get: the newest `current_ms`, then the highest number.
pub fn newest(rows: Vec<ScenarioVersion>) -> Option<ScenarioVersion> {
    rows.into_iter().max_by_key(|r| (r.current_ms, r.number))
}

/// On a shared database: take up what other instances publish, every
/// `every`, until the server stops.
pub async fn run_refresh(
    versions: Arc<Versions>,
    store: Store,
    every: std::time::Duration,
    mut stopping: tokio::sync::watch::Receiver<bool>,
) {
    loop {
        tokio::select! {
            _ = tokio::time::sleep(every) => {}
            _ = stopping.wait_for(|s| *s) => return,
        }
        if let Err(e) = versions.refresh(&store).await {
            tracing::warn!("cannot take up the study's newest scenario version: {e:?}");
        }
    }
}
