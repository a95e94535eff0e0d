//! `cargo xtask web`: the browser game in `target/web/` (the wasm through
//! wasm-bindgen and wasm-opt, the page, miniquad's `gl.js`, tables for every
//! shipped kitchen, gzipped copies), rebuilt only when an input changed.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::cmd::{root, run, walk};
use crate::wasm_opt::{optimise_studio, optimise_wasm};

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
pub fn patch_glue(js: &str, name: &str) -> Result<String> {
    let module = format!("\"./{name}_bg.js\"");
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
        module.as_str(),
    ] {
        if !out.contains(needed) {
            bail!("unexpected wasm-bindgen output (pinned 0.2.130): `{needed}` not found");
        }
    }
    if imports != entries {
        bail!("unexpected wasm-bindgen output: {imports} env imports but {entries} env entries");
    }
    out.push_str(
        &r#"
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
        adviserImports[MODULE].__wbindgen_init_externref_table();
    },
});
"#
        .replace("MODULE", &module),
    );
    Ok(out)
}

/// The game's three builds: the page's name of each, and its cargo features.
const BUILDS: [(&str, &[&str]); 3] =
    [("game", &[]), ("seat", &["--features", "seat"]), ("crowd", &["--features", "crowd"])];

/// Copy `from` to `to` unless `to` already holds the same bytes (so that an
/// unchanged build keeps its time, which `stamp` reads).
fn copy_if_changed(from: &Path, to: &Path) -> Result<()> {
    let new = std::fs::read(from).with_context(|| format!("{}", from.display()))?;
    if std::fs::read(to).ok().as_ref() != Some(&new) {
        std::fs::write(to, new).with_context(|| format!("{}", to.display()))?;
    }
    Ok(())
}

/// Builds the game (when stale) and returns its folder.
pub fn web() -> Result<PathBuf> {
    let root = root();
    run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))?;
    // The game three times: one human (what a study's participant loads),
    // a seat in a room of several (`seat`: the server runs the session), and
    // several humans on one screen besides (`crowd`, for pilots). Each comes
    // out as `game.wasm`, so each is kept as it is built.
    let built = root.join("target/wasm32-unknown-unknown/wasm-release/game.wasm");
    let kept = root.join("target/web-wasm");
    std::fs::create_dir_all(&kept)?;
    for (name, features) in BUILDS {
        run(Command::new(env!("CARGO"))
            .args([
                "build",
                "-p",
                "game",
                "--target",
                "wasm32-unknown-unknown",
                "--profile",
                "wasm-release",
                "--locked",
            ])
            .args(features)
            .current_dir(&root))?;
        copy_if_changed(&built, &kept.join(format!("{name}.wasm")))?;
    }
    run(Command::new(env!("CARGO"))
        .args(["build", "-p", "studio", "--lib", "--target", "wasm32-unknown-unknown", "--profile", "wasm-studio"])
        .arg("--locked")
        .current_dir(&root))?;
    let builds: Vec<PathBuf> = BUILDS.iter().map(|(name, _)| kept.join(format!("{name}.wasm"))).collect();
    let studio_wasm = root.join("target/wasm32-unknown-unknown/wasm-studio/studio.wasm");
    let out = root.join("target/web");
    let inputs: Vec<&Path> = builds.iter().map(PathBuf::as_path).chain([studio_wasm.as_path()]).collect();
    if fresh(&root, &inputs, &out) {
        println!("{} is up to date", out.display());
        return Ok(out);
    }
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("cannot clear {}", out.display()))?;
    }
    std::fs::create_dir_all(out.join("tables"))?;
    let gen_dir = root.join("target/web-bindgen");
    std::fs::create_dir_all(&gen_dir)?;
    for (name, _) in BUILDS {
        wasm_bindgen_cli_support::Bindgen::new()
            .input_path(kept.join(format!("{name}.wasm")))
            .web(true)?
            .out_name(name)
            .typescript(false)
            .generate(&gen_dir)
            .with_context(|| format!("wasm-bindgen ({name})"))?;
        let js = std::fs::read_to_string(gen_dir.join(format!("{name}.js")))?;
        std::fs::write(out.join(format!("{name}.js")), patch_glue(&js, name)?)?;
        optimise_wasm(&gen_dir.join(format!("{name}_bg.wasm")), &out.join(format!("{name}_bg.wasm")))?;
    }
    std::fs::copy(gl_js(&root)?, out.join("gl.js"))?;
    studio(&root, &studio_wasm, &gen_dir, &out.join("studio"))?;
    std::fs::copy(root.join("index.html"), out.join("index.html"))?;
    for page_script in ["flow.js", "outbox.js", "sound.js"] {
        std::fs::copy(root.join("web").join(page_script), out.join(page_script))?;
    }
    // Tables for every shipped kitchen scenario.
    let dir = root.join("assets/scenarios");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for path in names.iter().filter(|p| p.extension().is_some_and(|x| x == "toml")) {
        let src = std::fs::read_to_string(path)?;
        let scenario =
            layout::parse_scenario(&src).map_err(|e| anyhow::anyhow!(e.render(&path.display().to_string(), &src)))?;
        // Explicit MDPs have no kitchen to play (kitchens for two humans
        // play with `?humans=2`).
        if scenario.layout().is_none() {
            continue;
        }
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default())
            .with_context(|| format!("synthesizing {}", path.display()))?
            .tables;
        std::fs::write(out.join("tables").join(format!("{}.json", scenario.id)), tables.to_json())?;
    }
    // Precompressed copies, which the study server sends to browsers that take Brotli or gzip.
    let files = walk(&out)?;
    let total: u64 = files.iter().map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)).sum();
    let (mut gz_total, mut br_total) = (0, 0);
    for p in
        files.iter().filter(|p| p.extension().is_some_and(|x| x == "wasm" || x == "js" || x == "html" || x == "json"))
    {
        let body = std::fs::read(p)?;
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        std::io::Write::write_all(&mut enc, &body)?;
        let gz = enc.finish()?;
        gz_total += gz.len() as u64;
        let mut br = Vec::new();
        let params = brotli::enc::BrotliEncoderParams { quality: 11, lgwin: 22, ..Default::default() };
        brotli::BrotliCompress(&mut body.as_slice(), &mut br, &params)?;
        br_total += br.len() as u64;
        for (suffix, data) in [(".gz", gz), (".br", br)] {
            let mut name = p.as_os_str().to_owned();
            name.push(suffix);
            std::fs::write(PathBuf::from(name), data)?;
        }
    }
    std::fs::write(out.join(".stamp"), stamp(&root, &inputs)?)?;
    println!("built {} ({total} bytes, {gz_total} gzipped, {br_total} with Brotli)", out.display());
    Ok(out)
}

/// The studio (`target/web/studio/`): its synthesis wasm through
/// wasm-bindgen and wasm-opt, and its page. Nothing of it is loaded by the
/// participant's page.
fn studio(root: &Path, wasm: &Path, gen_dir: &Path, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)?;
    wasm_bindgen_cli_support::Bindgen::new()
        .input_path(wasm)
        .web(true)?
        .out_name("studio_wasm")
        .typescript(false)
        .generate(gen_dir)
        .context("wasm-bindgen (studio)")?;
    std::fs::copy(gen_dir.join("studio_wasm.js"), out.join("studio_wasm.js"))?;
    optimise_studio(&gen_dir.join("studio_wasm_bg.wasm"), &out.join("studio_wasm_bg.wasm"))?;
    for f in walk(&root.join("web/studio"))? {
        std::fs::copy(&f, out.join(f.file_name().context("a file name")?))?;
    }
    Ok(())
}

/// What `target/web` was built from: the wasm's size and time, the page
/// files, the scenarios and this tool (any change rebuilds).
fn stamp(root: &Path, wasms: &[&Path]) -> Result<String> {
    let mut s = String::new();
    for wasm in wasms {
        let meta = std::fs::metadata(wasm).with_context(|| format!("{}", wasm.display()))?;
        s.push_str(&format!("wasm {} {} {:?}\n", wasm.display(), meta.len(), meta.modified()?));
    }
    let opt =
        Command::new("wasm-opt").arg("--version").output().map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    s.push_str(&format!("wasm-opt {}\n", opt.unwrap_or_default().trim()));
    let mut inputs = vec![
        root.join("index.html"),
        root.join("web/flow.js"),
        root.join("web/outbox.js"),
        root.join("web/sound.js"),
        std::env::current_exe()?,
    ];
    inputs.extend(walk(&root.join("assets/scenarios"))?);
    inputs.extend(walk(&root.join("web/studio"))?);
    for p in inputs {
        let m = std::fs::metadata(&p).with_context(|| format!("{}", p.display()))?;
        s.push_str(&format!("{} {} {:?}\n", p.display(), m.len(), m.modified()?));
    }
    Ok(s)
}

fn fresh(root: &Path, wasms: &[&Path], out: &Path) -> bool {
    match (stamp(root, wasms), std::fs::read_to_string(out.join(".stamp"))) {
        (Ok(now), Ok(then)) => now == then,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The page's outbox against its fake server (`web/outbox.test.mjs`),
    /// where Node.js is installed; CI always runs it (`node --test web/`).
    #[test]
    fn outbox_node_test() {
        let root = root();
        let Ok(out) = Command::new("node").arg("--test").arg(root.join("web/outbox.test.mjs")).output() else {
            eprintln!("SKIPPED outbox_node_test: no `node` on this machine (.ci/run installs and runs it)");
            return;
        };
        assert!(
            out.status.success(),
            "node --test web/outbox.test.mjs failed:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
