//! `cargo xtask loadtest`: the study server measured with
//! `synchronous=FULL` and the `NORMAL` baseline in one run.

use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::{adviser, root};

/// `cargo xtask loadtest [LOADTEST OPTIONS]`: start `adviser serve` on a free
/// loopback port with a fresh database, once with `synchronous=full` and once
/// with `normal`, run `adviser loadtest` against each, and print both reports.
pub fn loadtest(args: &[String]) -> Result<()> {
    let root = root();
    // The goal: 500 participants at once, 10-line batches, each
    // posting about every 200 ms (jittered), 1000 participants in all.
    let defaults: Vec<String> =
        ["--participants", "1000", "--concurrency", "500", "--batch", "10", "--interval-ms", "200"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let args = if args.is_empty() { &defaults[..] } else { args };
    let adviser = adviser(&root)?;
    let mut reports = Vec::new();
    for sync in ["full", "normal"] {
        let data = root.join(format!("target/loadtest-{sync}"));
        let _ = std::fs::remove_dir_all(&data);
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0")?;
            l.local_addr()?.port()
        };
        let mut server = Command::new(&adviser)
            .args(["serve", "--synchronous", sync, "--bind", &format!("127.0.0.1:{port}")])
            .arg("--data")
            .arg(&data)
            .current_dir(&root)
            .stdout(std::process::Stdio::null())
            .spawn()
            .context("adviser serve")?;
        let url = format!("http://127.0.0.1:{port}");
        let mut up = false;
        for _ in 0..200 {
            if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
                up = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        if !up {
            let _ = server.kill();
            bail!("adviser serve did not come up on {url}");
        }
        let out = Command::new(&adviser).args(["loadtest", "--url", &url, "--json"]).args(args).output();
        let _ = server.kill();
        let _ = server.wait();
        let out = out.context("adviser loadtest")?;
        let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if text.is_empty() {
            bail!("adviser loadtest printed nothing: {}", String::from_utf8_lossy(&out.stderr));
        }
        println!("synchronous={sync}: {text}");
        let v: serde_json::Value = serde_json::from_str(&text).context("loadtest JSON")?;
        reports.push((sync, v));
    }
    println!("\n| synchronous | lines/s | batches/s | p50 ms | p99 ms | max ms | lost | errors |");
    println!("|---|---|---|---|---|---|---|---|");
    for (sync, v) in &reports {
        let l = &v["log_latency_ms"];
        println!(
            "| {sync} | {:.0} | {:.0} | {:.1} | {:.1} | {:.1} | {} | {} |",
            v["lines_per_second"].as_f64().unwrap_or(0.0),
            v["requests_per_second"].as_f64().unwrap_or(0.0),
            l["p50"].as_f64().unwrap_or(0.0),
            l["p99"].as_f64().unwrap_or(0.0),
            l["max"].as_f64().unwrap_or(0.0),
            v["lines_lost"],
            v["errors"]
        );
    }
    if let [(_, full), (_, normal)] = reports.as_slice() {
        let r = full["lines_per_second"].as_f64().unwrap_or(0.0) / normal["lines_per_second"].as_f64().unwrap_or(1.0);
        println!("\nFULL / NORMAL throughput: {r:.2}");
    }
    Ok(())
}
