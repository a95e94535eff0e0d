//! Several humans in one kitchen: each with its own start cell, plate and
//! inventory, all stepping in lockstep with each other and the robot.
//!
//! The rules extend the one-human rules of `grid.rs` and reduce to them for
//! one human (the tests check this on every pose and target):
//! - a human walks only onto human floor that no other human stands on at
//!   the start of the step and that no other human enters in the same step;
//!   a blocked human stays where it is (both stay, when two try the same
//!   cell), so the outcome never depends on who is listed first;
//! - every human may reach into any tray, and only into its own plate;
//! - the robot at a help tray takes the ingredient when at least one human
//!   reaches in; those humans helped and take nothing;
//! - the robot at any other tray collides with every human reaching in, and
//!   neither side takes anything there; other humans' reaches still count;
//! - two humans reaching into one tray both take from it (the task may
//!   forbid that, as `burger-duo` does for its lettuce).

use crate::grid::{Actor, Cell, Dir, HumanId, HumanInput, HumanMove, Inventory, Layout, Pose, Side, Target, TrayId};

/// One human's part of a lockstep step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stepped {
    /// The pose after the step.
    pub pose: Pose,
    /// What the human did (a blocked move is a `Wait`).
    pub human_move: HumanMove,
    /// The direction of a move another human blocked.
    pub blocked: Option<Dir>,
}

/// What happened at the trays and plates in one step with several humans.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HumansExchange {
    /// Per human: it reached into the robot's (non-help) tray.
    pub collision: Vec<Option<TrayId>>,
    /// Per human: the ingredient it took.
    pub takes: Vec<Option<TrayId>>,
    /// Per human: it helped the robot at a help tray.
    pub helped: Vec<bool>,
    /// Per human: it delivered a complete burger.
    pub burger: Vec<bool>,
    /// The robot took this ingredient.
    pub robot_takes: Option<TrayId>,
    /// The robot delivered a complete burger.
    pub robot_burger: bool,
}

impl HumansExchange {
    /// Whether any human collided with the robot.
    pub fn any_collision(&self) -> bool {
        self.collision.iter().any(Option::is_some)
    }
}

impl Layout {
    /// Number of humans.
    pub fn num_humans(&self) -> usize {
        1 + self.others.len()
    }

    /// The humans, in order.
    pub fn humans(&self) -> impl Iterator<Item = HumanId> + use<> {
        (0..self.num_humans() as u32).map(HumanId)
    }

    /// Human `i`'s side (start, plate, plate cells).
    pub fn human_side(&self, i: HumanId) -> &Side {
        if i.0 == 0 { &self.human } else { &self.others[i.0 as usize - 1] }
    }

    /// What human `i` at `from` reaches by pressing towards `d`: any tray, or its own plate.
    pub fn human_target_in_dir(&self, i: HumanId, from: crate::grid::Pos, d: Dir) -> Option<Target> {
        let p = from.step(d)?;
        let side = self.human_side(i);
        match self.cell(p)? {
            Cell::Tray(t) => Some(Target::Tray(t)),
            Cell::Plate(Actor::Human) if p == side.plate && side.plate_from.contains(&from) => Some(Target::Plate),
            _ => None,
        }
    }

    /// The position of target `t` for human `i`.
    pub fn human_target_pos(&self, i: HumanId, t: Target) -> crate::grid::Pos {
        match t {
            Target::Tray(id) => self.trays[id.0 as usize].pos,
            Target::Plate => self.human_side(i).plate,
        }
    }

    /// Human `i`'s step on its own (no other human in the way): as
    /// [`Layout::human_step`], with its own plate.
    pub fn human_step_of(&self, i: HumanId, pose: Pose, input: HumanInput) -> Option<(Pose, HumanMove)> {
        if pose.reach.is_some() {
            return Some((Pose::at(pose.pos), HumanMove::Withdraw));
        }
        match input {
            HumanInput::None => None,
            HumanInput::Wait => Some((pose, HumanMove::Wait)),
            HumanInput::Key(d) => {
                if let Some(p) = self.move_dest(Actor::Human, pose.pos, d) {
                    Some((Pose::at(p), HumanMove::Move(d)))
                } else {
                    let t = self.human_target_in_dir(i, pose.pos, d)?;
                    Some((Pose { pos: pose.pos, reach: Some(t) }, HumanMove::Reach(d)))
                }
            }
        }
    }

    /// The trays human `i` would reach into with one key press from `pose`
    /// (none while it reaches: its next step is the withdrawal), in tray order.
    pub fn trays_one_key_away_of(&self, i: HumanId, pose: Pose) -> Vec<TrayId> {
        let mut out: Vec<TrayId> = Dir::ALL
            .into_iter()
            .filter_map(|d| self.human_step_of(i, pose, HumanInput::Key(d)))
            .filter_map(|(p, _)| Layout::reach_tray(p.reach))
            .collect();
        out.sort();
        out.dedup();
        out
    }

    /// Every step human `i` can take from `pose` on its own, in the order of
    /// [`Layout::human_moves`].
    pub fn human_moves_of(&self, i: HumanId, pose: Pose) -> Vec<(Pose, HumanMove)> {
        if pose.reach.is_some() {
            return vec![(Pose::at(pose.pos), HumanMove::Withdraw)];
        }
        let mut out: Vec<_> =
            Dir::ALL.iter().filter_map(|&d| self.human_step_of(i, pose, HumanInput::Key(d))).collect();
        out.push((pose, HumanMove::Wait));
        out
    }

    /// Every human's step at once (`poses[i]`, `inputs[i]` are human `i`'s):
    /// `None` for a human whose input does nothing (see [`Layout::human_step`]).
    /// A move into a cell another human stands on, or that another human
    /// moves into in this step, is blocked: the human waits where it is.
    pub fn humans_step(&self, poses: &[Pose], inputs: &[HumanInput]) -> Vec<Option<Stepped>> {
        let own: Vec<Option<(Pose, HumanMove)>> = poses
            .iter()
            .zip(inputs)
            .enumerate()
            .map(|(i, (&p, &inp))| self.human_step_of(HumanId(i as u32), p, inp))
            .collect();
        let dest = |j: usize| match own[j] {
            Some((p, HumanMove::Move(_))) => Some(p.pos),
            _ => None,
        };
        (0..poses.len())
            .map(|i| {
                let (pose, mv) = own[i]?;
                let HumanMove::Move(d) = mv else {
                    return Some(Stepped { pose, human_move: mv, blocked: None });
                };
                let taken = (0..poses.len()).any(|j| j != i && (poses[j].pos == pose.pos || dest(j) == Some(pose.pos)));
                Some(if taken {
                    Stepped { pose: poses[i], human_move: HumanMove::Wait, blocked: Some(d) }
                } else {
                    Stepped { pose, human_move: mv, blocked: None }
                })
            })
            .collect()
    }

    /// The exchange at trays and plates when, in one step, human `i` reaches
    /// into `humans[i]` holding `inv[i]`, and the robot into `robot` holding `robot_inv`.
    pub fn humans_exchange(
        &self,
        humans: &[Option<Target>],
        robot: Option<Target>,
        inv: &[Inventory],
        robot_inv: Inventory,
    ) -> HumansExchange {
        let k = humans.len();
        let full = self.full_inventory();
        let mut ex = HumansExchange {
            collision: vec![None; k],
            takes: vec![None; k],
            helped: vec![false; k],
            burger: vec![false; k],
            robot_takes: None,
            robot_burger: false,
        };
        let robot_tray = match robot {
            Some(Target::Tray(t)) => Some(t),
            _ => None,
        };
        for (i, h) in humans.iter().enumerate() {
            match *h {
                Some(Target::Tray(t)) if Some(t) == robot_tray => {
                    if self.trays[t.0 as usize].needs_help {
                        ex.helped[i] = true;
                    } else {
                        ex.collision[i] = Some(t);
                    }
                }
                Some(Target::Tray(t)) => ex.takes[i] = Some(t),
                Some(Target::Plate) => ex.burger[i] = inv[i] == full,
                None => {}
            }
        }
        match robot {
            Some(Target::Tray(t)) => {
                let takes = if self.trays[t.0 as usize].needs_help {
                    ex.helped.iter().any(|&h| h)
                } else {
                    !ex.any_collision()
                };
                ex.robot_takes = takes.then_some(t);
            }
            Some(Target::Plate) => ex.robot_burger = robot_inv == full,
            None => {}
        }
        ex
    }

    /// The inventories after `ex` (humans', then the robot's).
    pub fn humans_apply(
        &self,
        ex: &HumansExchange,
        inv: &[Inventory],
        robot: Inventory,
    ) -> (Vec<Inventory>, Inventory) {
        let mut out = inv.to_vec();
        for (i, o) in out.iter_mut().enumerate() {
            if let Some(t) = ex.takes[i] {
                *o = o.with(t);
            }
            if ex.burger[i] {
                *o = Inventory::default();
            }
        }
        let mut r = robot;
        if let Some(t) = ex.robot_takes {
            r = r.with(t);
        }
        if ex.robot_burger {
            r = Inventory::default();
        }
        (out, r)
    }

    /// Name of human `i`'s proposition for a reach: `<ingredient>_h` with
    /// one human, `<ingredient>_h<i+1>` with several (`delivery_h...` for the plate).
    pub fn human_proposition_of(&self, i: HumanId, t: Target) -> String {
        let base = match t {
            Target::Tray(id) => format!("{}_h", self.trays[id.0 as usize].ingredient),
            Target::Plate => "delivery_h".to_string(),
        };
        if self.num_humans() == 1 { base } else { format!("{base}{}", i.0 + 1) }
    }

    /// Human `i`'s propositions, in tray order then the plate.
    pub fn human_propositions_of(&self, i: HumanId) -> Vec<String> {
        let mut out: Vec<String> =
            (0..self.trays.len()).map(|t| self.human_proposition_of(i, Target::Tray(TrayId(t as u8)))).collect();
        out.push(self.human_proposition_of(i, Target::Plate));
        out
    }
}
