//! `cargo xtask study-data`: the example analysis in `study-data/example/`.

use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::cmd::{adviser, root, run};

/// `cargo xtask study-data`: the example analysis of a simulated study in
/// `study-data/example/` (36 simulated participants per condition, all four).
pub fn study_data() -> Result<()> {
    let root = root();
    let out = root.join("study-data/example");
    std::fs::create_dir_all(out.join("plots"))?;
    let adviser = adviser(&root)?;
    let scenario = root.join("assets/scenarios/burger-study.toml");
    let tmp = root.join("target/study-data");
    std::fs::create_dir_all(&tmp)?;
    let mut rows = String::new();
    for (i, (condition, bot)) in [
        ("least-limiting", "compliance=0.9"),
        ("next-move", "compliance=0.9"),
        ("no-advice", "ignorer"),
        ("text", "compliance=0.9"),
    ]
    .iter()
    .enumerate()
    {
        let csv = tmp.join(format!("{condition}.csv"));
        run(Command::new(&adviser)
            .arg("simulate")
            .arg("--scenario")
            .arg(&scenario)
            .args([
                "--condition",
                condition,
                "--bot",
                bot,
                "--participants",
                "36",
                "--seed",
                &(1000 + i).to_string(),
                "--json",
            ])
            .arg("--csv")
            .arg(&csv)
            .stdout(std::process::Stdio::null()))?;
        let text = std::fs::read_to_string(&csv)?;
        let mut lines = text.lines();
        let header = lines.next().context("empty CSV")?;
        if rows.is_empty() {
            rows.push_str(header);
            rows.push('\n');
        }
        for l in lines {
            rows.push_str(l);
            rows.push('\n');
        }
    }
    let sessions = out.join("sessions.csv");
    std::fs::write(&sessions, rows)?;
    let json = Command::new(&adviser)
        .arg("analyze")
        .arg(&sessions)
        .arg("--json")
        .arg("--out")
        .arg(out.join("report.md"))
        .arg("--plots")
        .arg(out.join("plots"))
        .output()
        .context("adviser analyze")?;
    if !json.status.success() {
        bail!("adviser analyze failed: {}", String::from_utf8_lossy(&json.stderr));
    }
    std::fs::write(out.join("analysis.json"), &json.stdout)?;
    println!("wrote {}", out.display());
    Ok(())
}
