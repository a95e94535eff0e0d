//! Writes the generated formula families (see `ltlf::families`) as formula
//! files, one formula per file in the ltlf2dfa syntax, for comparing other
//! tools on the same inputs:
//! `cargo run --release -p ltlf --example families -- OUT_DIR`.

use std::path::PathBuf;

fn main() -> std::io::Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "families".into()));
    std::fs::create_dir_all(&dir)?;
    let mut files: Vec<(String, ltlf::Formula)> = Vec::new();
    for n in 2..=12 {
        files.push((format!("arbiter-{n:02}.ltlf"), ltlf::families::arbiter(n, false)));
        files.push((format!("arbiter-assume-{n:02}.ltlf"), ltlf::families::arbiter(n, true)));
    }
    for n in 4..=20 {
        files.push((format!("f-family-{n:02}.ltlf"), ltlf::families::f_family(n)));
    }
    for n in 2..=16 {
        files.push((format!("study-shape-{n:02}.ltlf"), ltlf::families::study_shape(n)));
    }
    for (name, f) in &files {
        std::fs::write(dir.join(name), format!("{f}\n"))?;
    }
    println!("wrote {} formulas to {}", files.len(), dir.display());
    Ok(())
}
