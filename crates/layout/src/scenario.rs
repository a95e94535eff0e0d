//! Scenario files (TOML): a kitchen map or an explicit robot MDP, the task
//! formula, and action outcome probabilities; parsed and validated with
//! errors that point at file, line and column.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::grid::{Actor, Layout};
use crate::kitchen_map::{GridModel, RawKitchen, RawRobot, parse_kitchen};
use crate::source::{Num, ScenarioError, check_distribution, check_name, text_offset};

/// A parsed and validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Short identifier (`burger-study`).
    pub id: String,
    /// Human-readable title.
    pub title: String,
    /// The task formula, as written.
    pub formula: String,
    /// Byte offset of the formula text in the scenario source (for error positions).
    pub formula_offset: usize,
    /// The robot and, for grid scenarios, the kitchen.
    pub robot: RobotModel,
}

/// How the robot is given.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotModel {
    /// Generated from a kitchen layout.
    Grid(GridModel),
    /// Listed state by state.
    Explicit(ExplicitMdp),
}

/// An explicit labelled MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExplicitMdp {
    /// Propositions the robot owns (its state labels).
    pub robot_propositions: Vec<String>,
    /// Propositions the human controls.
    pub human_propositions: Vec<String>,
    /// States; the first listed is not special, see `initial`.
    pub states: Vec<ExplicitState>,
    /// Index of the initial state.
    pub initial: usize,
}

/// A state of an explicit MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExplicitState {
    /// Unique name.
    pub name: String,
    /// Propositions true in this state.
    pub labels: Vec<String>,
    /// Actions with their outcome distributions (state index, probability), sorted by state.
    pub actions: Vec<(String, Vec<(usize, f64)>)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    id: Spanned<String>,
    #[serde(default)]
    title: Option<String>,
    formula: Spanned<String>,
    kitchen: Option<Spanned<RawKitchen>>,
    robot: Option<RawRobot>,
    mdp: Option<Spanned<RawMdp>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMdp {
    initial: Spanned<String>,
    #[serde(default)]
    robot_propositions: Option<Vec<Spanned<String>>>,
    human_propositions: Vec<Spanned<String>>,
    states: Vec<Spanned<RawState>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawState {
    name: Spanned<String>,
    #[serde(default)]
    labels: Vec<Spanned<String>>,
    actions: Vec<Spanned<RawAction>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAction {
    name: Spanned<String>,
    outcomes: Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>,
}

/// Parse and validate a scenario from TOML source.
///
/// The formula is not parsed here (that is the `ltlf` crate's job); its
/// propositions are checked against the owners by the synthesis crate, which
/// uses [`Scenario::formula_offset`] to point into the file.
pub fn parse_scenario(src: &str) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(src)
        .map_err(|e| ScenarioError { message: e.message().trim_end().to_string(), span: e.span() })?;
    let id = raw.id.get_ref();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
        return Err(ScenarioError::at(raw.id.span(), "a scenario id is letters, digits, `-` and `_`"));
    }
    let formula_offset = text_offset(src, &raw.formula.span(), raw.formula.get_ref());
    let robot = match (raw.kitchen, raw.mdp) {
        (Some(k), None) => RobotModel::Grid(parse_kitchen(src, &k, raw.robot.as_ref())?),
        (None, Some(m)) => {
            if raw.robot.is_some() {
                return Err(ScenarioError::at(
                    m.span(),
                    "`[robot]` outcome settings apply only to `[kitchen]` scenarios",
                ));
            }
            RobotModel::Explicit(parse_mdp(&m)?)
        }
        (Some(k), Some(_)) => {
            return Err(ScenarioError::at(k.span(), "a scenario has either `[kitchen]` or `[mdp]`, not both"));
        }
        (None, None) => return Err(ScenarioError::whole("a scenario needs a `[kitchen]` or an `[mdp]` table")),
    };
    Ok(Scenario {
        id: raw.id.get_ref().clone(),
        title: raw.title.unwrap_or_else(|| raw.id.get_ref().clone()),
        formula: raw.formula.into_inner(),
        formula_offset,
        robot,
    })
}

fn parse_mdp(m: &Spanned<RawMdp>) -> Result<ExplicitMdp, ScenarioError> {
    let mdp = m.get_ref();
    if mdp.states.is_empty() {
        return Err(ScenarioError::at(m.span(), "an MDP needs at least one state"));
    }
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for (i, s) in mdp.states.iter().enumerate() {
        let name = &s.get_ref().name;
        if index.insert(name.get_ref().clone(), i).is_some() {
            return Err(ScenarioError::at(name.span(), format!("state `{}` is defined twice", name.get_ref())));
        }
    }
    let mut human = Vec::new();
    for p in &mdp.human_propositions {
        check_name(p, "proposition")?;
        if human.contains(p.get_ref()) {
            return Err(ScenarioError::at(p.span(), format!("proposition `{}` listed twice", p.get_ref())));
        }
        human.push(p.get_ref().clone());
    }
    let mut robot_props: Option<Vec<String>> = None;
    if let Some(list) = &mdp.robot_propositions {
        let mut v = Vec::new();
        for p in list {
            check_name(p, "proposition")?;
            if human.contains(p.get_ref()) {
                return Err(ScenarioError::at(
                    p.span(),
                    format!("proposition `{}` is both the robot's and the human's", p.get_ref()),
                ));
            }
            if v.contains(p.get_ref()) {
                return Err(ScenarioError::at(p.span(), format!("proposition `{}` listed twice", p.get_ref())));
            }
            v.push(p.get_ref().clone());
        }
        robot_props = Some(v);
    }
    let mut used = BTreeSet::new();
    let mut states = Vec::new();
    for s in &mdp.states {
        let s = s.get_ref();
        let mut labels = Vec::new();
        for l in &s.labels {
            check_name(l, "proposition")?;
            if human.contains(l.get_ref()) {
                return Err(ScenarioError::at(
                    l.span(),
                    format!("`{}` is a human proposition; robot states cannot be labelled with it", l.get_ref()),
                ));
            }
            if let Some(rp) = &robot_props
                && !rp.contains(l.get_ref())
            {
                return Err(ScenarioError::at(
                    l.span(),
                    format!("unknown proposition `{}`: not in `robot_propositions`", l.get_ref()),
                ));
            }
            if !labels.contains(l.get_ref()) {
                labels.push(l.get_ref().clone());
            }
            used.insert(l.get_ref().clone());
        }
        labels.sort();
        if s.actions.is_empty() {
            return Err(ScenarioError::at(s.name.span(), format!("state `{}` has no actions", s.name.get_ref())));
        }
        let mut actions: Vec<(String, Vec<(usize, f64)>)> = Vec::new();
        for a in &s.actions {
            let a = a.get_ref();
            if actions.iter().any(|(n, _)| n == a.name.get_ref()) {
                return Err(ScenarioError::at(
                    a.name.span(),
                    format!("action `{}` defined twice in this state", a.name.get_ref()),
                ));
            }
            for k in a.outcomes.get_ref().keys() {
                if !index.contains_key(k.get_ref()) {
                    return Err(ScenarioError::at(k.span(), format!("unknown state `{}`", k.get_ref())));
                }
            }
            let dist = check_distribution(&a.outcomes, &[], "outcome")?;
            let mut out: Vec<(usize, f64)> =
                dist.into_iter().filter(|&(_, p)| p > 0.0).map(|(k, p)| (index[&k], p)).collect();
            out.sort_by_key(|&(i, _)| i);
            actions.push((a.name.get_ref().clone(), out));
        }
        states.push(ExplicitState { name: s.name.get_ref().clone(), labels, actions });
    }
    let initial = *index.get(mdp.initial.get_ref()).ok_or_else(|| {
        ScenarioError::at(mdp.initial.span(), format!("unknown initial state `{}`", mdp.initial.get_ref()))
    })?;
    Ok(ExplicitMdp {
        robot_propositions: robot_props.unwrap_or_else(|| used.into_iter().collect()),
        human_propositions: human,
        states,
        initial,
    })
}

impl Scenario {
    /// The propositions the robot owns.
    pub fn robot_propositions(&self) -> Vec<String> {
        match &self.robot {
            RobotModel::Grid(g) => g.layout.propositions(Actor::Robot),
            RobotModel::Explicit(m) => m.robot_propositions.clone(),
        }
    }

    /// The propositions the human controls.
    pub fn human_propositions(&self) -> Vec<String> {
        match &self.robot {
            RobotModel::Grid(g) => g.layout.propositions(Actor::Human),
            RobotModel::Explicit(m) => m.human_propositions.clone(),
        }
    }

    /// The kitchen, for grid scenarios.
    pub fn layout(&self) -> Option<&Layout> {
        match &self.robot {
            RobotModel::Grid(g) => Some(&g.layout),
            RobotModel::Explicit(_) => None,
        }
    }
}
