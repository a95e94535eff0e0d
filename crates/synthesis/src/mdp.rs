//! The robot as a labelled MDP, generated from a kitchen layout or taken from
//! an explicit scenario (the types are the tables crate's: the game reads
//! them without linking this crate).

use layout::{Actor, GridModel, Pose, RobotAction, RobotModel, Scenario};

pub use tables::mdp::{Mdp, MdpAction, MdpState, RobotStateId};

/// Build the robot MDP of a scenario.
pub fn from_scenario(s: &Scenario) -> Mdp {
    match &s.robot {
        RobotModel::Grid(g) => from_grid(g),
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
