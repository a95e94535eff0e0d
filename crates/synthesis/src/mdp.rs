//! The robot as a labelled MDP, generated from a kitchen layout or taken from
//! an explicit scenario.

use layout::{Actor, GridModel, Pose, RobotAction, RobotModel, Scenario};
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
    /// Build the robot MDP of a scenario.
    pub fn from_scenario(s: &Scenario) -> Mdp {
        match &s.robot {
            RobotModel::Grid(g) => Mdp::from_grid(g),
            RobotModel::Explicit(m) => {
                let propositions = m.robot_propositions.clone();
                let states = m
                    .states
                    .iter()
                    .map(|st| MdpState {
                        name: st.name.clone(),
                        label: st
                            .labels
                            .iter()
                            .filter_map(|l| propositions.iter().position(|p| p == l))
                            .fold(0, |acc, i| acc | 1 << i),
                        pose: None,
                        actions: st
                            .actions
                            .iter()
                            .map(|(name, out)| MdpAction {
                                name: name.clone(),
                                grid: None,
                                outcomes: out.iter().map(|&(t, p)| (RobotStateId(t as u32), p)).collect(),
                            })
                            .collect(),
                    })
                    .collect();
                Mdp { propositions, states, initial: RobotStateId(m.initial as u32) }
            }
        }
    }

    /// The MDP of a grid robot: one state per pose, actions per the layout rules.
    pub fn from_grid(g: &GridModel) -> Mdp {
        let layout = &g.layout;
        let propositions = layout.propositions(Actor::Robot);
        let poses = layout.poses(Actor::Robot);
        let index = |p: Pose| RobotStateId(poses.iter().position(|&q| q == p).expect("pose of the layout") as u32);
        let states = poses
            .iter()
            .map(|&pose| {
                let label = pose.reach.map_or(0, |t| {
                    let name = layout.robot_proposition(t);
                    1u64 << propositions.iter().position(|p| *p == name).expect("own proposition")
                });
                let name = match pose.reach {
                    None => pose.pos.to_string(),
                    Some(t) => format!("{} reaching {}", pose.pos, layout.robot_proposition(t)),
                };
                let actions = layout
                    .robot_actions(pose)
                    .into_iter()
                    .map(|a| {
                        let success = match a {
                            RobotAction::Idle => 1.0,
                            RobotAction::Move(_) => g.move_success,
                            RobotAction::Interact => g.interact_success,
                        };
                        let to = index(layout.robot_result(pose, a));
                        let stay = index(pose);
                        let mut outcomes = Vec::new();
                        if to == stay || success >= 1.0 {
                            outcomes.push((to, 1.0));
                        } else if success <= 0.0 {
                            outcomes.push((stay, 1.0));
                        } else {
                            outcomes.push((to, success));
                            outcomes.push((stay, 1.0 - success));
                            outcomes.sort_by_key(|&(s, _)| s);
                        }
                        MdpAction { name: a.name().to_string(), grid: Some(a), outcomes }
                    })
                    .collect();
                MdpState { name, label, pose: Some(pose), actions }
            })
            .collect();
        Mdp { propositions, states, initial: index(Pose::at(layout.robot.start)) }
    }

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
