//! `cargo xtask loadtest`: the study server measured under one load in
//! several set-ups, in one run: `synchronous=FULL` against the `NORMAL`
//! baseline, or with `--postgres URL` SQLite FULL against PostgreSQL with
//! one instance and with two instances on one database.

use std::process::{Child, Command};

use anyhow::{Context, Result, bail};

use crate::cmd::{adviser, root};

/// One set-up: a name, and per instance the extra `adviser serve` arguments.
struct Setup {
    name: String,
    instances: Vec<Vec<String>>,
}

fn free_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}

fn start(adviser: &std::path::Path, data: &std::path::Path, extra: &[String]) -> Result<(Child, u16)> {
    let root = root();
    let port = free_port()?;
    let mut server = Command::new(adviser)
        .args(["serve", "--bind", &format!("127.0.0.1:{port}")])
        .args(extra)
        .arg("--data")
        .arg(data)
        .current_dir(&root)
        .stdout(std::process::Stdio::null())
        .spawn()
        .context("adviser serve")?;
    for _ in 0..200 {
        if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return Ok((server, port));
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = server.kill();
    bail!("adviser serve did not come up on 127.0.0.1:{port}")
}

/// A new database on the PostgreSQL server of `base` (with `psql`); its URL.
fn scratch_database(base: &str, name: &str) -> Result<String> {
    let status = Command::new("psql")
        .arg(base)
        .args(["-q", "-c", &format!("DROP DATABASE IF EXISTS {name}"), "-c", &format!("CREATE DATABASE {name}")])
        .status()
        .context("psql (PostgreSQL's client) makes the measurement's databases")?;
    if !status.success() {
        bail!("psql could not create database {name} on {base}");
    }
    let (head, _) = base.rsplit_once('/').context("a postgres:// URL ends in /DATABASE")?;
    Ok(format!("{head}/{name}"))
}

/// `cargo xtask loadtest [--postgres URL] [LOADTEST OPTIONS]`: start
/// `adviser serve` with a fresh database per set-up, run `adviser loadtest`
/// against it (over every instance), and print the reports and a table.
pub fn loadtest(args: &[String]) -> Result<()> {
    let root = root();
    let (postgres, args) = match args {
        [flag, url, rest @ ..] if flag == "--postgres" => (Some(url.clone()), rest),
        rest => (None, rest),
    };
    // The goal: 500 participants at once, 10-line batches, each
    // posting about every 200 ms (jittered), 1000 participants in all.
    let defaults: Vec<String> =
        ["--participants", "1000", "--concurrency", "500", "--batch", "10", "--interval-ms", "200"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let args = if args.is_empty() { &defaults[..] } else { args };
    let adviser = adviser(&root)?;
    let setups = match &postgres {
        None => vec![
            Setup {
                name: "sqlite synchronous=full".into(),
                instances: vec![vec!["--synchronous".into(), "full".into()]],
            },
            Setup {
                name: "sqlite synchronous=normal".into(),
                instances: vec![vec!["--synchronous".into(), "normal".into()]],
            },
        ],
        Some(base) => {
            let one = scratch_database(base, "adviser_load_one")?;
            let two = scratch_database(base, "adviser_load_two")?;
            let db = |url: &str| vec!["--database".to_string(), url.to_string()];
            vec![
                Setup { name: "sqlite synchronous=full".into(), instances: vec![vec![]] },
                Setup { name: "postgres, 1 instance".into(), instances: vec![db(&one)] },
                Setup { name: "postgres, 2 instances".into(), instances: vec![db(&two), db(&two)] },
            ]
        }
    };
    let mut reports = Vec::new();
    for (k, setup) in setups.iter().enumerate() {
        let mut servers = Vec::new();
        let mut urls = Vec::new();
        for (i, extra) in setup.instances.iter().enumerate() {
            let data = root.join(format!("target/loadtest-{k}-{i}"));
            let _ = std::fs::remove_dir_all(&data);
            let (child, port) = start(&adviser, &data, extra)?;
            servers.push(child);
            urls.push(format!("http://127.0.0.1:{port}"));
        }
        let out = Command::new(&adviser).args(["loadtest", "--url", &urls.join(","), "--json"]).args(args).output();
        for mut s in servers {
            let _ = s.kill();
            let _ = s.wait();
        }
        let out = out.context("adviser loadtest")?;
        let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if text.is_empty() {
            bail!("adviser loadtest printed nothing: {}", String::from_utf8_lossy(&out.stderr));
        }
        println!("{}: {text}", setup.name);
        let v: serde_json::Value = serde_json::from_str(&text).context("loadtest JSON")?;
        reports.push((setup.name.clone(), v));
    }
    println!("\n| set-up | lines/s | batches/s | p50 ms | p99 ms | max ms | lost | errors |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, v) in &reports {
        let l = &v["log_latency_ms"];
        println!(
            "| {name} | {:.0} | {:.0} | {:.1} | {:.1} | {:.1} | {} | {} |",
            v["lines_per_second"].as_f64().unwrap_or(0.0),
            v["requests_per_second"].as_f64().unwrap_or(0.0),
            l["p50"].as_f64().unwrap_or(0.0),
            l["p99"].as_f64().unwrap_or(0.0),
            l["max"].as_f64().unwrap_or(0.0),
            v["lines_lost"],
            v["errors"]
        );
    }
    let base = reports.first().and_then(|r| r.1["lines_per_second"].as_f64()).unwrap_or(1.0);
    for (name, v) in reports.iter().skip(1) {
        let r = v["lines_per_second"].as_f64().unwrap_or(0.0) / base;
        println!("{name} / {}: throughput {r:.2}", reports[0].0);
    }
    Ok(())
}
