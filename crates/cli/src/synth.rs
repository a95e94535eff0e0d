//! `adviser synth`: scenario file -> advice tables (JSON) and a summary.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use layout::{Scenario, parse_scenario};
use serde::Serialize;
use synthesis::{Diagnosis, Options, PHASES, SynthError, Synthesis, synthesize_timed};

use crate::outcome::Outcome;

/// Arguments of `adviser synth`.
#[derive(Args)]
pub struct SynthArgs {
    /// The scenario file (TOML), e.g. assets/scenarios/burger-study.toml.
    #[arg(required_unless_present_any = ["generated", "family"], conflicts_with_all = ["generated", "family"])]
    scenario: Option<PathBuf>,
    /// Instead of a file, a member of the kitchen family: kitchen:N (N = 3..=24
    /// ingredients in a row, the help tray in the middle) or kitchen:N:K (and K humans side by side).
    #[arg(long, value_name = "NAME", conflicts_with = "generated")]
    family: Option<String>,
    /// Instead of a file, the earlier generated kitchen with N ingredients (3..=20), help at tray 4.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(3..=20))]
    generated: Option<u8>,
    /// Stop with an error once the synthesis game has more than N nodes
    /// (player-1, player-2, valuation classes) [default: sized for this machine's available memory].
    #[arg(long, value_name = "N")]
    max_states: Option<usize>,
    /// Write the tables (one JSON document) to FILE.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Print a JSON summary on stdout (counts and per-phase timings).
    #[arg(long)]
    json: bool,
    /// Search for a proven minimum-cardinality fairness assumption.
    #[arg(long)]
    exact_fairness: bool,
    /// Budget of sufficiency checks for --exact-fairness.
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    fairness_budget: u64,
    /// Do not compute the NextMove plan.
    #[arg(long)]
    no_next_move: bool,
    /// Budget of joint states (robot, automaton, human pose and inventory,
    /// round progress) for the exact NextMove policy; past it the tables
    /// carry the bounded planner's plan instead (0: the bounded planner only).
    #[arg(long, value_name = "N", default_value_t = synthesis::Options::default().plan_max_states)]
    plan_max_states: usize,
    /// With several humans: where each state's per-human split starts: at a
    /// fairness duty (so the human asked to help may), or always at the
    /// smallest allowed valuation ("everyone waits" when allowed).
    #[arg(long, value_name = "RULE", value_enum, default_value_t = SplitSeed::Duty)]
    split_seed: SplitSeed,
}

/// `--split-seed` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SplitSeed {
    /// At the first fairness duty with an allowed valuation.
    Duty,
    /// At the smallest allowed valuation.
    Smallest,
}

#[derive(Serialize)]
struct Report<'a> {
    scenario: &'a str,
    #[serde(flatten)]
    summary: &'a synthesis::Summary,
    content_hash: &'a str,
    /// Grouped player-2 edges: the classes of human valuations by the successors they cause.
    valuation_classes: usize,
    /// Cubes the symbolic construction intersected into those classes.
    valuation_cubes: u64,
    /// Game solves the fairness search spent.
    fairness_checks: u64,
    /// With several humans: per human, and per order of the split.
    #[serde(skip_serializing_if = "Option::is_none")]
    humans: Option<serde_json::Value>,
    timings_ms: serde_json::Map<String, serde_json::Value>,
}

/// Bytes of memory per game node over all phases, measured on the kitchen
/// family (`kitchen:10` to `kitchen:14`, peak resident memory over nodes).
const BYTES_PER_NODE: u64 = 250;

/// The default game limit: half the available memory at [`BYTES_PER_NODE`]
/// (Linux `MemAvailable`; elsewhere, the library's default).
fn default_max_states() -> usize {
    let avail_kb = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
    });
    match avail_kb {
        Some(kb) => (kb * 1024 / 2 / BYTES_PER_NODE) as usize,
        None => synthesis::DEFAULT_MAX_STATES,
    }
}

/// Runs `adviser synth`.
pub fn run(args: &SynthArgs) -> Result<Outcome> {
    let Some((file, src)) = source(args)? else { return Ok(Outcome::BadInput) };
    let started = Instant::now();
    let scenario = match parse_scenario(&src) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{}", e.render(&file, &src));
            return Ok(Outcome::BadInput);
        }
    };
    let opts = Options {
        fairness: synthesis::FairnessOptions { exact: args.exact_fairness, exact_budget: args.fairness_budget },
        skip_next_move: args.no_next_move,
        plan_max_states: args.plan_max_states,
        max_states: args.max_states.unwrap_or_else(default_max_states),
        split_seed: match args.split_seed {
            SplitSeed::Duty => synthesis::split::Seed::Duty,
            SplitSeed::Smallest => synthesis::split::Seed::Smallest,
        },
    };
    let mut marks: Vec<(&'static str, f64)> = Vec::new();
    let mut last = started;
    let result = synthesize_timed(&scenario, &opts, &mut |phase| {
        let now = Instant::now();
        marks.push((phase, (now - last).as_secs_f64() * 1e3));
        last = now;
    });
    let out = match result {
        Ok(out) => out,
        Err(e) => return failed(e, &file, &src),
    };
    let total = started.elapsed().as_secs_f64() * 1e3;
    let tables = &out.tables;
    if let Some(path) = &args.output {
        std::fs::write(path, tables.to_json()).with_context(|| format!("cannot write tables to {}", path.display()))?;
    }
    if args.json {
        print_json(&scenario, &out, &marks, total)?;
    } else {
        print_text(&scenario, &out, total);
    }
    Ok(Outcome::Ok)
}

/// The scenario's file name (for messages) and text, from the file, a
/// generated kitchen or a family; `None` after saying why it cannot be had.
fn source(args: &SynthArgs) -> Result<Option<(String, String)>> {
    Ok(Some(match (&args.scenario, args.generated, &args.family) {
        (Some(path), _, _) => {
            let file = path.display().to_string();
            let src = std::fs::read_to_string(path).with_context(|| format!("cannot read scenario {file}"))?;
            (file, src)
        }
        (None, Some(n), _) => (format!("<generated-{n}>"), layout::generated_kitchen(n as usize)),
        (None, None, Some(name)) => match layout::KitchenFamily::parse(name) {
            Ok(f) => (format!("<{f}>"), f.scenario()),
            Err(e) => {
                eprintln!("adviser synth: --family {name}: {e}");
                return Ok(None);
            }
        },
        (None, None, None) => unreachable!("clap requires a scenario, --generated or --family"),
    }))
}

/// What a synthesis that failed with `e` on `file` (text `src`) ends with:
/// a size limit is an error (exit 1), a mistake in the file bad input with
/// its place.
fn failed(e: SynthError, file: &str, src: &str) -> Result<Outcome> {
    match e.diagnose() {
        // A size limit, not a mistake in the file: exit 1 like the game's.
        Diagnosis::Limit(m) => Err(anyhow::anyhow!("{file}: {m}")),
        Diagnosis::Mistake(err) => {
            eprintln!("{}", err.render(file, src));
            Ok(Outcome::BadInput)
        }
    }
}

/// The report as JSON on stdout (`--json`), with each phase's time.
fn print_json(scenario: &Scenario, out: &Synthesis, marks: &[(&'static str, f64)], total: f64) -> Result<()> {
    let tables = &out.tables;
    let s = &tables.summary;
    let mut timings = serde_json::Map::new();
    for phase in PHASES {
        let ms: f64 = marks.iter().filter(|m| m.0 == phase).map(|m| m.1).sum();
        timings.insert(phase.to_string(), serde_json::json!(ms));
    }
    timings.insert("total".to_string(), serde_json::json!(total));
    let report = Report {
        scenario: &scenario.id,
        summary: s,
        content_hash: &tables.content_hash,
        valuation_classes: out.game.groups.len(),
        valuation_cubes: out.game.class_cubes,
        fairness_checks: out.fairness.checks,
        humans: tables.humans.as_ref().map(|h| h.report_json()),
        timings_ms: timings,
    };
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// The report as text on stdout.
fn print_text(scenario: &Scenario, out: &Synthesis, total: f64) {
    let tables = &out.tables;
    let s = &tables.summary;
    println!("scenario {} ({})", scenario.id, scenario.title);
    println!("  DFA states            {}", s.dfa_states);
    println!("  robot                 {} states, {} actions", s.robot_states, s.robot_actions);
    println!(
        "  game (Def. 9)         {} player-1, {} player-2, {} random states",
        s.states.player1, s.states.player2, s.states.random
    );
    println!(
        "  after safety          {} player-1, {} player-2, {} random states",
        s.states_after_safety.player1, s.states_after_safety.player2, s.states_after_safety.random
    );
    if s.robot_wins_alone {
        println!("  the robot wins alone: no assumption on the human is needed");
    } else {
        println!("  safety assumption     {} edges at {} player-2 states", s.safety_edges, s.safety_states);
        let proven = match s.fairness_proven_minimum {
            Some(true) => " (proven minimum)",
            Some(false) => " (minimum not proven within the budget)",
            None => " (locally minimal)",
        };
        println!("  fairness assumption   {} edges{proven}", s.fairness_edges);
    }
    match (&tables.next_move, &tables.next_move_error) {
        (Some(plan), _) => match &plan.bounded {
            Some(b) => println!(
                "  NextMove plan         bounded ({}), decided as the session steps; exact: {}",
                b.rule, b.exact_error
            ),
            None => println!(
                "  NextMove plan         exact: {}-step cycle after {} steps",
                plan.cycle.len(),
                plan.prefix.len()
            ),
        },
        (None, Some(e)) => println!("  NextMove plan         none: {e}"),
        (None, None) => {}
    }
    if let Some(h) = &tables.humans {
        for r in &h.report {
            println!(
                "  {:<21} {} propositions; advised at {} states ({} exact, {} restricted), duties at {}",
                format!("human {}", r.human),
                r.propositions.len(),
                r.advised_states,
                r.exact_states,
                r.restricted_states,
                r.duty_states
            );
        }
        for c in &h.costs {
            let order: Vec<String> = c.order.iter().map(|&i| synthesis::HumanId(i).to_string()).collect();
            println!(
                "  split {:<15} {} restricted states, {} joint valuations lost, {} edges removed",
                format!("{} first", order[0]),
                c.restricted_states,
                c.lost_valuations,
                c.removed_edges
            );
        }
        for r in &h.refused {
            println!("  split refused         {}", r.reason);
        }
        println!(
            "  mixed priorities      {}",
            if h.mixed_sound { "sound (any order may be chosen at any step)" } else { "not sound" }
        );
    }
    println!("  tables                {} ({} bytes)", tables.content_hash, tables.to_json().len());
    println!("  time                  {total:.2} ms");
}
