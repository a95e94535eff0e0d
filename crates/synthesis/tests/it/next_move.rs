//! The NextMove plan's nominal run replayed from the tables alone with the
//! kitchen rules: it is the policy's, with no collision and no violation, and
//! its cycle completes rounds of a robot delivery and a human burger.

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
    let mut q = t.dfa.initial;
    let mut delivering = false;
    let mut human = Pose::at(kitchen.human.start);
    let mut inv = Inventories { human: Inventory::default(), robot: Inventory::default() };
    let steps = plan.prefix.iter().chain(plan.cycle.iter().cycle().take(plan.cycle.len() * cycles));
    let (mut human_burgers, mut robot_deliveries) = (0, 0);
    let (keys, moves) = plan.policy.as_ref().expect("an exact policy").decode().expect("the policy decodes");
    let poses = kitchen.human_poses();
    let mut progress = 0u8;
    for (i, step) in steps.enumerate() {
        // The run is the policy's.
        let pose_index = poses.iter().position(|&p| p == human).unwrap() as u32;
        let key =
            plan.policy.as_ref().expect("an exact policy").key(robot, q, delivering, pose_index, inv.human.0, progress);
        let advised = keys.binary_search(&key).map(|k| moves[k]);
        assert_eq!(advised, Ok(step.human_move), "step {i}: the run follows the policy");
        let action =
            if delivering { delivery.action[robot as usize].expect("delivery action") } else { strategy(robot, q) };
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
        let delivered = delivering && delivery.delivery_states.iter().any(|s| s.0 == next);
        if delivered {
            robot_deliveries += 1;
            q = t.dfa.initial;
            delivering = false;
        } else {
            let letter = t.dfa.letter(|p| {
                robot_reach.is_some_and(|r| kitchen.robot_proposition(r) == p)
                    || pose.reach.is_some_and(|r| kitchen.human_proposition(r) == p)
            });
            q = t.dfa.step(q, letter).expect("dfa edge");
            if t.dfa.accepting.contains(&q) {
                delivering = true;
            } else {
                let g = t.strategy.iter().find(|e| e.robot == next && e.dfa == q).map(|e| e.guarantee);
                assert_eq!(g, Some(synthesis::Guarantee::Winning), "step {i}: left the winning region");
            }
        }
        assert_eq!(step.robot_delivers, delivered, "step {i}");
        assert_eq!(step.dfa, Some(q), "step {i}");
        progress |= u8::from(delivered) | u8::from(ex.human_burger) << 1;
        if progress == 3 {
            progress = 0;
        }
        robot = next;
        human = pose;
    }
    let rounds = plan.cycle.iter().filter(|s| s.human_burger).count();
    assert!(human_burgers >= cycles * rounds && human_burgers <= (cycles + 1) * rounds, "{human_burgers} burgers");
    assert!(robot_deliveries >= cycles * rounds && robot_deliveries <= (cycles + 1) * rounds, "{robot_deliveries}");
}

#[test]
fn next_move_plans_replay_without_violation_and_complete_both_burgers() {
    let mut planned = 0;
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
        if out.tables.kitchen.is_none() {
            // NextMove plans are for kitchens.
            assert!(out.tables.next_move.is_none() && out.tables.next_move_error.is_some(), "{name}");
            continue;
        }
        if out.humans.len() > 1 {
            // Several humans: the bounded rule for several (no policy, no nominal run).
            let plan = out.tables.next_move.as_ref().unwrap();
            let b = plan.bounded.as_ref().unwrap();
            assert_eq!((b.rule.as_str(), b.exact_budget), (tables::BOUNDED_CROWD_RULE, 0), "{name}");
            assert!(plan.policy.is_none() && plan.cycle.is_empty(), "{name}");
            assert_eq!(out.tables.summary.next_move_planner.as_deref(), Some("bounded"), "{name}");
            continue;
        }
        let plan = out.tables.next_move.as_ref().unwrap_or_else(|| panic!("{name}: {:?}", out.tables.next_move_error));
        // The nominal run's cycle completes rounds: as many robot deliveries as human burgers.
        let burgers = plan.cycle.iter().filter(|s| s.human_burger).count();
        assert!(burgers >= 1, "{name}");
        assert_eq!(plan.cycle.iter().filter(|s| s.robot_delivers).count(), burgers, "{name}");
        replay(&out.tables, 5);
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
