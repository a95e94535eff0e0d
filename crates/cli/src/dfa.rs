//! `adviser dfa`: LTLf formula -> minimal DFA summary, DOT and JSON export.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use ltlf::{Dfa, DfaBuilder};
use serde::Serialize;

use crate::outcome::Outcome;

/// Arguments of `adviser dfa`.
#[derive(Args)]
pub struct DfaArgs {
    /// The formula, e.g. "F a && G !(a && b)" (or use --file).
    #[arg(required_unless_present = "file", conflicts_with = "file")]
    formula: Option<String>,
    /// Read the formula from a file (it may span several lines).
    #[arg(long, value_name = "FILE")]
    file: Option<PathBuf>,
    /// Print one JSON object: {"states", "accepting", "propositions", ...}.
    #[arg(long)]
    json: bool,
    /// Write the automaton as Graphviz DOT to FILE.
    #[arg(long, value_name = "FILE")]
    dot: Option<PathBuf>,
    /// Write the whole automaton (states, edges with guards) as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    export: Option<PathBuf>,
    /// Proposition order of the decision diagrams, comma-separated (default:
    /// a heuristic that keeps interacting propositions adjacent).
    #[arg(long, value_name = "P1,P2,...", value_delimiter = ',')]
    order: Option<Vec<String>>,
    /// Give up beyond this many decision-diagram nodes.
    #[arg(long, value_name = "N", default_value_t = 1 << 26)]
    max_nodes: usize,
    /// Print construction counters and the build time on stderr.
    #[arg(long)]
    stats: bool,
}

#[derive(Serialize)]
struct Summary<'a> {
    states: usize,
    accepting: Vec<u32>,
    propositions: &'a [String],
    initial: u32,
    diagram_nodes: usize,
}

/// Runs `adviser dfa`.
pub fn run(args: &DfaArgs) -> Result<Outcome> {
    let (source, origin) = match (&args.formula, &args.file) {
        (Some(f), _) => (f.clone(), None),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read formula file {}", path.display()))?;
            (text, Some(path))
        }
        (None, None) => unreachable!("clap requires a formula or --file"),
    };
    let formula = match ltlf::parse(&source) {
        Ok(f) => f,
        Err(e) => {
            if let Some(path) = origin {
                let (line, column) = e.line_column(&source);
                eprintln!("{}:{line}:{column}: {}", path.display(), e.render(&source));
            } else {
                eprintln!("{}", e.render(&source));
            }
            return Ok(Outcome::BadInput);
        }
    };
    let mut builder = DfaBuilder::new().max_nodes(args.max_nodes);
    if let Some(order) = &args.order {
        builder = builder.proposition_order(order.iter().map(|p| p.trim().to_string()).collect());
    }
    let started = Instant::now();
    let (dfa, stats) = match builder.build_with_stats(&formula) {
        Ok(built) => built,
        Err(e @ (ltlf::DfaError::MissingProposition(_) | ltlf::DfaError::DuplicateProposition(_))) => {
            eprintln!("error: {e}");
            return Ok(Outcome::BadInput);
        }
        Err(e) => return Err(e).context("cannot build the automaton"),
    };
    let elapsed = started.elapsed();
    if args.stats {
        eprintln!(
            "built in {:.3} ms: {} atoms, {} state-BDD nodes, {} unminimised states, {} construction nodes, {} refinement rounds",
            elapsed.as_secs_f64() * 1e3,
            stats.atoms,
            stats.state_bdd_nodes,
            stats.unminimised_states,
            stats.construction_nodes,
            stats.refinement_rounds
        );
        eprintln!(
            "routes: {} direct builds in {:.3} ms, {} products in {:.3} ms (largest: {} state pairs before minimisation)",
            stats.components,
            stats.direct_us as f64 / 1e3,
            stats.products,
            stats.product_us as f64 / 1e3,
            stats.largest_product
        );
    }
    if let Some(path) = &args.dot {
        std::fs::write(path, dfa.to_dot()).with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.export {
        let text = serde_json::to_string_pretty(&dfa.to_json())? + "\n";
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    print_summary(&dfa, args.json)?;
    Ok(Outcome::Ok)
}

fn print_summary(dfa: &Dfa, json: bool) -> Result<()> {
    let summary = Summary {
        states: dfa.num_states(),
        accepting: dfa.accepting_states().iter().map(|s| s.0).collect(),
        propositions: dfa.propositions(),
        initial: dfa.initial().0,
        diagram_nodes: dfa.num_diagram_nodes(),
    };
    let mut out = std::io::stdout().lock();
    if json {
        serde_json::to_writer(&mut out, &summary)?;
        writeln!(out)?;
    } else {
        let ids = |v: &[u32]| v.iter().map(u32::to_string).collect::<Vec<_>>().join(" ");
        writeln!(out, "states: {}", summary.states)?;
        writeln!(out, "initial: {}", summary.initial)?;
        writeln!(out, "accepting: {}", ids(&summary.accepting))?;
        writeln!(out, "propositions: {}", summary.propositions.join(" "))?;
        writeln!(out, "diagram nodes: {}", summary.diagram_nodes)?;
    }
    Ok(())
}
