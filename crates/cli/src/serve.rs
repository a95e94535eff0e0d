//! `adviser serve` (the study server) and `adviser loadtest` (simulated
//! participants posting to it over loopback).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use kitchen::BotKind;

use crate::outcome::Outcome;

/// Durability of commits.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Synchronous {
    /// An acknowledged record survives power loss (the default).
    Full,
    /// Survives a crash of the server, not of the machine (a baseline for measurements).
    Normal,
}

/// Arguments of `adviser serve`.
#[derive(Args)]
pub struct ServeArgs {
    /// The study file (TOML).
    #[arg(long, value_name = "FILE", default_value = "assets/studies/burger-study.toml")]
    study: PathBuf,
    /// The data folder: the database `study.sqlite`, the `researcher-token`
    /// and the pilot secret [default: study-data/live, made mode 0700; an
    /// earlier version's data in study-data/ is used where it is, with a
    /// warning]
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Address to listen on (port 0: any free port).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    bind: SocketAddr,
    /// The built game (`cargo xtask web`).
    #[arg(long, value_name = "DIR", default_value = "target/web")]
    web: PathBuf,
    /// Check the study file, everything it names and its scenario's tables,
    /// print a summary and exit (0, or 2 at the first fault) without serving.
    #[arg(long)]
    check: bool,
    /// The built book (`cargo xtask docs`), served at `/docs`.
    #[arg(long, value_name = "DIR", default_value = "target/book")]
    docs: PathBuf,
    /// Where the scenario files are (default: `scenarios/` beside the study file's folder).
    #[arg(long, value_name = "DIR")]
    scenarios: Option<PathBuf>,
    /// Store the study in PostgreSQL (`postgres://USER@HOST:PORT/DATABASE`)
    /// instead of `study.sqlite` in the data folder; several instances may
    /// share one database.
    #[arg(long, env = "DATABASE_URL", hide_env_values = true, value_name = "URL")]
    database: Option<String>,
    /// Commit durability: SQLite's `synchronous`, PostgreSQL's `synchronous_commit` (normal: off).
    #[arg(long, value_enum, default_value = "full")]
    synchronous: Synchronous,
    /// Make a new researcher token (the old one stops working).
    #[arg(long)]
    new_token: bool,
    /// A reverse proxy whose `Forwarded` / `X-Forwarded-For` headers give
    /// the client's address: an address or CIDR range (`10.0.0.0/8`), as
    /// often as needed; added to the study file's `trusted_proxies`.
    #[arg(long = "trusted-proxy", value_name = "ADDR[/BITS]")]
    trusted_proxy: Vec<String>,
    /// Serve everything under this path (`/burger`: the page at
    /// `/burger/`, the API at `/burger/api/...`), as behind a proxy that
    /// passes `https://lab.example.org/burger/` on; overrides the study
    /// file's `base_path`.
    #[arg(long, value_name = "PATH")]
    base_path: Option<String>,
    /// How many instances share the study behind one load balancer: each
    /// limits new sessions per client address on its own, so each takes
    /// `sessions_per_minute / N` (rounded up) and together they allow about
    /// the study file's rate.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    instances: u32,
    /// Write the server's log (stderr) as JSON lines, one event a line,
    /// instead of readable lines. Levels come from RUST_LOG (`info` by
    /// default; `tower_http=debug` adds a line per request).
    #[arg(long)]
    log_json: bool,
}

/// The server's log on stderr, filtered by RUST_LOG (`target=level`
/// directives and a default level, as `info,server=debug`).
fn install_log(json: bool) -> Result<()> {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let spec = std::env::var("RUST_LOG").unwrap_or_default();
    let filter: tracing_subscriber::filter::Targets = if spec.trim().is_empty() {
        tracing_subscriber::filter::Targets::new().with_default(tracing_subscriber::filter::LevelFilter::INFO)
    } else {
        spec.parse().with_context(|| format!("RUST_LOG `{spec}` is not a list of `target=level` directives"))?
    };
    let registry = tracing_subscriber::registry().with(filter);
    let fmt = tracing_subscriber::fmt::layer().with_writer(std::io::stderr).with_ansi(false);
    let installed = if json { registry.with(fmt.json()).try_init() } else { registry.with(fmt).try_init() };
    installed.context("cannot install the log")
}

/// The default data folder under `root`: `study-data/live` (the server
/// makes it 0700; `study-data` itself comes from git, readable by all).
/// When only an earlier version's default holds data (`study-data/study.sqlite`
/// and no `study-data/live`), that folder, with what to do about it: a
/// study's data is never left behind by an upgrade.
pub fn default_data(root: &Path) -> (PathBuf, Option<String>) {
    let old = root.join("study-data");
    let live = old.join("live");
    if !live.exists() && old.join("study.sqlite").exists() {
        let note = format!(
            "the study's data is in {old}, the default data folder of an earlier version (readable by others \
             if git made it); it is used where it is. To move it to the new default, stop the server and run \
             `mkdir -m 700 {live} && mv {old}/study.sqlite* {old}/researcher-token {old}/pilot-secret {live}/`",
            old = old.display(),
            live = live.display()
        );
        return (old, Some(note));
    }
    (live, None)
}

/// Runs `adviser serve`.
pub fn run_serve(args: &ServeArgs) -> Result<Outcome> {
    if let Err(e) = install_log(args.log_json) {
        // A RUST_LOG that does not parse is bad input, like a bad argument.
        eprintln!("{e:#}");
        return Ok(Outcome::BadInput);
    }
    let (data, legacy) = match &args.data {
        Some(d) => (d.clone(), None),
        None => default_data(Path::new("")),
    };
    let mut config = server::Config::new(&args.study, &data);
    config.bind = args.bind;
    config.web = args.web.clone();
    config.docs = args.docs.clone();
    if let Some(s) = &args.scenarios {
        config.scenarios = s.clone();
    }
    config.sync = match args.synchronous {
        Synchronous::Full => store::Durability::Full,
        Synchronous::Normal => store::Durability::Normal,
    };
    config.new_token = args.new_token;
    config.trusted_proxies = match study::proxies::TrustedProxies::parse(args.trusted_proxy.iter().map(String::as_str))
    {
        Ok(t) => t,
        Err(e) => {
            eprintln!("--trusted-proxy {e}");
            return Ok(Outcome::BadInput);
        }
    };
    config.instances = args.instances;
    if let Some(b) = &args.base_path {
        if let Err(e) = study::check_base_path(b) {
            eprintln!("--base-path: {e}");
            return Ok(Outcome::BadInput);
        }
        config.base_path = Some(b.clone());
    }
    if let Some(url) = &args.database {
        match store::Database::parse(url) {
            Ok(db) => config.database = Some(db),
            Err(e) => {
                eprintln!("--database: {e}");
                return Ok(Outcome::BadInput);
            }
        }
    }
    if args.check {
        return match server::check_study(&config) {
            Ok(summary) => {
                print!("{summary}");
                Ok(Outcome::Ok)
            }
            Err(server::StartError::Invalid(msg)) => {
                eprintln!("{msg}");
                Ok(Outcome::BadInput)
            }
            Err(e) => Err(anyhow::Error::new(e).context("cannot check the study")),
        };
    }
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")?;
    rt.block_on(async move {
        let server = match server::Server::start(config).await {
            Ok(s) => s,
            Err(server::StartError::Invalid(msg)) => {
                eprintln!("{msg}");
                return Ok(Outcome::BadInput);
            }
            Err(server::StartError::Store(store::StoreError::Address(msg))) => {
                eprintln!("--database: {msg}");
                return Ok(Outcome::BadInput);
            }
            Err(e) => return Err(anyhow::Error::new(e).context("cannot start the study server")),
        };
        if let Some(w) = &legacy {
            eprintln!("warning: {w}");
        }
        if !args.web.join("index.html").exists() {
            eprintln!("warning: {} has no index.html (build the game with `cargo xtask web`)", args.web.display());
        }
        print!("{}", server.banner());
        use std::io::Write;
        let _ = std::io::stdout().flush();
        let stopper = server.stopper();
        tokio::select! {
            r = server.serve() => r.context("serving")?,
            _ = stop_signal() => {
                eprintln!("stopping");
                stopper.stop().await;
            }
        }
        Ok(Outcome::Ok)
    })
}

/// Ctrl-C or SIGTERM (what systemd and `kill` send).
async fn stop_signal() {
    #[cfg(unix)]
    {
        if let Ok(mut term) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

/// Arguments of `adviser loadtest`.
#[derive(Args)]
pub struct LoadtestArgs {
    /// The server (loopback only), e.g. http://127.0.0.1:8080. Given more
    /// than once (or comma-separated): instances on one database; the
    /// participants are spread over them, and one that stops answering is
    /// left for the next.
    #[arg(long, required = true, value_delimiter = ',')]
    url: Vec<String>,
    /// Participants in all.
    #[arg(long, default_value_t = 500)]
    participants: u32,
    /// Participants playing at once.
    #[arg(long, default_value_t = 500)]
    concurrency: u32,
    /// Log lines per batch.
    #[arg(long, default_value_t = 10)]
    batch: u32,
    /// Pause between one participant's batches, in milliseconds (0: none).
    #[arg(long, default_value_t = 0)]
    interval_ms: u64,
    /// Stop after this many seconds, done or not.
    #[arg(long, default_value_t = 300)]
    max_seconds: u64,
    /// How the simulated participants play.
    #[arg(long, default_value = "compliance=0.9")]
    bot: BotKind,
    /// Do not answer the questionnaire and finish.
    #[arg(long)]
    no_finish: bool,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
    /// Humans per game: 2 or more runs rooms over WebSockets against a
    /// study with `humans` of that many (one instance; `--url` once).
    #[arg(long, default_value_t = 1)]
    humans: u32,
    /// With `--humans 2`: rooms at once.
    #[arg(long, default_value_t = 250)]
    rooms: u32,
    /// With `--humans 2`: each simulated participant's think time before a move, in milliseconds.
    #[arg(long, default_value_t = 150)]
    think_ms: u64,
}

/// `adviser loadtest --humans K`: rooms.
fn run_room_loadtest(args: &LoadtestArgs) -> Result<Outcome> {
    if args.url.len() != 1 || !(2..=4).contains(&args.humans) || !(1..=5000).contains(&args.rooms) {
        eprintln!("--humans 2 to 4 takes one --url and --rooms from 1 to 5000");
        return Ok(Outcome::BadInput);
    }
    let opts = loadgen::rooms::Options {
        url: args.url[0].clone(),
        rooms: args.rooms,
        humans: args.humans,
        think_ms: args.think_ms,
        max_seconds: args.max_seconds.clamp(1, 3600),
    };
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    let report = rt.block_on(loadgen::rooms::run(opts)).context("load test")?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let l = &report.round_latency_ms;
        println!(
            "{} rooms ({} participants, {} finished) in {:.2} s: {} rounds ({:.0} rounds/s), {} lost, {} errors",
            report.rooms,
            report.participants,
            report.rooms_finished,
            report.seconds,
            report.rounds,
            report.rounds_per_second,
            report.rounds_lost,
            report.errors
        );
        println!(
            "round latency (last move sent -> round shown): p50 {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms ({} rounds)",
            l.p50, l.p90, l.p99, l.max, l.count
        );
    }
    Ok(if report.rounds_lost == 0 && !report.timed_out { Outcome::Ok } else { Outcome::BadInput })
}

/// Runs `adviser loadtest`.
pub fn run_loadtest(args: &LoadtestArgs) -> Result<Outcome> {
    if args.humans != 1 {
        return run_room_loadtest(args);
    }
    for url in &args.url {
        if let Err(e) = loadgen::http::loopback_addr(url) {
            eprintln!("{e}");
            return Ok(Outcome::BadInput);
        }
    }
    if args.participants == 0 || args.concurrency == 0 || args.batch == 0 || args.participants > 1_000_000 {
        eprintln!("--participants (1 to 1000000), --concurrency and --batch must be positive");
        return Ok(Outcome::BadInput);
    }
    let opts = loadgen::participants::Options {
        urls: args.url.clone(),
        participants: args.participants,
        concurrency: args.concurrency,
        batch: args.batch,
        interval_ms: args.interval_ms,
        max_seconds: args.max_seconds.clamp(1, 3600),
        bot: args.bot,
        finish: !args.no_finish,
    };
    // One thread: the server gets the other core, and the generator's tasks
    // never contend with each other for a lock or a cache line.
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    let report = rt.block_on(loadgen::participants::run(opts)).context("load test")?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let l = &report.log_latency_ms;
        println!(
            "{} participants ({} completed) in {:.2} s: {} lines acknowledged ({:.0} lines/s, {:.0} batches/s), {} lost, {} errors",
            report.participants,
            report.completed,
            report.seconds,
            report.lines_acknowledged,
            report.lines_per_second,
            report.requests_per_second,
            report.lines_lost,
            report.errors
        );
        println!(
            "log batch latency: p50 {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            l.p50, l.p90, l.p99, l.max
        );
    }
    Ok(if report.lines_lost == 0 && !report.timed_out { Outcome::Ok } else { Outcome::BadInput })
}

/// Arguments of `adviser migrate`.
#[derive(Args)]
pub struct MigrateArgs {
    /// The database to copy from: an SQLite file (`study-data/live/study.sqlite`) or postgres://...
    #[arg(long, value_name = "DATABASE")]
    from: String,
    /// The database to copy into (created and migrated if new).
    #[arg(long, value_name = "DATABASE")]
    to: String,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `adviser migrate`: every study, session, log line and metadata value
/// of `--from` into `--to`, then both read back and compared by counts and a
/// hash of every session's row and log. The pilot secret in the SQLite data
/// folder (`pilot-secret` beside the file) goes along, so pilot links stay valid.
pub fn run_migrate(args: &MigrateArgs) -> Result<Outcome> {
    use store::{Database, Durability, Store};
    let (from, to) = match (Database::parse(&args.from), Database::parse(&args.to)) {
        (Ok(f), Ok(t)) => (f, t),
        (Err(e), _) => {
            eprintln!("--from: {e}");
            return Ok(Outcome::BadInput);
        }
        (_, Err(e)) => {
            eprintln!("--to: {e}");
            return Ok(Outcome::BadInput);
        }
    };
    if from == to {
        eprintln!("--from and --to are the same database");
        return Ok(Outcome::BadInput);
    }
    if let Database::Sqlite(p) = &from
        && !p.exists()
    {
        eprintln!("--from: {} does not exist", p.display());
        return Ok(Outcome::BadInput);
    }
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")?;
    rt.block_on(async move {
        let src =
            Store::open(&from, Durability::Full).await.with_context(|| format!("cannot open {}", from.describe()))?;
        let dst = Store::open(&to, Durability::Full).await.with_context(|| format!("cannot open {}", to.describe()))?;
        if let (Database::Sqlite(p), true) = (&from, dst.shared())
            && let Some(dir) = p.parent()
            && let Ok(secret) = std::fs::read_to_string(dir.join("pilot-secret"))
        {
            dst.set_meta("secret.pilot", secret.trim(), false).await.context("copying the pilot secret")?;
        }
        let report = match store::copy_store(&src, &dst).await {
            Ok(r) => r,
            Err(store::StoreError::Corrupt(msg)) => {
                eprintln!("the copy does not match its source: {msg}");
                return Ok(Outcome::BadInput);
            }
            Err(e) => return Err(anyhow::Error::new(e).context("copying")),
        };
        if args.json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            println!("{} -> {}", from.describe(), to.describe());
            for (study, s) in &report.studies {
                println!(
                    "study `{study}`: {} sessions, {} log lines; {} copied, {} there already; checked: sha256 {}",
                    s.sessions, s.lines, s.copied, s.present, s.hash
                );
            }
            if report.studies.is_empty() {
                println!("no sessions to copy");
            }
            println!("metadata copied: {}", report.meta_copied.join(", "));
            for (study, n) in &report.versions_copied {
                println!("scenario version {n} of `{study}` copied");
            }
            if !report.meta_kept.is_empty() {
                println!("metadata the destination had with other values (kept): {}", report.meta_kept.join(", "));
            }
        }
        Ok(Outcome::Ok)
    })
}
