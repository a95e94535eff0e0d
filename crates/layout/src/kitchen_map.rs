//! Kitchen maps: the `[kitchen]` table of a scenario (the map, the trays,
//! the actors' start cells and plates, the robot's outcome probabilities)
//! read into a checked [`Layout`]: every symbol known, every tray placed
//! once, the robot's and the humans' floors apart, every plate and tray
//! reachable, at most one target per robot cell.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::ops::Range;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::grid::{Actor, Cell, Dir, Layout, Pos, Side, Target, Tray, TrayId};
use crate::source::{Num, ScenarioError, check_distribution, check_name, text_offset};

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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawKitchen {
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
pub(crate) struct RawRobot {
    #[serde(rename = "move")]
    move_: Option<Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>>,
    interact: Option<Spanned<BTreeMap<Spanned<String>, Spanned<Num>>>>,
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

pub(crate) fn parse_kitchen(
    src: &str,
    k: &Spanned<RawKitchen>,
    robot: Option<&RawRobot>,
) -> Result<GridModel, ScenarioError> {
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
    let tray_by_symbol = tray_symbols(k, &slots)?;
    let map = read_map(src, kitchen, &slots, &tray_by_symbol, (width, height))?;
    let (trays, start_pos, plates) = placed(kitchen, &slots, map.trays, map.starts, map.plates)?;
    let mut cells = map.cells;
    let side_of = split_floor(src, kitchen, &map.floor, &start_pos, &mut cells, (width, height))?;
    let regions: Vec<BTreeSet<Pos>> = start_pos.iter().map(|&p| region(&map.floor, &side_of, p)).collect();
    let mut sides = Vec::with_capacity(slots.len());
    for a in 0..slots.len() {
        let plate_from = plate_cells(kitchen, &slots[a], a, plates[a], &cells, &regions[a], (width, height))?;
        sides.push(Side { start: start_pos[a], plate: plates[a], plate_from });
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
    check_reach(kitchen, &slots, &layout, &regions)?;
    robot_outcomes(layout, robot)
}

/// The trays by map symbol: each symbol one character, not reserved, used
/// once; each ingredient a name, not `delivery`, used once; at most 24.
fn tray_symbols(k: &Spanned<RawKitchen>, slots: &[Slot<'_>]) -> Result<BTreeMap<char, usize>, ScenarioError> {
    let kitchen = k.get_ref();
    let actor_symbol = |c: char| slots.iter().any(|s| s.start == c || s.plate == c);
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
    Ok(tray_by_symbol)
}

/// What the map says cell by cell (floor sides are assigned later).
struct MapCells {
    cells: Vec<Cell>,
    trays: Vec<Option<Tray>>,
    starts: Vec<Option<(Pos, Range<usize>)>>,
    plates: Vec<Option<Pos>>,
    floor: Vec<Pos>,
}

/// Read the map, top row first: walls, floor, start cells, plates and
/// trays, each symbol known and each start, plate and tray at most once.
fn read_map(
    src: &str,
    kitchen: &RawKitchen,
    slots: &[Slot<'_>],
    tray_by_symbol: &BTreeMap<char, usize>,
    (width, height): (usize, usize),
) -> Result<MapCells, ScenarioError> {
    let rows = kitchen.map.get_ref();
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
    Ok(MapCells { cells, trays, starts, plates, floor })
}

/// Every tray, start and plate on the map: the trays in order, each
/// actor's start cell and plate.
type Placed = (Vec<Tray>, Vec<Pos>, Vec<Pos>);

fn placed(
    kitchen: &RawKitchen,
    slots: &[Slot<'_>],
    trays: Vec<Option<Tray>>,
    starts: Vec<Option<(Pos, Range<usize>)>>,
    plates: Vec<Option<Pos>>,
) -> Result<Placed, ScenarioError> {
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
    Ok((trays, start_pos, plates.into_iter().map(|p| p.expect("checked above")).collect()))
}

/// Flood the floor from each start: the robot's side (0), the humans' (1);
/// the two must not touch and every floor cell belongs to one. Sets the
/// floor cells' sides in `cells`.
fn split_floor(
    src: &str,
    kitchen: &RawKitchen,
    floor: &[Pos],
    start_pos: &[Pos],
    cells: &mut [Cell],
    (width, height): (usize, usize),
) -> Result<BTreeMap<Pos, usize>, ScenarioError> {
    let rows = kitchen.map.get_ref();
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
    for &p in floor {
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
    Ok(side_of)
}

/// What an actor can walk to from `start` on its own side of the floor.
fn region(floor: &[Pos], side_of: &BTreeMap<Pos, usize>, start: Pos) -> BTreeSet<Pos> {
    let is_floor = |p: Pos| floor.contains(&p);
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
}

/// The cells from which actor `a` reaches its plate: the given ones, each
/// its own floor next to the plate, or every such cell; at least one.
fn plate_cells(
    kitchen: &RawKitchen,
    slot: &Slot<'_>,
    a: usize,
    plate: Pos,
    cells: &[Cell],
    region: &BTreeSet<Pos>,
    (width, height): (usize, usize),
) -> Result<Vec<Pos>, ScenarioError> {
    let given = slot.plate_from;
    let name = &slot.name;
    let actor = if a == 0 { Actor::Robot } else { Actor::Human };
    let adjacent: Vec<Pos> = Dir::ALL
        .iter()
        .filter_map(|&d| plate.step(d))
        .filter(|&q| {
            q.x < width as u8
                && q.y < height as u8
                && cells[q.y as usize * width + q.x as usize] == Cell::Floor(actor)
                && region.contains(&q)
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
        return Err(ScenarioError::at(kitchen.map.span(), format!("the {name}'s plate at {plate} cannot be reached")));
    }
    Ok(out)
}

/// Every robot cell has at most one target; every tray is reachable by
/// every actor.
fn check_reach(
    kitchen: &RawKitchen,
    slots: &[Slot<'_>],
    layout: &Layout,
    regions: &[BTreeSet<Pos>],
) -> Result<(), ScenarioError> {
    for p in layout.floor(Actor::Robot) {
        let ts = layout.targets_from(Actor::Robot, p);
        if ts.len() > 1 {
            let what: Vec<String> = ts.iter().map(|&(_, t)| describe(layout, t)).collect();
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
    Ok(())
}

/// The kitchen with the robot's outcome probabilities (`[robot]`; certain
/// outcomes without it).
fn robot_outcomes(layout: Layout, robot: Option<&RawRobot>) -> Result<GridModel, ScenarioError> {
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
