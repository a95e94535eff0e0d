//! `cargo xtask web` builds the browser game into `target/web/`;
//! `cargo xtask serve` builds it (when missing or stale) and runs the study
//! server (`adviser serve`) on 127.0.0.1;
//! `cargo xtask loadtest` measures the server with `synchronous=FULL` and the
//! `NORMAL` baseline in one run;
//! `cargo xtask study-data` regenerates the example analysis in `study-data/example/`.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("workspace root")
}

fn run(cmd: &mut Command) -> Result<()> {
    let status = cmd.status().with_context(|| format!("cannot run {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

/// Where miniquad's `gl.js` is (it ships inside the crate source).
fn gl_js(root: &Path) -> Result<PathBuf> {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--locked"])
        .current_dir(root)
        .output()
        .context("cargo metadata")?;
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).context("cargo metadata output")?;
    let pkg = meta["packages"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == "miniquad"))
        .context("miniquad is not in the dependency graph")?;
    let manifest = PathBuf::from(pkg["manifest_path"].as_str().context("manifest path")?);
    let js = manifest.parent().context("miniquad folder")?.join("js/gl.js");
    if !js.exists() {
        bail!("{} does not exist", js.display());
    }
    Ok(js)
}

/// Make wasm-bindgen's ES-module glue share one module with miniquad's
/// loader (`gl.js`): drop its imports of `env` (miniquad provides `env`),
/// hand its own imports to the loader through a miniquad plugin, and on init
/// only point the glue at the instance and fill the externref table: the
/// glue's own init would call `__wbindgen_start`, i.e. run `main` a second
/// time after miniquad's `load()` already did.
pub fn patch_glue(js: &str) -> Result<String> {
    let mut out = String::with_capacity(js.len() + 2048);
    let (mut imports, mut entries) = (0, 0);
    for line in js.lines() {
        let t = line.trim();
        if t.starts_with("import * as import") && t.ends_with("from \"env\"") {
            imports += 1;
            continue;
        }
        if t.starts_with("\"env\": import") {
            entries += 1;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    for needed in [
        "function __wbg_get_imports()",
        "let wasmModule, wasmInstance, wasm;",
        "__wbindgen_init_externref_table",
        "\"./game_bg.js\"",
    ] {
        if !out.contains(needed) {
            bail!("unexpected wasm-bindgen output (pinned 0.2.130): `{needed}` not found");
        }
    }
    if imports != entries {
        bail!("unexpected wasm-bindgen output: {imports} env imports but {entries} env entries");
    }
    out.push_str(
        r#"
// adviser: hand the wasm-bindgen imports to miniquad's loader (gl.js).
let adviserImports = null;
miniquad_add_plugin({
    name: "wasm_bindgen",
    version: 1,
    register_plugin: function (importObject) {
        adviserImports = __wbg_get_imports();
        for (const module of Object.keys(adviserImports)) {
            importObject[module] = adviserImports[module];
            // gl.js stubs every import it does not find in `env`, with a warning each.
            for (const name of Object.keys(adviserImports[module])) {
                if (!(name in importObject.env)) importObject.env[name] = adviserImports[module][name];
            }
        }
    },
    on_init: function () {
        wasm = wasm_exports;
        cachedDataViewMemory0 = null;
        cachedUint8ArrayMemory0 = null;
        adviserImports["./game_bg.js"].__wbindgen_init_externref_table();
    },
});
"#,
    );
    Ok(out)
}

fn web() -> Result<PathBuf> {
    let root = root();
    run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))?;
    run(Command::new(env!("CARGO"))
        .args(["build", "-p", "game", "--target", "wasm32-unknown-unknown", "--profile", "wasm-release", "--locked"])
        .current_dir(&root))?;
    let wasm = root.join("target/wasm32-unknown-unknown/wasm-release/game.wasm");
    let out = root.join("target/web");
    if fresh(&root, &wasm, &out) {
        println!("{} is up to date", out.display());
        return Ok(out);
    }
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("cannot clear {}", out.display()))?;
    }
    std::fs::create_dir_all(out.join("tables"))?;
    let gen_dir = root.join("target/web-bindgen");
    std::fs::create_dir_all(&gen_dir)?;
    wasm_bindgen_cli_support::Bindgen::new()
        .input_path(&wasm)
        .web(true)?
        .out_name("game")
        .typescript(false)
        .generate(&gen_dir)
        .context("wasm-bindgen")?;
    let js = std::fs::read_to_string(gen_dir.join("game.js"))?;
    std::fs::write(out.join("game.js"), patch_glue(&js)?)?;
    optimise_wasm(&gen_dir.join("game_bg.wasm"), &out.join("game_bg.wasm"))?;
    std::fs::copy(gl_js(&root)?, out.join("gl.js"))?;
    std::fs::copy(root.join("index.html"), out.join("index.html"))?;
    std::fs::copy(root.join("web/flow.js"), out.join("flow.js"))?;
    // Tables for every shipped kitchen scenario.
    let dir = root.join("assets/scenarios");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for path in names.iter().filter(|p| p.extension().is_some_and(|x| x == "toml")) {
        let src = std::fs::read_to_string(path)?;
        let scenario =
            layout::parse_scenario(&src).map_err(|e| anyhow::anyhow!(e.render(&path.display().to_string(), &src)))?;
        if scenario.layout().is_none() {
            continue;
        }
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default())
            .with_context(|| format!("synthesizing {}", path.display()))?
            .tables;
        std::fs::write(out.join("tables").join(format!("{}.json", scenario.id)), tables.to_json())?;
    }
    // Precompressed copies, which the study server sends to browsers that take gzip.
    let files = walk(&out)?;
    let total: u64 = files.iter().map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)).sum();
    let mut gz_total = 0;
    for p in
        files.iter().filter(|p| p.extension().is_some_and(|x| x == "wasm" || x == "js" || x == "html" || x == "json"))
    {
        let body = std::fs::read(p)?;
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        std::io::Write::write_all(&mut enc, &body)?;
        let gz = enc.finish()?;
        gz_total += gz.len() as u64;
        let mut name = p.as_os_str().to_owned();
        name.push(".gz");
        std::fs::write(PathBuf::from(name), gz)?;
    }
    std::fs::write(out.join(".stamp"), stamp(&root, &wasm)?)?;
    println!("built {} ({} bytes, {} gzipped)", out.display(), total, gz_total);
    Ok(out)
}

/// Shrink the wasm with Binaryen's `wasm-opt -Oz` where it is installed
/// (Debian's `binaryen`); without it, copy it as it is.
fn optimise_wasm(from: &Path, to: &Path) -> Result<()> {
    let status = Command::new("wasm-opt")
        .args(["-Oz", "--enable-bulk-memory", "--enable-sign-ext", "--enable-mutable-globals"])
        .args(["--enable-nontrapping-float-to-int", "--enable-reference-types", "--enable-multivalue"])
        .arg(from)
        .arg("-o")
        .arg(to)
        .status();
    match status {
        Ok(s) if s.success() => {
            let original = std::fs::read(from)?;
            let mut optimised = std::fs::read(to)?;
            match fix_table_exports(&original, &mut optimised) {
                Ok(fixed) => {
                    if fixed > 0 {
                        println!("wasm-opt: {fixed} table export(s) pointed at the wrong table; fixed");
                    }
                    std::fs::write(to, &optimised)?;
                    println!("wasm-opt -Oz: {} -> {} bytes", original.len(), optimised.len());
                }
                Err(e) => {
                    println!("wasm-opt output unusable ({e}): the wasm is not size-optimised");
                    std::fs::copy(from, to)?;
                }
            }
            Ok(())
        }
        Ok(s) => anyhow::bail!("wasm-opt failed ({s})"),
        Err(_) => {
            println!("wasm-opt not found (Debian: apt-get install binaryen): the wasm is not size-optimised");
            std::fs::copy(from, to)?;
            Ok(())
        }
    }
}

/// A table export: name, table index, and the offset of the index's byte.
type TableExport = (String, u32, usize);

/// A module's table types (imported tables first) and its table exports, read from the binary.
fn wasm_tables(m: &[u8]) -> Result<(Vec<u8>, Vec<TableExport>)> {
    fn leb(m: &[u8], i: &mut usize) -> Result<u32> {
        let (mut r, mut shift) = (0u32, 0);
        loop {
            let b = *m.get(*i).context("truncated module")?;
            *i += 1;
            r |= u32::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(r);
            }
            shift += 7;
            anyhow::ensure!(shift < 35, "bad LEB128");
        }
    }
    // Table or memory limits: a flags byte, the minimum, and the maximum when flagged.
    fn limits(m: &[u8], i: &mut usize) -> Result<()> {
        let flags = *m.get(*i).context("truncated module")?;
        *i += 1;
        leb(m, i)?;
        if flags & 1 == 1 {
            leb(m, i)?;
        }
        Ok(())
    }
    anyhow::ensure!(m.starts_with(b"\0asm"), "not a wasm module");
    let (mut types, mut exports) = (Vec::new(), Vec::new());
    let mut i = 8;
    while i < m.len() {
        let id = m[i];
        i += 1;
        let size = leb(m, &mut i)? as usize;
        let end = i + size;
        let mut j = i;
        match id {
            2 => {
                for _ in 0..leb(m, &mut j)? {
                    for _ in 0..2 {
                        let n = leb(m, &mut j)? as usize;
                        j += n;
                    }
                    let kind = m[j];
                    j += 1;
                    match kind {
                        0 => drop(leb(m, &mut j)?),
                        1 => {
                            types.push(m[j]);
                            j += 1;
                            limits(m, &mut j)?;
                        }
                        2 => limits(m, &mut j)?,
                        3 => j += 2,
                        _ => anyhow::bail!("unknown import kind {kind}"),
                    }
                }
            }
            4 => {
                for _ in 0..leb(m, &mut j)? {
                    types.push(m[j]);
                    j += 1;
                    limits(m, &mut j)?;
                }
            }
            7 => {
                for _ in 0..leb(m, &mut j)? {
                    let n = leb(m, &mut j)? as usize;
                    let name = String::from_utf8_lossy(&m[j..j + n]).into_owned();
                    j += n;
                    let kind = m[j];
                    j += 1;
                    let at = j;
                    let index = leb(m, &mut j)?;
                    if kind == 1 {
                        anyhow::ensure!(j == at + 1, "a table index of more than one byte");
                        exports.push((name, index, at));
                    }
                }
            }
            _ => {}
        }
        i = end;
    }
    Ok((types, exports))
}

/// Debian's wasm-opt 108 writes the export of wasm-bindgen's externref table
/// with the index of the function table. Point every table export of
/// `optimised` back at a table of the type it had in `original`; returns
/// how many were fixed.
fn fix_table_exports(original: &[u8], optimised: &mut [u8]) -> Result<usize> {
    let (types0, exports0) = wasm_tables(original)?;
    let (types1, exports1) = wasm_tables(optimised)?;
    let mut fixed = 0;
    for (name, index, at) in exports1 {
        let want = exports0
            .iter()
            .find(|e| e.0 == name)
            .and_then(|e| types0.get(e.1 as usize))
            .copied()
            .with_context(|| format!("table export {name} is not in the original"))?;
        if types1.get(index as usize) == Some(&want) {
            continue;
        }
        let candidates: Vec<usize> = (0..types1.len()).filter(|&t| types1[t] == want).collect();
        anyhow::ensure!(candidates.len() == 1 && candidates[0] < 128, "cannot tell which table {name} is");
        optimised[at] = candidates[0] as u8;
        fixed += 1;
    }
    Ok(fixed)
}

/// What `target/web` was built from: the wasm's size and time, the page
/// files, the scenarios and this tool (any change rebuilds).
fn stamp(root: &Path, wasm: &Path) -> Result<String> {
    let mut s = String::new();
    let meta = std::fs::metadata(wasm).with_context(|| format!("{}", wasm.display()))?;
    s.push_str(&format!("wasm {} {:?}\n", meta.len(), meta.modified()?));
    let opt =
        Command::new("wasm-opt").arg("--version").output().map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    s.push_str(&format!("wasm-opt {}\n", opt.unwrap_or_default().trim()));
    let mut inputs = vec![root.join("index.html"), root.join("web/flow.js"), std::env::current_exe()?];
    inputs.extend(walk(&root.join("assets/scenarios"))?);
    for p in inputs {
        let m = std::fs::metadata(&p).with_context(|| format!("{}", p.display()))?;
        s.push_str(&format!("{} {} {:?}\n", p.display(), m.len(), m.modified()?));
    }
    Ok(s)
}

fn fresh(root: &Path, wasm: &Path, out: &Path) -> bool {
    match (stamp(root, wasm), std::fs::read_to_string(out.join(".stamp"))) {
        (Ok(now), Ok(then)) => now == then,
        _ => false,
    }
}

fn adviser(root: &Path) -> Result<PathBuf> {
    run(Command::new(env!("CARGO")).args(["build", "--release", "-p", "adviser-cli", "--locked"]).current_dir(root))?;
    Ok(root.join("target/release/adviser"))
}

/// `cargo xtask serve [PORT] [ADVISER SERVE OPTIONS]`: the game, then the study server.
fn serve(args: &[String]) -> Result<()> {
    let root = root();
    let web = web()?;
    let adviser = adviser(&root)?;
    let mut cmd = Command::new(adviser);
    cmd.arg("serve").arg("--web").arg(&web).current_dir(&root);
    let mut rest = args;
    if let Some(port) = args.first().and_then(|p| p.parse::<u16>().ok()) {
        cmd.arg("--bind").arg(format!("127.0.0.1:{port}"));
        rest = &args[1..];
    }
    cmd.args(rest);
    // Run it in the foreground; its exit status is ours.
    let status = cmd.status().context("adviser serve")?;
    if !status.success() {
        bail!("adviser serve exited with {status}");
    }
    Ok(())
}

/// `cargo xtask loadtest [LOADTEST OPTIONS]`: start `adviser serve` on a free
/// loopback port with a fresh database, once with `synchronous=full` and once
/// with `normal`, run `adviser loadtest` against each, and print both reports.
fn loadtest(args: &[String]) -> Result<()> {
    let root = root();
    // The issue's goal: 500 participants at once, 10-line batches, each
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

fn walk(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() { out.extend(walk(&p)?) } else { out.push(p) }
    }
    out.sort();
    Ok(out)
}

/// `cargo xtask study-data`: the example analysis of a simulated study in
/// `study-data/example/` (36 simulated participants per condition, all four).
fn study_data() -> Result<()> {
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

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("web") => web().map(|_| ()),
        Some("study-data") => study_data(),
        Some("serve") => serve(&args[1..]),
        Some("loadtest") => loadtest(&args[1..]),
        _ => {
            eprintln!(
                "usage: cargo xtask web | cargo xtask serve [PORT] [adviser serve options] | \
                 cargo xtask loadtest [adviser loadtest options] | cargo xtask study-data"
            );
            std::process::exit(2);
        }
    }
}
