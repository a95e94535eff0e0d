//! Assume-guarantee synthesis for a robot with a human in the loop (Schuppe
//! et al., RSS 2023, Sec. III), in pure Rust.
//!
//! From a scenario (robot MDP or kitchen layout, and an LTLf task) this crate
//! builds the synthesis game of the paper's Defs. 8-9 (robot chooses an
//! action, the human a valuation of its propositions, chance the outcome, and
//! the DFA reads both), solves it qualitatively (almost-sure and cooperative
//! reachability), computes the unique weakest safety assumption and a locally
//! minimal fairness assumption on the human (Def. 10), a robot strategy that
//! wins almost surely when they hold, the delivery walk, and the NextMove
//! plan, and writes them as [`Tables`].
//!
//! ```
//! use synthesis::{Options, synthesize};
//!
//! let src = r##"
//! id = "help"
//! formula = "F (salt_r && salt_h) && G !(pepper_r && pepper_h) && F pepper_r"
//! [kitchen]
//! map = ["hH#", "...", "SP#", "...", "rR#"]
//! robot_plate_from = [[1, 0]]
//! trays = [{ symbol = "S", ingredient = "salt", needs_help = true },
//!          { symbol = "P", ingredient = "pepper" }]
//! "##;
//! let scenario = layout::parse_scenario(src).unwrap();
//! let out = synthesize(&scenario, &Options::default()).unwrap();
//! // The robot cannot win alone: it needs help with the salt, and the human
//! // must stay out of the pepper tray while the robot takes pepper.
//! assert!(!out.tables.summary.robot_wins_alone);
//! assert!(out.tables.summary.safety_edges > 0);
//! assert!(out.tables.summary.fairness_edges > 0);
//! ```

pub mod assume;
pub mod cover;
mod dfa_table;
mod fair_check;
pub mod game;
pub mod humans;
pub mod mdp;
pub mod plan;
pub mod solve;
pub mod split;
mod split_tables;

/// The tables' wire schema (the `tables` crate, re-exported under its old path).
pub use ::tables;

use std::collections::BTreeMap;

use layout::{RobotModel, Scenario};
use ltlf::{Dfa, DfaBuilder, DfaError, Formula, ParseError};

pub use assume::{Fairness, FairnessOptions, Guarantee, Safety, Strategy};
pub use game::{Game, GroupId, MAX_HUMAN_PROPOSITIONS, P1Id, P2Id, TooLarge};
pub use humans::{HumanId, Humans, HumansError};
pub use mdp::{Mdp, RobotStateId};
pub use plan::{Delivery, NextMovePlan, PlanStep};
pub use solve::{Graph, Kind, Mode, Solution};
pub use tables::{NamedCube, Summary, Tables};

use crate::cover::{BitCube, minimal_cover_of_cubes};
use crate::split::Split;
use crate::tables::{AdviceEntry, FORMAT, Propositions, ScenarioInfo, StateCounts, StrategyEntry, VERSION};

/// Why synthesis failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SynthError {
    /// The formula does not parse; `offset` is where the formula starts in the scenario file.
    #[error("{error}")]
    Formula {
        /// The parse error, with a span relative to the formula.
        error: ParseError,
        /// Byte offset of the formula in the scenario source.
        offset: usize,
    },
    /// A proposition of the formula that neither the robot nor the human owns.
    #[error(
        "proposition `{name}` of the formula is neither the robot's nor the human's (robot: {robot}; human: {human})"
    )]
    UnknownProposition {
        /// The proposition.
        name: String,
        /// Byte offset in the scenario source.
        offset: usize,
        /// The robot's propositions, comma-separated.
        robot: String,
        /// The human's propositions, comma-separated.
        human: String,
    },
    /// Too many human propositions in the formula.
    #[error("the formula uses {0} human propositions; at most {MAX_HUMAN_PROPOSITIONS} are supported")]
    TooManyHumanPropositions(usize),
    /// More than 64 propositions in the formula (letters are 64-bit).
    #[error("the formula uses {0} propositions; at most 64 are supported")]
    TooManyPropositions(usize),
    /// The DFA could not be built.
    #[error("{0}")]
    Dfa(#[from] DfaError),
    /// The game outgrew [`Options::max_states`].
    #[error("{0}")]
    TooLarge(#[from] TooLarge),
    /// The human propositions do not divide among humans.
    #[error("{0}")]
    Humans(#[from] HumansError),
    /// With several humans, no order's per-human split keeps the robot's guarantee.
    #[error("the assumption cannot be split among the humans without breaking the robot's guarantee: {reason}")]
    SplitUnsound {
        /// Why each order failed (the first order's reason).
        reason: String,
        /// Byte offset of the formula in the scenario source.
        offset: usize,
    },
    /// Not even cooperative play wins from the initial state.
    #[error(
        "the task cannot be achieved almost surely even if the human fully cooperates: no assumption on the human suffices"
    )]
    Unrealizable,
}

impl SynthError {
    /// Byte offset in the scenario source that the error is about, if any.
    pub fn offset(&self) -> Option<usize> {
        match self {
            SynthError::Formula { error, offset } => Some(offset + error.span.start),
            SynthError::UnknownProposition { offset, .. } => Some(*offset),
            SynthError::SplitUnsound { offset, .. } => Some(*offset),
            _ => None,
        }
    }

    /// How the failure is told, by `adviser synth` and the studio alike: a
    /// mistake in the scenario file at its place (the formula's own span
    /// for a formula that does not parse), or a size limit of the machine
    /// (not a mistake in the file).
    pub fn diagnose(&self) -> Diagnosis {
        match self {
            SynthError::TooLarge(e) => Diagnosis::Limit(e.to_string()),
            SynthError::Dfa(e @ DfaError::TooLarge { .. }) => Diagnosis::Limit(format!("the task's {e}")),
            SynthError::Formula { error, offset } => Diagnosis::Mistake(layout::ScenarioError::at(
                offset + error.span.start..offset + error.span.end.max(error.span.start + 1),
                format!("in the formula: {}", error.kind),
            )),
            other => Diagnosis::Mistake(match other.offset() {
                Some(at) => layout::ScenarioError::at(at..at + 1, other.to_string()),
                None => layout::ScenarioError::whole(other.to_string()),
            }),
        }
    }
}

/// A failed synthesis as it is told ([`SynthError::diagnose`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Diagnosis {
    /// A mistake in the scenario, at a place in its source (`FILE:LINE:COL`).
    Mistake(layout::ScenarioError),
    /// A size limit (the game or the automaton outgrew it).
    Limit(String),
}

/// Synthesis options.
#[derive(Clone, Debug)]
pub struct Options {
    /// Fairness search options.
    pub fairness: FairnessOptions,
    /// Budget of joint states for the exact NextMove planner; past it (or
    /// at 0) the bounded planner makes the plan.
    pub plan_max_states: usize,
    /// Skip the NextMove planner.
    pub skip_next_move: bool,
    /// Most nodes of the synthesis game (player-1, player-2 and valuation
    /// classes); past it synthesis stops with [`SynthError::TooLarge`].
    pub max_states: usize,
    /// With several humans: where each node's per-human split starts.
    pub split_seed: split::Seed,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            fairness: FairnessOptions::default(),
            plan_max_states: 2_000_000,
            skip_next_move: false,
            max_states: DEFAULT_MAX_STATES,
            split_seed: split::Seed::Duty,
        }
    }
}

/// The default of [`Options::max_states`]: about 4 GiB of synthesis at the
/// measured 250 bytes per game node over all phases (the command line sizes
/// it for the machine instead).
pub const DEFAULT_MAX_STATES: usize = 16_000_000;

/// Everything a synthesis run computed.
#[derive(Clone, Debug)]
pub struct Synthesis {
    /// The parsed formula.
    pub formula: Formula,
    /// The task DFA.
    pub dfa: Dfa,
    /// The robot MDP.
    pub mdp: Mdp,
    /// The synthesis game.
    pub game: Game,
    /// The safety assumption and cooperative region.
    pub safety: Safety,
    /// The robot's own winning region after safety.
    pub alone: Solution,
    /// The fairness assumption.
    pub fairness: Fairness,
    /// The robot strategy.
    pub strategy: Strategy,
    /// The winning region under both assumptions (of the fair game's graph).
    pub assumed: Solution,
    /// The humans (one unless the human propositions carry `_h1`, `_h2`, ...).
    pub humans: Humans,
    /// With several humans: the per-human split of the assumptions.
    pub split: Option<Split>,
    /// The tables.
    pub tables: Tables,
}

/// The phases of [`synthesize_timed`], in order.
pub const PHASES: [&str; 8] = ["parse", "dfa", "product", "safety", "fairness", "strategy", "next_move", "tables"];

/// Run the whole pipeline.
pub fn synthesize(scenario: &Scenario, opts: &Options) -> Result<Synthesis, SynthError> {
    synthesize_timed(scenario, opts, &mut |_| {})
}

/// Byte offset of the first whole-word occurrence of `name` in `text`.
fn find_word(text: &str, name: &str) -> Option<usize> {
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(i) = text[from..].find(name) {
        let at = from + i;
        let before = text[..at].chars().next_back();
        let after = text[at + name.len()..].chars().next();
        if !before.is_some_and(is_word) && !after.is_some_and(is_word) {
            return Some(at);
        }
        from = at + name.len();
    }
    None
}

/// [`synthesize`], calling `phase_done(name)` after each phase of [`PHASES`]
/// (the caller may read a clock there; this crate does not).
pub fn synthesize_timed(
    scenario: &Scenario,
    opts: &Options,
    phase_done: &mut dyn FnMut(&'static str),
) -> Result<Synthesis, SynthError> {
    let formula = ltlf::parse(&scenario.formula)
        .map_err(|error| SynthError::Formula { error, offset: scenario.formula_offset })?;
    let robot_props = scenario.robot_propositions();
    let human_owned = scenario.human_propositions();
    let mut used = formula.propositions();
    used.sort();
    used.dedup();
    for p in &used {
        if !robot_props.contains(p) && !human_owned.contains(p) {
            return Err(SynthError::UnknownProposition {
                name: p.clone(),
                offset: scenario.formula_offset + find_word(&scenario.formula, p).unwrap_or(0),
                robot: robot_props.join(", "),
                human: human_owned.join(", "),
            });
        }
    }
    let human: Vec<String> = human_owned.iter().filter(|h| used.contains(h)).cloned().collect();
    if human.len() > MAX_HUMAN_PROPOSITIONS {
        return Err(SynthError::TooManyHumanPropositions(human.len()));
    }
    if used.len() > 64 {
        return Err(SynthError::TooManyPropositions(used.len()));
    }
    let humans = Humans::of(&human_owned, &human)?;
    phase_done("parse");
    let dfa = DfaBuilder::new().build(&formula)?;
    phase_done("dfa");
    let mdp = mdp::from_scenario(scenario);
    let delivery = plan::delivery(&mdp);
    let restarts: Vec<RobotStateId> = delivery.as_ref().map_or(Vec::new(), |d| d.delivery_states.clone());
    let game = Game::build_bounded(&mdp, &dfa, &human, &restarts, opts.max_states)?;
    phase_done("product");
    let (safety0, plain) = assume::safety_and_plain(&game);
    let root = game.roots[0].0 as usize;
    if !safety0.coop.win[root] {
        return Err(SynthError::Unrealizable);
    }
    let robot_wins_alone = game.roots.iter().all(|r| plain.win[r.0 as usize]);
    let safety = if robot_wins_alone {
        let removed = assume::after_acceptance(&game, &safety0);
        Safety { coop: safety0.coop, removed }
    } else {
        safety0
    };
    let alone =
        if robot_wins_alone { plain } else { assume::robot_alone_below(&game, &safety.removed, Some(&safety.coop)) };
    phase_done("safety");
    let (fairness, region) =
        assume::fairness_with_region(&game, &safety, &alone, opts.fairness).map_err(|_| SynthError::Unrealizable)?;
    phase_done("fairness");
    let (strategy, assumed) =
        assume::strategy_below(&game, &safety.coop, &safety.removed, &fairness.edges, region.as_deref());
    let split = (humans.len() > 1).then(|| {
        split::split_game(&split::SplitInput {
            game: &game,
            mdp: &mdp,
            dfa: &dfa,
            humans: &humans,
            coop: &safety.coop,
            removed: &safety.removed,
            fairness: &fairness.edges,
            seed: opts.split_seed,
        })
    });
    if let Some(sp) = &split
        && sp.checks.iter().all(|c| !c.sound)
    {
        let reason = split_tables::refusal(sp, &game, &mdp, &dfa, 0);
        return Err(SynthError::SplitUnsound { reason, offset: scenario.formula_offset });
    }
    phase_done("strategy");
    let (next_move, next_move_error) =
        next_move_plan(scenario, humans.len(), delivery.as_ref(), &mdp, &dfa, &game, &safety, &strategy, opts);
    phase_done("next_move");
    let tables = make_tables(
        scenario,
        &dfa,
        &mdp,
        &game,
        &safety,
        &fairness,
        &strategy,
        delivery,
        next_move,
        next_move_error,
        robot_wins_alone,
    );
    let tables = match &split {
        Some(sp) => split_tables::with_humans(tables, &game, &mdp, &dfa, &humans, sp),
        None => tables,
    };
    phase_done("tables");
    Ok(Synthesis { formula, dfa, mdp, game, safety, alone, fairness, strategy, assumed, humans, split, tables })
}

/// The NextMove plan of a kitchen: with one human the exact policy where
/// it fits `opts.plan_max_states`, the bounded planner's past it (or at 0);
/// with several the bounded planner's; else why there is none.
#[allow(clippy::too_many_arguments)]
fn next_move_plan(
    scenario: &Scenario,
    humans: usize,
    delivery: Option<&Delivery>,
    mdp: &Mdp,
    dfa: &Dfa,
    game: &Game,
    safety: &Safety,
    strategy: &Strategy,
    opts: &Options,
) -> (Option<NextMovePlan>, Option<String>) {
    match (&scenario.robot, delivery) {
        // Several humans: the bounded planner's rule for several (the
        // exact joint policy is for one).
        (RobotModel::Grid(_), Some(_)) if humans > 1 && !opts.skip_next_move => {
            (Some(plan::bounded_for_humans(mdp, humans)), None)
        }
        (RobotModel::Grid(g), Some(d)) if !opts.skip_next_move => {
            let inp = plan::PlanInput {
                layout: &g.layout,
                mdp,
                dfa,
                game,
                coop: &safety.coop,
                strategy,
                delivery: d,
                max_states: opts.plan_max_states,
            };
            let exact = if opts.plan_max_states == 0 { Err(None) } else { plan::next_move(&inp).map_err(Some) };
            match exact {
                Ok(p) => (Some(p), None),
                // Past the exact budget (or without one), the bounded planner.
                Err(e @ (None | Some(plan::PlanError::TooLarge(_)))) => {
                    let why = e.map_or_else(|| "not tried (a budget of 0 states)".to_string(), |e| e.to_string());
                    (Some(plan::bounded(&inp, why)), None)
                }
                Err(Some(e)) => (None, Some(e.to_string())),
            }
        }
        (RobotModel::Grid(_), Some(_)) => (None, Some("skipped".to_string())),
        (RobotModel::Grid(_), None) => (None, Some("the robot has no delivery plate".to_string())),
        (RobotModel::Explicit(_), _) => (None, Some("NextMove plans need a kitchen layout".to_string())),
    }
}

#[allow(clippy::too_many_arguments)]
fn make_tables(
    scenario: &Scenario,
    dfa: &Dfa,
    mdp: &Mdp,
    game: &Game,
    safety: &Safety,
    fairness: &Fairness,
    strategy: &Strategy,
    delivery: Option<Delivery>,
    next_move: Option<NextMovePlan>,
    next_move_error: Option<String>,
    robot_wins_alone: bool,
) -> Tables {
    let dprops = dfa.propositions().to_vec();
    let dfa_table = dfa_table::of(dfa);
    let mut strat: Vec<StrategyEntry> = game
        .p1
        .iter()
        .enumerate()
        .map(|(i, n)| StrategyEntry {
            robot: n.robot.0,
            dfa: n.q.0,
            action: strategy.action[i],
            guarantee: strategy.guarantee[i],
        })
        .collect();
    strat.sort_by_key(|e| (e.robot, e.dfa));
    let (advice, safety_states) = advice_entries(game, mdp, dfa, safety, fairness);
    let (c1, c2, cv) = game.reachable_counts(None);
    let (s1, s2, sv) = game.reachable_counts(Some(&safety.removed));
    let summary = Summary {
        dfa_states: dfa.num_states(),
        robot_states: mdp.num_states(),
        robot_actions: mdp.num_actions(),
        states: StateCounts { player1: c1, player2: c2, random: cv },
        states_after_safety: StateCounts { player1: s1, player2: s2, random: sv },
        player2_edges: game.groups.len(),
        player2_valuation_edges: game.p2.len() as u64 * game.valuations(),
        safety_edges: safety.removed.iter().filter(|&&r| r).count(),
        safety_states,
        fairness_edges: fairness.edges.len(),
        fairness_candidates: fairness.candidates,
        fairness_proven_minimum: fairness.proven_minimum,
        robot_wins_alone,
        next_move_cycle_steps: next_move.as_ref().filter(|p| p.bounded.is_none()).map(|p| p.cycle.len()),
        next_move_prefix_steps: next_move.as_ref().filter(|p| p.bounded.is_none()).map(|p| p.prefix.len()),
        next_move_planner: next_move.as_ref().filter(|p| p.bounded.is_some()).map(|p| p.planner().to_string()),
        expected_steps: Some(strategy.expected_steps[game.roots[0].0 as usize])
            .filter(|v| v.is_finite())
            .map(|v| (v * 1e6).round() / 1e6),
    };
    let kitchen = match &scenario.robot {
        RobotModel::Grid(g) => Some(g.clone()),
        RobotModel::Explicit(_) => None,
    };
    let mut t = Tables {
        format: FORMAT.to_string(),
        version: VERSION,
        content_hash: String::new(),
        scenario: ScenarioInfo {
            id: scenario.id.clone(),
            title: scenario.title.clone(),
            formula: scenario.formula.trim().to_string(),
        },
        propositions: Propositions { dfa: dprops, robot: mdp.propositions.clone(), human: game.human.clone() },
        kitchen,
        robot: mdp.clone(),
        dfa: dfa_table,
        strategy: strat,
        advice,
        delivery,
        next_move,
        next_move_error,
        summary,
        humans: None,
    };
    t.seal();
    t
}

/// The advice of every player-2 node that has any, in (robot, action, DFA
/// state) order: the minimal cover of what the safety assumption forbids
/// there and of each fair valuation class; and how many nodes forbid something.
fn advice_entries(
    game: &Game,
    mdp: &Mdp,
    dfa: &Dfa,
    safety: &Safety,
    fairness: &Fairness,
) -> (Vec<AdviceEntry>, usize) {
    let h = game.human.len() as u32;
    let mut fair = vec![false; game.groups.len()];
    for e in &fairness.edges {
        fair[e.0 as usize] = true;
    }
    let mut advice: BTreeMap<(u32, u32, u32), AdviceEntry> = BTreeMap::new();
    let mut safety_states = 0;
    // Many player-2 nodes share the same valuation sets (as the same
    // cubes): cover each set once, from its cubes.
    let mut covers: std::collections::HashMap<Vec<BitCube>, Vec<NamedCube>> = std::collections::HashMap::new();
    let mut cover = |mut cubes: Vec<BitCube>| -> Vec<NamedCube> {
        cubes.sort_unstable();
        covers
            .entry(cubes)
            .or_insert_with_key(|c| minimal_cover_of_cubes(c, h).into_iter().map(|c| c.named(&game.human)).collect())
            .clone()
    };
    let cubes_of =
        |e: u32| game.cubes_of(GroupId(e), mdp, dfa).into_iter().map(|(care, value)| BitCube { care, value });
    for (ui, u) in game.p2.iter().enumerate() {
        let groups = game.groups_of(P2Id(ui as u32));
        let forb: Vec<u32> = groups.clone().filter(|&e| safety.removed[e as usize]).collect();
        let enc: Vec<u32> = groups.filter(|&e| fair[e as usize]).collect();
        if forb.is_empty() && enc.is_empty() {
            continue;
        }
        if !forb.is_empty() {
            safety_states += 1;
        }
        let forbidden = cover(forb.iter().flat_map(|&e| cubes_of(e)).collect());
        let mut encouraged: Vec<NamedCube> = Vec::new();
        for &e in &enc {
            for nc in cover(cubes_of(e).collect()) {
                if !encouraged.contains(&nc) {
                    encouraged.push(nc);
                }
            }
        }
        let p1 = game.p1[u.p1.0 as usize];
        advice.insert(
            (p1.robot.0, u.action, p1.q.0),
            AdviceEntry { robot: p1.robot.0, action: u.action, dfa: p1.q.0, forbidden, encouraged },
        );
    }
    (advice.into_values().collect(), safety_states)
}
