//! The report of a synthesis in the page and of a formula checked alone,
//! as JSON, with the command line's tables and messages.

use serde_json::{Value, json};
use synthesis::{Diagnosis, Options, PHASES, synthesize_timed};

/// The most game nodes synthesized in the page (about 500 MB at the
/// measured 250 bytes per node; a wasm's memory ends at 4 GiB): a kitchen
/// past it gets the command line's size message.
pub const MAX_STATES: usize = 2_000_000;

/// Synthesize scenario `src` (named `file` in messages) as `adviser synth`
/// does with its defaults, but at most `max_states` game nodes; `clock`
/// gives milliseconds (for each phase's time).
///
/// The answer is JSON: `{"ok": true, "scenario", "summary", "content_hash",
/// "humans", "timings_ms": {phase: ms, "total"}, "tables": "<the tables'
/// JSON, as adviser synth --output writes it>"}`, or `{"ok": false,
/// "message", "rendered", "line", "column", "start", "end", "limit"}` where
/// `rendered` is the command line's message and `limit` says the kitchen
/// is over the size limit (not a mistake at a place).
pub fn synthesize_report(src: &str, file: &str, max_states: usize, clock: &mut dyn FnMut() -> f64) -> Value {
    let started = clock();
    let scenario = match layout::parse_scenario(src) {
        Ok(s) => s,
        Err(e) => return mistake(&e, file, src),
    };
    let opts = Options { max_states, ..Options::default() };
    let mut marks: Vec<(&'static str, f64)> = Vec::new();
    let mut last = started;
    let result = synthesize_timed(&scenario, &opts, &mut |phase| {
        let now = clock();
        marks.push((phase, now - last));
        last = now;
    });
    let out = match result {
        Ok(out) => out,
        Err(e) => {
            return match e.diagnose() {
                Diagnosis::Mistake(m) => mistake(&m, file, src),
                Diagnosis::Limit(m) => json!({
                    "ok": false,
                    "limit": true,
                    "message": m,
                    "rendered": format!("{file}: {m}"),
                }),
            };
        }
    };
    let total = clock() - started;
    let mut timings = serde_json::Map::new();
    for phase in PHASES {
        let ms: f64 = marks.iter().filter(|m| m.0 == phase).map(|m| m.1).sum();
        timings.insert(phase.to_string(), json!(ms));
    }
    timings.insert("total".to_string(), json!(total));
    let tables = &out.tables;
    json!({
        "ok": true,
        "scenario": scenario.id,
        "title": scenario.title,
        "summary": tables.summary,
        "content_hash": tables.content_hash,
        "valuation_classes": out.game.groups.len(),
        "fairness_checks": out.fairness.checks,
        "humans": tables.humans.as_ref().map(|h| h.report_json()),
        "next_move_error": tables.next_move_error,
        "timings_ms": timings,
        "tables": tables.to_json(),
    })
}

/// A mistake at a place in `src`, as JSON (see [`synthesize_report`]).
fn mistake(e: &layout::ScenarioError, file: &str, src: &str) -> Value {
    let (line, column) = e.line_column(src);
    let span = e.span.clone().unwrap_or(0..0);
    json!({
        "ok": false,
        "limit": false,
        "message": e.message,
        "rendered": e.render(file, src),
        "line": line,
        "column": column,
        "start": span.start,
        "end": span.end,
    })
}

/// Check an LTLf formula on its own (the task editor, on every key): `{"ok":
/// true, "propositions": [...], "formula": "<as printed>"}` or `{"ok":
/// false, "message", "rendered" (with a caret), "start", "end"}`.
pub fn check_formula(src: &str) -> Value {
    match ltlf::parse(src) {
        Ok(f) => json!({ "ok": true, "propositions": f.propositions(), "formula": f.to_string() }),
        Err(e) => json!({
            "ok": false,
            "message": e.kind.to_string(),
            "rendered": e.render(src),
            "start": e.span.start,
            "end": e.span.end,
        }),
    }
}

/// A kitchen from the editor (the JSON of [`crate::draft::Draft`]) as the
/// scenario file and its parts: `{"ok": true, "toml", "rows_at" (each map
/// row's byte offset in it), "formula" (the study's pattern for this
/// kitchen), "propositions", "icons": {ingredient: SVG}}`, or `{"ok":
/// false, "message"}` for JSON the editor should never send.
pub fn draft_report(json: &str) -> Value {
    let draft: crate::draft::Draft = match serde_json::from_str(json) {
        Ok(d) => d,
        Err(e) => return json!({ "ok": false, "message": format!("not a kitchen draft: {e}") }),
    };
    let (toml, rows_at) = draft.to_toml();
    let icons: serde_json::Map<String, Value> = draft
        .trays
        .iter()
        .map(|t| (t.ingredient.clone(), json!(kitchen::glyphs::ingredient_svg(&t.ingredient, 28))))
        .collect();
    json!({
        "ok": true,
        "toml": toml,
        "rows_at": rows_at,
        "formula": draft.study_formula().join(" && "),
        "propositions": draft.propositions(),
        "icons": icons,
    })
}

/// An ingredient's picture (the game's), as SVG.
pub fn ingredient_icon(name: &str) -> String {
    kitchen::glyphs::ingredient_svg(name, 28)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(path: &str) -> String {
        std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    fn clock() -> impl FnMut() -> f64 {
        let mut t = 0.0;
        move || {
            t += 0.5;
            t
        }
    }

    #[test]
    fn the_page_gets_the_command_lines_tables_byte_for_byte() {
        for name in ["burger-study", "burger-duo"] {
            let src = repo(&format!("assets/scenarios/{name}.toml"));
            let report = synthesize_report(&src, "x.toml", MAX_STATES, &mut clock());
            assert_eq!(report["ok"], true, "{report}");
            let cli = synthesis::synthesize(&layout::parse_scenario(&src).unwrap(), &Options::default()).unwrap();
            assert!(report["tables"].as_str().unwrap() == cli.tables.to_json(), "{name}: the same bytes");
            assert_eq!(report["content_hash"], cli.tables.content_hash);
            assert!(report["timings_ms"]["total"].as_f64().unwrap() > 0.0);
        }
    }

    #[test]
    fn mistakes_get_the_command_lines_place_and_caret() {
        let src = repo("assets/scenarios/burger-study.toml");
        // A broken formula: the message points into the formula, as `adviser synth` says it.
        let at = src.find("\nformula = \"\"\"").unwrap() + "\nformula = \"\"\"".len();
        let mut broken = src.clone();
        broken.insert_str(at, "(( ");
        let r = synthesize_report(&broken, "mine.toml", MAX_STATES, &mut clock());
        assert_eq!((r["ok"].as_bool(), r["limit"].as_bool()), (Some(false), Some(false)), "{r}");
        let rendered = r["rendered"].as_str().unwrap();
        assert!(rendered.starts_with(&format!("mine.toml:{}:", r["line"])), "{rendered}");
        assert!(rendered.contains("in the formula") && rendered.contains('^'), "{rendered}");
        // Not TOML at all.
        let r = synthesize_report("id = ", "mine.toml", MAX_STATES, &mut clock());
        assert_eq!(r["line"], 1, "{r}");
        // Over the size limit: the limit, not a place.
        let r = synthesize_report(&src, "mine.toml", 10, &mut clock());
        assert_eq!(r["limit"], true, "{r}");
        assert!(r["rendered"].as_str().unwrap().starts_with("mine.toml: "), "{r}");
    }

    #[test]
    fn a_formula_alone_is_checked_with_a_caret() {
        let ok = check_formula("G (a -> F b)");
        assert_eq!(ok["ok"], true);
        assert_eq!(ok["propositions"], json!(["a", "b"]));
        let bad = check_formula("G (a -> ");
        assert_eq!(bad["ok"], false);
        assert!(bad["rendered"].as_str().unwrap().contains('^'), "{bad}");
        assert_eq!(bad["start"], 8);
    }
}
