//! The kitchen grid and its rules: who may stand where, what a key or a robot
//! action does, and what reaching into a tray or plate collects.
//!
//! These rules are the single definition used by the synthesis crate (to build
//! the robot MDP and to plan NextMove advice) and by the kitchen crate (to run
//! sessions). Coordinates are `(x, y)` with `y = 0` at the bottom of the
//! screen: the robot works at the bottom, the human at the top.

use serde::{Deserialize, Serialize};

/// A human of the kitchen, numbered from 0 (shown as 1, 2, ...; the
/// propositions of `HumanId(0)` end in `_h1` when there are several).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct HumanId(pub u32);

impl std::fmt::Display for HumanId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "h{}", self.0 + 1)
    }
}

/// A grid cell, `(x, y)`, with `y = 0` the bottom row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Pos {
    /// Column, from the left.
    pub x: u8,
    /// Row, from the bottom.
    pub y: u8,
}

impl Pos {
    /// The cell at `(x, y)`.
    pub const fn new(x: u8, y: u8) -> Pos {
        Pos { x, y }
    }

    /// The neighbouring cell in direction `d`, if it has non-negative coordinates.
    pub fn step(self, d: Dir) -> Option<Pos> {
        let (x, y) = (self.x, self.y);
        Some(match d {
            Dir::Up => Pos::new(x, y.checked_add(1)?),
            Dir::Down => Pos::new(x, y.checked_sub(1)?),
            Dir::Left => Pos::new(x.checked_sub(1)?, y),
            Dir::Right => Pos::new(x.checked_add(1)?, y),
        })
    }
}

impl std::fmt::Display for Pos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({},{})", self.x, self.y)
    }
}

/// A direction on the grid; `Up` increases `y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dir {
    /// Towards larger `y` (up the screen).
    Up,
    /// Towards smaller `y`.
    Down,
    /// Towards smaller `x`.
    Left,
    /// Towards larger `x`.
    Right,
}

impl Dir {
    /// All four directions in a fixed order (the order of tie-breaking everywhere).
    pub const ALL: [Dir; 4] = [Dir::Up, Dir::Down, Dir::Left, Dir::Right];

    /// Lower-case name (`up`, `down`, `left`, `right`).
    pub fn name(self) -> &'static str {
        match self {
            Dir::Up => "up",
            Dir::Down => "down",
            Dir::Left => "left",
            Dir::Right => "right",
        }
    }
}

/// Index of a tray in [`Layout::trays`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct TrayId(pub u8);

/// One of the two actors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actor {
    /// The robot (player 1).
    Robot,
    /// The human participant (player 2).
    Human,
}

/// What an actor can reach into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// An ingredient tray.
    Tray(TrayId),
    /// The actor's own delivery plate.
    Plate,
}

/// What occupies a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cell {
    /// Nobody can stand or reach here.
    Wall,
    /// Floor of one actor's side.
    Floor(Actor),
    /// An ingredient tray, reachable from neighbouring floor of either side.
    Tray(TrayId),
    /// The delivery plate of an actor.
    Plate(Actor),
}

/// An ingredient tray.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tray {
    /// Ingredient name; the propositions are `<ingredient>_r` and `<ingredient>_h`.
    pub ingredient: String,
    /// Where the tray is.
    pub pos: Pos,
    /// The robot can take from this tray only while the human reaches in at the
    /// same step (ketchup in the study); the helping human takes nothing, and
    /// both reaching in is not a collision.
    pub needs_help: bool,
}

/// One actor's side of the kitchen.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Side {
    /// Start cell (floor).
    pub start: Pos,
    /// Delivery plate.
    pub plate: Pos,
    /// Floor cells from which the plate can be reached, sorted.
    pub plate_from: Vec<Pos>,
}

/// A kitchen: the grid, its trays and both sides.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    /// Number of columns.
    pub width: u8,
    /// Number of rows.
    pub height: u8,
    /// Cells row by row from `y = 0`, `cells[y * width + x]`.
    pub cells: Vec<Cell>,
    /// The trays, in reading order of the scenario's map.
    pub trays: Vec<Tray>,
    /// The robot's side.
    pub robot: Side,
    /// The human's side (human 1's, with several humans).
    pub human: Side,
    /// The sides of humans 2, 3, ... (empty with one human).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub others: Vec<Side>,
}

/// Where an actor is and what it reaches into during the current step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Pose {
    /// The floor cell the actor stands on.
    pub pos: Pos,
    /// What it reaches into at this step, if anything.
    pub reach: Option<Target>,
}

impl Pose {
    /// Standing at `pos`, reaching into nothing.
    pub const fn at(pos: Pos) -> Pose {
        Pose { pos, reach: None }
    }
}

/// A participant's input for one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HumanInput {
    /// An arrow key.
    Key(Dir),
    /// The space bar: wait one step.
    Wait,
    /// No key: only meaningful while reaching, when the human withdraws automatically.
    None,
}

/// What a human step did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HumanMove {
    /// Moved one cell.
    Move(Dir),
    /// Reached into a tray or the plate (pressed towards it).
    Reach(Dir),
    /// Waited (space).
    Wait,
    /// Withdrew from a reach (automatic).
    Withdraw,
}

impl HumanMove {
    /// The key that makes this move, or `None` for the automatic withdrawal.
    pub fn input(self) -> HumanInput {
        match self {
            HumanMove::Move(d) | HumanMove::Reach(d) => HumanInput::Key(d),
            HumanMove::Wait => HumanInput::Wait,
            HumanMove::Withdraw => HumanInput::None,
        }
    }

    /// A short name: `up`, `reach-down`, `wait`, `withdraw`, ...
    pub fn name(self) -> String {
        match self {
            HumanMove::Move(d) => d.name().to_string(),
            HumanMove::Reach(d) => format!("reach-{}", d.name()),
            HumanMove::Wait => "wait".to_string(),
            HumanMove::Withdraw => "withdraw".to_string(),
        }
    }
}

/// A robot action on the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RobotAction {
    /// Stay (and keep reaching in, if interacting).
    Idle,
    /// Move one cell.
    Move(Dir),
    /// Start reaching into the cell's target, or withdraw if already reaching.
    Interact,
}

impl RobotAction {
    /// `idle`, `up`, `down`, `left`, `right` or `interact`.
    pub fn name(self) -> &'static str {
        match self {
            RobotAction::Idle => "idle",
            RobotAction::Move(d) => d.name(),
            RobotAction::Interact => "interact",
        }
    }
}

/// A set of ingredients, one bit per tray.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Inventory(pub u32);

impl Inventory {
    /// Whether the ingredient of `t` is in the set.
    pub fn has(self, t: TrayId) -> bool {
        self.0 >> t.0 & 1 == 1
    }

    /// The set with `t` added.
    pub fn with(self, t: TrayId) -> Inventory {
        Inventory(self.0 | 1 << t.0)
    }

    /// Number of ingredients held.
    pub fn len(self) -> u32 {
        self.0.count_ones()
    }

    /// Whether nothing is held.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// What happened at the trays and plates in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Exchange {
    /// Both reached into this tray at once and it is not a help tray.
    pub collision: Option<TrayId>,
    /// The human took this ingredient.
    pub human_takes: Option<TrayId>,
    /// The robot took this ingredient.
    pub robot_takes: Option<TrayId>,
    /// The human helped the robot at a help tray.
    pub human_helped: bool,
    /// The human delivered a complete burger.
    pub human_burger: bool,
    /// The robot delivered a complete burger.
    pub robot_burger: bool,
}

/// Both inventories after applying an [`Exchange`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inventories {
    /// The human's.
    pub human: Inventory,
    /// The robot's.
    pub robot: Inventory,
}

impl Layout {
    /// The cell at `p`, or `None` outside the grid.
    pub fn cell(&self, p: Pos) -> Option<Cell> {
        if p.x < self.width && p.y < self.height {
            Some(self.cells[p.y as usize * self.width as usize + p.x as usize])
        } else {
            None
        }
    }

    /// The side of `actor`.
    pub fn side(&self, actor: Actor) -> &Side {
        match actor {
            Actor::Robot => &self.robot,
            Actor::Human => &self.human,
        }
    }

    /// All ingredients, one bit per tray.
    pub fn full_inventory(&self) -> Inventory {
        Inventory(if self.trays.len() >= 32 { u32::MAX } else { (1u32 << self.trays.len()) - 1 })
    }

    /// The floor cells of `actor`'s side, in reading order (by `y`, then `x`).
    pub fn floor(&self, actor: Actor) -> Vec<Pos> {
        let mut out = Vec::new();
        for y in 0..self.height {
            for x in 0..self.width {
                if self.cell(Pos::new(x, y)) == Some(Cell::Floor(actor)) {
                    out.push(Pos::new(x, y));
                }
            }
        }
        out
    }

    /// What `actor` standing at `from` reaches by pressing towards `d`, if anything.
    pub fn target_in_dir(&self, actor: Actor, from: Pos, d: Dir) -> Option<Target> {
        let p = from.step(d)?;
        match self.cell(p)? {
            Cell::Tray(t) => Some(Target::Tray(t)),
            Cell::Plate(owner)
                if owner == actor && p == self.side(actor).plate && self.side(actor).plate_from.contains(&from) =>
            {
                Some(Target::Plate)
            }
            _ => None,
        }
    }

    /// The cell `actor` at `from` walks to by moving towards `d`, if it is its floor.
    pub fn move_dest(&self, actor: Actor, from: Pos, d: Dir) -> Option<Pos> {
        let p = from.step(d)?;
        (self.cell(p)? == Cell::Floor(actor)).then_some(p)
    }

    /// The targets `actor` at `from` can reach, with the direction to press.
    pub fn targets_from(&self, actor: Actor, from: Pos) -> Vec<(Dir, Target)> {
        Dir::ALL.iter().filter_map(|&d| self.target_in_dir(actor, from, d).map(|t| (d, t))).collect()
    }

    /// The position of a target for `actor`.
    pub fn target_pos(&self, actor: Actor, t: Target) -> Pos {
        match t {
            Target::Tray(id) => self.trays[id.0 as usize].pos,
            Target::Plate => self.side(actor).plate,
        }
    }

    /// The human's step: what `input` does from `pose`. `None` when the input
    /// does nothing (a key into a wall, or no key while not reaching): the game
    /// then does not advance.
    ///
    /// A reach lasts one step: from a reaching pose every input, including no
    /// key, withdraws.
    pub fn human_step(&self, pose: Pose, input: HumanInput) -> Option<(Pose, HumanMove)> {
        self.human_step_of(HumanId(0), pose, input)
    }

    /// The trays the human would reach into with one key press from `pose`.
    pub fn trays_one_key_away(&self, pose: Pose) -> Vec<TrayId> {
        self.trays_one_key_away_of(HumanId(0), pose)
    }

    /// Every step the human can take from `pose`, in a fixed order
    /// (up, down, left, right, wait; or just the withdrawal).
    pub fn human_moves(&self, pose: Pose) -> Vec<(Pose, HumanMove)> {
        self.human_moves_of(HumanId(0), pose)
    }

    /// The robot's interaction target at `pos` (its unique reachable target).
    pub fn robot_target(&self, pos: Pos) -> Option<Target> {
        self.targets_from(Actor::Robot, pos).first().map(|&(_, t)| t)
    }

    /// The robot's actions from `pose`, in a fixed order: `idle`, moves (up,
    /// down, left, right), `interact`. While reaching: `idle`, `interact`.
    pub fn robot_actions(&self, pose: Pose) -> Vec<RobotAction> {
        let mut out = vec![RobotAction::Idle];
        if pose.reach.is_none() {
            for d in Dir::ALL {
                if self.move_dest(Actor::Robot, pose.pos, d).is_some() {
                    out.push(RobotAction::Move(d));
                }
            }
            if self.robot_target(pose.pos).is_some() {
                out.push(RobotAction::Interact);
            }
        } else {
            out.push(RobotAction::Interact);
        }
        out
    }

    /// Where a robot action leads when it succeeds (a failed action leaves the pose unchanged).
    pub fn robot_result(&self, pose: Pose, a: RobotAction) -> Pose {
        match a {
            RobotAction::Idle => pose,
            RobotAction::Move(d) => self.move_dest(Actor::Robot, pose.pos, d).map_or(pose, Pose::at),
            RobotAction::Interact => match pose.reach {
                Some(_) => Pose::at(pose.pos),
                None => Pose { pos: pose.pos, reach: self.robot_target(pose.pos) },
            },
        }
    }

    /// The exchange at trays and plates when, in the same step, the human
    /// reaches into `human` and the robot into `robot`, holding `inv`.
    pub fn exchange(&self, human: Option<Target>, robot: Option<Target>, inv: Inventories) -> Exchange {
        let mut ex = Exchange::default();
        let full = self.full_inventory();
        let both = match (human, robot) {
            (Some(Target::Tray(a)), Some(Target::Tray(b))) if a == b => Some(a),
            _ => None,
        };
        if let Some(t) = both {
            if self.trays[t.0 as usize].needs_help {
                ex.human_helped = true;
                ex.robot_takes = Some(t);
            } else {
                ex.collision = Some(t);
            }
            return ex;
        }
        match human {
            Some(Target::Tray(t)) => ex.human_takes = Some(t),
            Some(Target::Plate) => ex.human_burger = inv.human == full,
            None => {}
        }
        match robot {
            Some(Target::Tray(t)) if !self.trays[t.0 as usize].needs_help => ex.robot_takes = Some(t),
            Some(Target::Plate) => ex.robot_burger = inv.robot == full,
            _ => {}
        }
        ex
    }

    /// The inventories after `ex`: ingredients taken are added, a delivered burger empties the deliverer's.
    pub fn apply(&self, ex: &Exchange, inv: Inventories) -> Inventories {
        let mut out = inv;
        if let Some(t) = ex.human_takes {
            out.human = out.human.with(t);
        }
        if let Some(t) = ex.robot_takes {
            out.robot = out.robot.with(t);
        }
        if ex.human_burger {
            out.human = Inventory::default();
        }
        if ex.robot_burger {
            out.robot = Inventory::default();
        }
        out
    }

    /// The human proposition index (position in [`Layout::trays`]) true for a reach, if any.
    pub fn reach_tray(reach: Option<Target>) -> Option<TrayId> {
        match reach {
            Some(Target::Tray(t)) => Some(t),
            _ => None,
        }
    }

    /// Name of the robot proposition for a reach: `<ingredient>_r` or `delivery_r`.
    pub fn robot_proposition(&self, t: Target) -> String {
        match t {
            Target::Tray(id) => format!("{}_r", self.trays[id.0 as usize].ingredient),
            Target::Plate => "delivery_r".to_string(),
        }
    }

    /// Name of the (first) human's proposition for a reach: `<ingredient>_h`
    /// or `delivery_h` (`_h1` with several humans).
    pub fn human_proposition(&self, t: Target) -> String {
        self.human_proposition_of(HumanId(0), t)
    }

    /// Every proposition an actor owns, in tray order then the plate (with
    /// several humans: human 1's, then human 2's, ...).
    pub fn propositions(&self, actor: Actor) -> Vec<String> {
        if actor == Actor::Human {
            return self.humans().flat_map(|i| self.human_propositions_of(i)).collect();
        }
        let mut out: Vec<String> = (0..self.trays.len())
            .map(|i| {
                let t = Target::Tray(TrayId(i as u8));
                match actor {
                    Actor::Robot => self.robot_proposition(t),
                    Actor::Human => self.human_proposition(t),
                }
            })
            .collect();
        out.push(match actor {
            Actor::Robot => self.robot_proposition(Target::Plate),
            Actor::Human => self.human_proposition(Target::Plate),
        });
        out
    }

    /// The human's poses: every floor cell, standing or reaching each target reachable from it.
    pub fn human_poses(&self) -> Vec<Pose> {
        self.poses(Actor::Human)
    }

    /// An actor's poses in a fixed order: per floor cell, standing, then each reachable target.
    pub fn poses(&self, actor: Actor) -> Vec<Pose> {
        let mut out = Vec::new();
        for p in self.floor(actor) {
            out.push(Pose::at(p));
            let mut ts: Vec<Target> = match actor {
                Actor::Human => self.targets_from(actor, p).into_iter().map(|(_, t)| t).collect(),
                Actor::Robot => self.robot_target(p).into_iter().collect(),
            };
            ts.sort();
            ts.dedup();
            out.extend(ts.into_iter().map(|t| Pose { pos: p, reach: Some(t) }));
        }
        out
    }
}
