//! The robot as a labelled MDP, as the tables carry it (the synthesis crate
//! builds it from a kitchen layout or an explicit scenario).

use layout::{Pose, RobotAction};
use serde::{Deserialize, Serialize};

/// A decision state of the robot MDP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct RobotStateId(pub u32);

/// One action of a robot state and its outcome distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdpAction {
    /// Action name (`idle`, `up`, `interact`, or the scenario's name).
    pub name: String,
    /// The grid action, for grid robots.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub grid: Option<RobotAction>,
    /// Successor states with positive probability, sorted by state.
    pub outcomes: Vec<(RobotStateId, f64)>,
}

/// A decision state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdpState {
    /// Readable name (`(2,0)`, `(3,1) reaching ketchup`, or the scenario's name).
    pub name: String,
    /// Robot propositions true here, as bits over [`Mdp::propositions`].
    pub label: u64,
    /// Position and reach, for grid robots.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub pose: Option<Pose>,
    /// Available actions, in a fixed order.
    pub actions: Vec<MdpAction>,
}

/// A labelled MDP: the robot's model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mdp {
    /// Robot propositions; bit `i` of a label is proposition `i`.
    pub propositions: Vec<String>,
    /// Decision states.
    pub states: Vec<MdpState>,
    /// Initial state.
    pub initial: RobotStateId,
}

impl Mdp {
    /// Number of decision states.
    pub fn num_states(&self) -> usize {
        self.states.len()
    }

    /// Total number of actions over all states.
    pub fn num_actions(&self) -> usize {
        self.states.iter().map(|s| s.actions.len()).sum()
    }

    /// The state with the given grid pose.
    pub fn state_of_pose(&self, pose: Pose) -> Option<RobotStateId> {
        self.states.iter().position(|s| s.pose == Some(pose)).map(|i| RobotStateId(i as u32))
    }

    /// The state record.
    pub fn state(&self, s: RobotStateId) -> &MdpState {
        &self.states[s.0 as usize]
    }
}
