//! Scenario files (TOML): a kitchen map or an explicit robot MDP, the task
//! formula, and action outcome probabilities; parsed and validated with
//! errors that point at file, line and column.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::ops::Range;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::grid::{Actor, Cell, Dir, Layout, Pos, Side, Target, Tray, TrayId};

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

/// A kitchen and the outcome probabilities of the robot's grid actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridModel {
    /// The kitchen.
    pub layout: Layout,
    /// Probability that a move reaches its target cell (otherwise the robot stays).
    pub move_success: f64,
    /// Probability that an `interact` takes effect (otherwise nothing changes).
    pub interact_success: f64,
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

/// A scenario error: a message and the byte range it is about.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    /// What is wrong.
    pub message: String,
    /// Where, as a byte range of the source; `None` for the whole file.
    pub span: Option<Range<usize>>,
}

impl ScenarioError {
    /// An error about `span`.
    pub fn at(span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError { message: message.into(), span: Some(span) }
    }

    /// An error about the whole file.
    pub fn whole(message: impl Into<String>) -> ScenarioError {
        ScenarioError { message: message.into(), span: None }
    }

    /// 1-based line and column of the error start in `src` (columns count characters).
    pub fn line_column(&self, src: &str) -> (usize, usize) {
        line_column(src, self.span.as_ref().map_or(0, |s| s.start))
    }

    /// `FILE:LINE:COL: error: MESSAGE`, then the source line with a caret.
    pub fn render(&self, file: &str, src: &str) -> String {
        let (line, col) = self.line_column(src);
        let text = src.lines().nth(line - 1).unwrap_or("");
        let width = self.span.as_ref().map_or(1, |s| src.get(s.clone()).map_or(1, |t| t.chars().count().clamp(1, 60)));
        let width = width.min(text.chars().count().saturating_sub(col - 1).max(1));
        format!("{file}:{line}:{col}: error: {}\n{text}\n{}{}", self.message, " ".repeat(col - 1), "^".repeat(width))
    }
}

/// 1-based (line, column) of byte `offset` in `src`.
pub fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..src.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// A probability as written: integer or float.
#[derive(Clone, Copy, Debug)]
struct Num(f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Num, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
                Ok(Num(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
        }
        d.deserialize_any(V)
    }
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
struct RawKitchen {
    map: Spanned<Vec<Spanned<String>>>,
    trays: Vec<Spanned<RawTray>>,
    #[serde(default)]
    robot_plate_from: Option<Spanned<Vec<(u8, u8)>>>,
    #[serde(default)]
    human_plate_from: Option<Spanned<Vec<(u8, u8)>>>,
    #[serde(default)]
    humans: Option<Spanned<Vec<Spanned<RawHuman>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHuman {
    start: Spanned<String>,
    plate: Spanned<String>,
    #[serde(default)]
    plate_from: Option<Spanned<Vec<(u8, u8)>>>,
}

/// Most humans in a kitchen.
pub const MAX_KITCHEN_HUMANS: usize = 8;

/// One actor's map symbols: slot 0 is the robot, slots 1.. the humans.
struct Slot<'a> {
    start: char,
    plate: char,
    plate_from: Option<&'a Spanned<Vec<(u8, u8)>>>,
    name: String,
    /// Where a missing start or plate is reported (the map, or the human's entry).
    start_span: Option<Range<usize>>,
    plate_span: Option<Range<usize>>,
}

fn one_char(s: &Spanned<String>, what: &str) -> Result<char, ScenarioError> {
    let mut cs = s.get_ref().chars();
    match (cs.next(), cs.next()) {
        (Some(c), None) if !c.is_whitespace() && !".#Rr".contains(c) => Ok(c),
        (Some(c), None) if !c.is_whitespace() => {
            Err(ScenarioError::at(s.span(), format!("`{c}` is reserved in maps; pick another {what} symbol")))
        }
        _ => Err(ScenarioError::at(s.span(), format!("a {what} symbol is one character"))),
    }
}

/// The actors' symbols: the robot's `R`/`r`, then `H`/`h` for one human, or
/// each entry of `humans`.
fn slots(kitchen: &RawKitchen) -> Result<Vec<Slot<'_>>, ScenarioError> {
    let robot = Slot {
        start: 'R',
        plate: 'r',
        plate_from: kitchen.robot_plate_from.as_ref(),
        name: "robot".into(),
        start_span: None,
        plate_span: None,
    };
    let Some(list) = &kitchen.humans else {
        let human = Slot {
            start: 'H',
            plate: 'h',
            plate_from: kitchen.human_plate_from.as_ref(),
            name: "human".into(),
            start_span: None,
            plate_span: None,
        };
        return Ok(vec![robot, human]);
    };
    if let Some(given) = &kitchen.human_plate_from {
        return Err(ScenarioError::at(
            given.span(),
            "with `humans`, give each human's plate cells as its own `plate_from`",
        ));
    }
    let humans = list.get_ref();
    if humans.is_empty() {
        return Err(ScenarioError::at(list.span(), "`humans` lists no human"));
    }
    if humans.len() > MAX_KITCHEN_HUMANS {
        return Err(ScenarioError::at(list.span(), format!("at most {MAX_KITCHEN_HUMANS} humans")));
    }
    let mut out = vec![robot];
    let mut seen: BTreeMap<char, String> = BTreeMap::new();
    for (i, h) in humans.iter().enumerate() {
        let h = h.get_ref();
        let name = if humans.len() == 1 { "human".to_string() } else { format!("human {}", i + 1) };
        let start = one_char(&h.start, "start")?;
        let plate = one_char(&h.plate, "plate")?;
        for (c, what, sp) in [(start, "start", &h.start), (plate, "plate", &h.plate)] {
            if let Some(other) = seen.insert(c, format!("{name}'s {what}")) {
                return Err(ScenarioError::at(
                    sp.span(),
                    format!("symbol `{c}` is {other} already: every human has its own start cell and plate"),
                ));
            }
        }
        out.push(Slot {
            start,
            plate,
            plate_from: h.plate_from.as_ref(),
            name,
            start_span: Some(h.start.span()),
            plate_span: Some(h.plate.span()),
        });
    }
    Ok(out)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTray {
    symbol: Spanned<String>,
    ingredient: Spanned<String>,
    #[serde(default)]
    needs_help: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    #[serde(rename = "move")]
    move_: Option<Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>>,
    interact: Option<Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>>,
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

/// Tolerance for probabilities summing to one.
const SUM_TOLERANCE: f64 = 1e-9;

/// Where the text of a string value starts inside its span (after the quotes),
/// when the source holds it verbatim.
fn text_offset(src: &str, span: &Range<usize>, text: &str) -> usize {
    src.get(span.clone()).and_then(|raw| raw.find(text)).map_or(span.start, |i| span.start + i)
}

fn check_distribution(
    dist: &Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>,
    allowed: &[&str],
    what: &str,
) -> Result<BTreeMap<String, f64>, ScenarioError> {
    let mut out = BTreeMap::new();
    let mut sum = 0.0;
    for (k, v) in dist.get_ref() {
        if !allowed.is_empty() && !allowed.contains(&k.get_ref().as_str()) {
            return Err(ScenarioError::at(
                k.span(),
                format!("unknown {what} outcome `{}`; expected one of: {}", k.get_ref(), allowed.join(", ")),
            ));
        }
        let p = v.get_ref().0;
        if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
            return Err(ScenarioError::at(v.span(), format!("probability {p} is not between 0 and 1")));
        }
        sum += p;
        out.insert(k.get_ref().clone(), p);
    }
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        return Err(ScenarioError::at(dist.span(), format!("{what} probabilities sum to {sum}, not 1")));
    }
    Ok(out)
}

fn check_name(s: &Spanned<String>, what: &str) -> Result<(), ScenarioError> {
    let name = s.get_ref();
    let ok = !name.is_empty()
        && name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(ScenarioError::at(
            s.span(),
            format!("{what} `{name}` must be letters, digits and `_`, starting with a letter"),
        ))
    }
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

fn parse_kitchen(src: &str, k: &Spanned<RawKitchen>, robot: Option<&RawRobot>) -> Result<GridModel, ScenarioError> {
    let kitchen = k.get_ref();
    let rows = kitchen.map.get_ref();
    if rows.is_empty() {
        return Err(ScenarioError::at(kitchen.map.span(), "the map has no rows"));
    }
    let height = rows.len();
    let width = rows[0].get_ref().chars().count();
    if width == 0 || width > 64 || height > 64 {
        return Err(ScenarioError::at(kitchen.map.span(), "the map must be 1 to 64 cells wide and high"));
    }
    let slots = slots(kitchen)?;
    let actor_symbol = |c: char| slots.iter().any(|s| s.start == c || s.plate == c);
    // Trays by symbol.
    let mut tray_by_symbol: BTreeMap<char, usize> = BTreeMap::new();
    let mut ingredients = BTreeSet::new();
    for (i, t) in kitchen.trays.iter().enumerate() {
        let t = t.get_ref();
        let mut cs = t.symbol.get_ref().chars();
        let (Some(c), None) = (cs.next(), cs.next()) else {
            return Err(ScenarioError::at(t.symbol.span(), "a tray symbol is one character"));
        };
        if ".#".contains(c) || actor_symbol(c) || c.is_whitespace() {
            return Err(ScenarioError::at(
                t.symbol.span(),
                format!("`{c}` is reserved in maps; pick another tray symbol"),
            ));
        }
        if tray_by_symbol.insert(c, i).is_some() {
            return Err(ScenarioError::at(t.symbol.span(), format!("tray symbol `{c}` is used twice")));
        }
        check_name(&t.ingredient, "ingredient")?;
        if t.ingredient.get_ref() == "delivery" {
            return Err(ScenarioError::at(t.ingredient.span(), "`delivery` is reserved for the plates"));
        }
        if !ingredients.insert(t.ingredient.get_ref().clone()) {
            return Err(ScenarioError::at(
                t.ingredient.span(),
                format!("ingredient `{}` appears twice", t.ingredient.get_ref()),
            ));
        }
    }
    if kitchen.trays.len() > 24 {
        return Err(ScenarioError::at(k.span(), "at most 24 trays"));
    }
    // Read the map, top row first.
    let mut cells = vec![Cell::Wall; width * height];
    let mut trays: Vec<Option<Tray>> = vec![None; kitchen.trays.len()];
    let mut starts: Vec<Option<(Pos, Range<usize>)>> = vec![None; slots.len()];
    let mut plates: Vec<Option<Pos>> = vec![None; slots.len()];
    let symbols: String = slots.iter().flat_map(|s| [s.start, s.plate]).collect();
    let mut floor = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let text = row.get_ref();
        let base = text_offset(src, &row.span(), text);
        if text.chars().count() != width {
            return Err(ScenarioError::at(
                row.span(),
                format!("map row has {} cells, the first row has {width}", text.chars().count()),
            ));
        }
        let y = (height - 1 - r) as u8;
        for (x, (byte, c)) in text.char_indices().enumerate() {
            let pos = Pos::new(x as u8, y);
            let here = base + byte..base + byte + c.len_utf8();
            let idx = y as usize * width + x;
            cells[idx] = match c {
                '#' => Cell::Wall,
                '.' => {
                    floor.push(pos);
                    Cell::Wall // side assigned below
                }
                c if slots.iter().any(|s| s.start == c) => {
                    let a = slots.iter().position(|s| s.start == c).expect("found");
                    if starts[a].is_some() {
                        return Err(ScenarioError::at(here, format!("a second start cell `{c}`")));
                    }
                    starts[a] = Some((pos, here));
                    floor.push(pos);
                    Cell::Wall
                }
                c if slots.iter().any(|s| s.plate == c) => {
                    let a = slots.iter().position(|s| s.plate == c).expect("found");
                    if plates[a].is_some() {
                        return Err(ScenarioError::at(here, format!("a second plate `{c}`")));
                    }
                    plates[a] = Some(pos);
                    Cell::Plate(if a == 0 { Actor::Robot } else { Actor::Human })
                }
                c => match tray_by_symbol.get(&c) {
                    Some(&i) => {
                        if trays[i].is_some() {
                            return Err(ScenarioError::at(here, format!("tray `{c}` appears twice in the map")));
                        }
                        let t = kitchen.trays[i].get_ref();
                        trays[i] =
                            Some(Tray { ingredient: t.ingredient.get_ref().clone(), pos, needs_help: t.needs_help });
                        Cell::Tray(TrayId(i as u8))
                    }
                    None => {
                        return Err(ScenarioError::at(
                            here,
                            format!("unknown map symbol `{c}`: not a tray symbol, and not one of `.#{symbols}`"),
                        ));
                    }
                },
            };
        }
    }
    for (i, t) in trays.iter().enumerate() {
        if t.is_none() {
            let sym = kitchen.trays[i].get_ref();
            return Err(ScenarioError::at(
                sym.symbol.span(),
                format!("tray `{}` ({}) is not on the map", sym.symbol.get_ref(), sym.ingredient.get_ref()),
            ));
        }
    }
    let trays: Vec<Tray> = trays.into_iter().flatten().collect();
    let mut start_pos = vec![Pos::new(0, 0); slots.len()];
    for (a, slot) in slots.iter().enumerate() {
        let Some((p, _)) = &starts[a] else {
            return Err(ScenarioError::at(
                slot.start_span.clone().unwrap_or_else(|| kitchen.map.span()),
                format!("the map has no {} start cell `{}`", slot.name, slot.start),
            ));
        };
        start_pos[a] = *p;
        if plates[a].is_none() {
            return Err(ScenarioError::at(
                slot.plate_span.clone().unwrap_or_else(|| kitchen.map.span()),
                format!("the map has no {} plate `{}`", slot.name, slot.plate),
            ));
        }
    }
    // Flood the floor from each start: the robot's side (0), the humans' (1).
    let is_floor = |p: Pos| floor.contains(&p);
    let mut side_of: BTreeMap<Pos, usize> = BTreeMap::new();
    for (slot, &start) in start_pos.iter().enumerate() {
        let a = slot.min(1);
        let mut queue = VecDeque::from([start]);
        while let Some(p) = queue.pop_front() {
            if let Some(&other) = side_of.get(&p) {
                if other != a {
                    return Err(ScenarioError::at(
                        kitchen.map.span(),
                        format!(
                            "the robot's and the human's floor are connected (at {p}); separate them with trays or walls"
                        ),
                    ));
                }
                continue;
            }
            side_of.insert(p, a);
            for d in Dir::ALL {
                if let Some(q) = p.step(d).filter(|&q| is_floor(q)) {
                    queue.push_back(q);
                }
            }
        }
    }
    for &p in &floor {
        match side_of.get(&p) {
            Some(&a) => {
                cells[p.y as usize * width + p.x as usize] =
                    Cell::Floor(if a == 0 { Actor::Robot } else { Actor::Human })
            }
            None => {
                let (r, x) = (height - 1 - p.y as usize, p.x as usize);
                let row = &rows[r];
                let base = text_offset(src, &row.span(), row.get_ref());
                let byte = row.get_ref().char_indices().nth(x).map_or(0, |(b, _)| b);
                return Err(ScenarioError::at(
                    base + byte..base + byte + 1,
                    format!("floor cell {p} cannot be reached from either start"),
                ));
            }
        }
    }
    // Each human's own floor: what it can walk to from its start.
    let region = |start: Pos| -> BTreeSet<Pos> {
        let mut seen = BTreeSet::from([start]);
        let mut queue = VecDeque::from([start]);
        while let Some(p) = queue.pop_front() {
            for d in Dir::ALL {
                if let Some(q) = p.step(d).filter(|&q| is_floor(q) && side_of.get(&q) == side_of.get(&start))
                    && seen.insert(q)
                {
                    queue.push_back(q);
                }
            }
        }
        seen
    };
    let regions: Vec<BTreeSet<Pos>> = start_pos.iter().map(|&p| region(p)).collect();
    let plate_from = |a: usize| -> Result<Vec<Pos>, ScenarioError> {
        let given = slots[a].plate_from;
        let name = &slots[a].name;
        let actor = if a == 0 { Actor::Robot } else { Actor::Human };
        let plate = plates[a].expect("checked above");
        let adjacent: Vec<Pos> = Dir::ALL
            .iter()
            .filter_map(|&d| plate.step(d))
            .filter(|&q| {
                q.x < width as u8
                    && q.y < height as u8
                    && cells[q.y as usize * width + q.x as usize] == Cell::Floor(actor)
                    && regions[a].contains(&q)
            })
            .collect();
        let mut out = match given {
            None => adjacent.clone(),
            Some(list) => {
                let mut out = Vec::new();
                for &(x, y) in list.get_ref() {
                    let p = Pos::new(x, y);
                    if !adjacent.contains(&p) {
                        return Err(ScenarioError::at(
                            list.span(),
                            format!("{p} is not the {name}'s floor next to the {name}'s plate at {plate}"),
                        ));
                    }
                    out.push(p);
                }
                out
            }
        };
        out.sort();
        out.dedup();
        if out.is_empty() {
            return Err(ScenarioError::at(
                kitchen.map.span(),
                format!("the {name}'s plate at {plate} cannot be reached"),
            ));
        }
        Ok(out)
    };
    let mut sides = Vec::with_capacity(slots.len());
    for a in 0..slots.len() {
        sides.push(Side { start: start_pos[a], plate: plates[a].expect("checked"), plate_from: plate_from(a)? });
    }
    let mut sides = sides.into_iter();
    let robot_side = sides.next().expect("the robot");
    let human_side = sides.next().expect("a human");
    let layout = Layout {
        width: width as u8,
        height: height as u8,
        cells,
        trays,
        robot: robot_side,
        human: human_side,
        others: sides.collect(),
    };
    // Every robot cell has at most one target; every tray reachable by both.
    for p in layout.floor(Actor::Robot) {
        let ts = layout.targets_from(Actor::Robot, p);
        if ts.len() > 1 {
            let what: Vec<String> = ts.iter().map(|&(_, t)| describe(&layout, t)).collect();
            return Err(ScenarioError::at(
                kitchen.map.span(),
                format!(
                    "the robot at {p} could reach {}; give each robot cell at most one target (for a plate, restrict `robot_plate_from`)",
                    what.join(" and ")
                ),
            ));
        }
    }
    for (i, t) in layout.trays.iter().enumerate() {
        for (a, slot) in slots.iter().enumerate() {
            let actor = if a == 0 { Actor::Robot } else { Actor::Human };
            let reachable = regions[a]
                .iter()
                .any(|&p| layout.targets_from(actor, p).iter().any(|&(_, x)| x == Target::Tray(TrayId(i as u8))));
            if !reachable {
                return Err(ScenarioError::at(
                    kitchen.trays[i].span(),
                    format!("tray `{}` at {} cannot be reached by the {}", t.ingredient, t.pos, slot.name),
                ));
            }
        }
    }
    let mut model = GridModel { layout, move_success: 1.0, interact_success: 1.0 };
    if let Some(r) = robot {
        if let Some(m) = &r.move_ {
            let d = check_distribution(m, &["moved", "stayed"], "move")?;
            model.move_success = d.get("moved").copied().unwrap_or(0.0);
        }
        if let Some(m) = &r.interact {
            let d = check_distribution(m, &["done", "missed"], "interact")?;
            model.interact_success = d.get("done").copied().unwrap_or(0.0);
        }
    }
    Ok(model)
}

fn describe(layout: &Layout, t: Target) -> String {
    match t {
        Target::Tray(id) => format!("the {} tray", layout.trays[id.0 as usize].ingredient),
        Target::Plate => "its plate".to_string(),
    }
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
