//! The NextMove plan replayed from the tables alone with the kitchen rules:
//! no collision, no violation, and each cycle completes the robot's task and
//! delivery and one human burger.

use layout::{Inventories, Inventory, Pose, parse_scenario};
use synthesis::{Options, Tables, synthesize};

use crate::shipped;

fn replay(t: &Tables, cycles: usize) {
    let kitchen = &t.kitchen.as_ref().expect("grid scenario").layout;
    let plan = t.next_move.as_ref().expect("a plan");
    let delivery = t.delivery.as_ref().expect("a delivery plan");
    let strategy = |robot: u32, q: u32| {
        t.strategy.iter().find(|e| e.robot == robot && e.dfa == q).map(|e| e.action).expect("strategy entry")
    };
    let mut robot = t.robot.initial.0;
    let mut q = Some(t.dfa.initial);
    let mut human = Pose::at(kitchen.human.start);
    let mut inv = Inventories { human: Inventory::default(), robot: Inventory::default() };
    let steps = plan.prefix.iter().chain(plan.cycle.iter().cycle().take(plan.cycle.len() * cycles));
    let (mut human_burgers, mut robot_deliveries) = (0, 0);
    for (i, step) in steps.enumerate() {
        let action = match q {
            Some(q) => strategy(robot, q),
            None => delivery.action[robot as usize].expect("delivery action"),
        };
        let outcomes = &t.robot.states[robot as usize].actions[action as usize].outcomes;
        let next = outcomes.iter().copied().reduce(|a, b| if b.1 > a.1 { b } else { a }).unwrap().0.0;
        let (pose, mv) = kitchen.human_step(human, step.human_move.input()).expect("the advised move is possible");
        assert_eq!(mv, step.human_move, "step {i}");
        assert_eq!(pose, step.human, "step {i}");
        assert_eq!(next, step.robot.0, "step {i}");
        let robot_reach = t.robot.states[next as usize].pose.and_then(|p| p.reach);
        let ex = kitchen.exchange(pose.reach, robot_reach, inv);
        assert!(ex.collision.is_none(), "step {i}: collision");
        inv = kitchen.apply(&ex, inv);
        human_burgers += usize::from(ex.human_burger);
        match q {
            Some(cur) => {
                let letter = t.dfa.letter(|p| {
                    t.robot.states[next as usize]
                        .pose
                        .and_then(|x| x.reach)
                        .is_some_and(|r| kitchen.robot_proposition(r) == p)
                        || pose.reach.is_some_and(|r| kitchen.human_proposition(r) == p)
                });
                let q2 = t.dfa.step(cur, letter).expect("dfa edge");
                assert_eq!(Some(q2), step.dfa, "step {i}");
                let advised = t.strategy.iter().find(|e| e.robot == next && e.dfa == q2);
                if t.dfa.accepting.contains(&q2) {
                    q = None;
                } else {
                    let g = advised.map(|e| e.guarantee);
                    assert_eq!(g, Some(synthesis::Guarantee::Winning), "step {i}: left the winning region");
                    q = Some(q2);
                }
            }
            None => {
                if delivery.delivery_states.iter().any(|s| s.0 == next) {
                    robot_deliveries += 1;
                    q = Some(t.dfa.initial);
                    assert!(step.robot_delivers, "step {i}");
                }
            }
        }
        robot = next;
        human = pose;
    }
    assert!(human_burgers >= cycles && human_burgers <= cycles + 1, "{human_burgers} burgers in {cycles} cycles");
    assert!(robot_deliveries >= cycles && robot_deliveries <= cycles + 1, "{robot_deliveries} deliveries");
}

#[test]
fn next_move_plans_replay_without_violation_and_complete_both_burgers() {
    let mut planned = 0;
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
        if out.tables.kitchen.is_none() {
            assert!(out.tables.next_move.is_none(), "{name}");
            continue;
        }
        let plan = out.tables.next_move.as_ref().unwrap_or_else(|| panic!("{name}: {:?}", out.tables.next_move_error));
        // Each cycle has exactly one robot delivery and one human burger.
        assert_eq!(plan.cycle.iter().filter(|s| s.robot_delivers).count(), 1, "{name}");
        assert_eq!(plan.cycle.iter().filter(|s| s.human_burger).count(), 1, "{name}");
        if !plan.nominal {
            replay(&out.tables, 5);
        }
        planned += 1;
    }
    assert!(planned >= 3);
}

#[test]
fn study_next_move_cycle_is_24_steps_like_the_original() {
    let src = std::fs::read_to_string(crate::scenario_path("burger-study.toml")).unwrap();
    let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
    assert_eq!(out.tables.summary.next_move_cycle_steps, Some(24));
}
