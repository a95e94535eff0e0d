//! The step core that [`crate::Session`] and [`crate::CrowdSession`] share:
//! the robot's move with chance resolved, the task automaton after a step
//! (delivery, acceptance, the restart of a task that can no longer be won),
//! the reset to the start, and the names a record carries. Each session
//! keeps only what differs: how its humans move, which advice they see and
//! how a violation is judged.

use layout::{Inventory, Pose, TrayId};
use tables::RobotStateId;

use crate::kitchen::{Kitchen, NONE};
use crate::state::Phase;

/// The robot's half of one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RobotStep {
    /// The robot state the step started in.
    pub(crate) from: RobotStateId,
    /// The action it took there.
    pub(crate) action: u32,
    /// The state chance resolved it to.
    pub(crate) next: RobotStateId,
    /// That state's pose.
    pub(crate) pose: Pose,
}

/// The task automaton after one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Advance {
    /// The robot's phase for the next step.
    pub(crate) phase: Phase,
    /// The DFA state the step's letter led to (the record's `dfa`), before
    /// a delivery or a restart.
    pub(crate) dfa: u32,
    /// The robot delivered its burger in this step.
    pub(crate) delivered: bool,
    /// The task could no longer be won and started again.
    pub(crate) restarted: bool,
}

impl Kitchen {
    /// The phase a session (and every reset) starts in.
    pub(crate) fn start_phase(&self) -> Phase {
        Phase::Task(self.tables.dfa.initial)
    }

    /// The robot's move from `robot` in `phase`: the strategy's (or the
    /// delivery plan's) action, its outcome drawn with `rng`.
    pub(crate) fn robot_step(&self, robot: RobotStateId, phase: Phase, rng: &mut u64) -> RobotStep {
        let action = self.robot_action(robot, phase);
        let next = self.robot_outcome(robot, action, rng);
        RobotStep { from: robot, action, next, pose: self.robot_pose(next) }
    }

    /// The task automaton after a step that read `letter` and moved the
    /// robot to `next`: a task that reaches acceptance turns to delivering,
    /// a delivery that arrives starts a new task, and a task that can no
    /// longer be won restarts (which only happens without resets).
    pub(crate) fn advance(&self, phase: Phase, next: RobotStateId, letter: u64) -> Advance {
        let dfa = &self.tables.dfa;
        let delivered = matches!(phase, Phase::Delivering(_)) && self.delivering[next.0 as usize];
        let mut phase = match phase {
            Phase::Task(q) => {
                let q2 = dfa.step(q, letter).unwrap_or(q);
                if dfa.accepting.contains(&q2) { Phase::Delivering(q2) } else { Phase::Task(q2) }
            }
            Phase::Delivering(_) if delivered => Phase::Task(dfa.initial),
            Phase::Delivering(q) => Phase::Delivering(dfa.step(q, letter).unwrap_or(q)),
        };
        let (Phase::Task(q2) | Phase::Delivering(q2)) = phase;
        let restarted =
            matches!(phase, Phase::Task(q) if self.strategy[next.0 as usize * self.nq + q as usize] == NONE);
        if restarted {
            phase = self.start_phase();
        }
        Advance { phase, dfa: q2, delivered, restarted }
    }

    /// The name of `action` at robot state `robot` (a record's `robot_move`).
    pub(crate) fn action_name(&self, robot: RobotStateId, action: u32) -> String {
        self.tables.robot.states[robot.0 as usize].actions[action as usize].name.clone()
    }

    /// The ingredients of `inv`, in tray order.
    pub(crate) fn names(&self, inv: Inventory) -> Vec<String> {
        let layout = self.layout();
        (0..layout.trays.len())
            .filter(|&i| inv.has(TrayId(i as u8)))
            .map(|i| layout.trays[i].ingredient.clone())
            .collect()
    }
}
