//! The study's rules, table-driven, at the session level (`study-kitchen.md`:
//! "The game, step by step", "Violations and resets").

use std::sync::Arc;

use kitchen::{Condition, Counters, Kitchen, Options, Phase, Session, State, StepOutcome, StepRecord, ViolationRule};
use layout::{Dir, HumanInput, HumanMove, Inventory, Pos, Pose, Target, TrayId};
use synthesis::RobotStateId;

use crate::study;

fn robot_at(k: &Kitchen, pose: Pose) -> RobotStateId {
    let i = k.tables().robot.states.iter().position(|s| s.pose == Some(pose)).expect("robot pose");
    RobotStateId(i as u32)
}

fn start_state(k: &Kitchen) -> State {
    *Session::new(Arc::new(Kitchen::new(k.tables().clone()).unwrap()), Condition::NoAdvice, 0, Options::default())
        .state()
}

fn step(k: &Arc<Kitchen>, c: Condition, opts: Options, state: State, input: HumanInput) -> (Session, StepRecord) {
    let mut s = Session::with_state(k.clone(), c, opts, state);
    match s.step(input) {
        StepOutcome::Stepped(r) => (s, *r),
        StepOutcome::Ignored => panic!("ignored"),
    }
}

fn above(x: u8) -> Pose {
    Pose::at(Pos::new(x, 3))
}

/// A task state where the robot, plain below tray `x`, is about to `interact`.
fn robot_about_to_reach(k: &Kitchen, x: u8) -> (RobotStateId, u32) {
    let r = robot_at(k, Pose::at(Pos::new(x, 1)));
    let t = k.tables();
    let interact = t.robot.states[r.0 as usize].actions.iter().position(|a| a.name == "interact").unwrap() as u32;
    let e = t
        .strategy
        .iter()
        .find(|e| e.robot == r.0 && e.action == interact && e.guarantee == synthesis::Guarantee::Winning)
        .unwrap_or_else(|| panic!("no task state where the robot reaches into tray {x}"));
    (r, e.dfa)
}

#[test]
fn automatic_withdrawal() {
    let k = study();
    let mut st = start_state(&k);
    st.human = Pose { pos: Pos::new(0, 3), reach: Some(Target::Tray(TrayId(0))) };
    for input in [HumanInput::None, HumanInput::Wait, HumanInput::Key(Dir::Right)] {
        let (s, r) = step(&k, Condition::NoAdvice, Options::default(), st, input);
        assert_eq!(r.human_move, HumanMove::Withdraw);
        assert_eq!(s.state().human, Pose::at(Pos::new(0, 3)));
    }
    // Without a reach, no key means no step.
    let mut s = Session::with_state(k.clone(), Condition::NoAdvice, Options::default(), start_state(&k));
    assert_eq!(s.step(HumanInput::None), StepOutcome::Ignored);
    assert_eq!(s.step(HumanInput::Key(Dir::Right)), StepOutcome::Ignored, "(3,4) is not floor");
    assert_eq!(s.state().counters.steps, 0);
}

#[test]
fn ketchup_needs_help_and_the_helper_takes_none() {
    let k = study();
    let fair = k.tables().advice.iter().find(|a| !a.encouraged.is_empty()).unwrap().clone();
    let mut st = start_state(&k);
    st.robot = RobotStateId(fair.robot);
    st.phase = Phase::Task(fair.dfa);
    st.robot_inventory = Inventory(0b00111); // what the strategy took before ketchup
    st.human = above(3);
    let (s, r) = step(&k, Condition::LeastLimiting, Options::default(), st, HumanInput::Key(Dir::Down));
    assert!(!r.collision && !r.violation);
    assert_eq!(r.followed, Some(true));
    assert_eq!(r.robot_inventory, ["patty", "buns", "tomato", "ketchup"]);
    assert!(r.human_inventory.is_empty(), "the helper takes no ketchup");
    assert_eq!(r.valuation, ["ketchup_h"]);
    assert_ne!(s.state().phase, Phase::Task(fair.dfa), "the task progressed");
    // Not helping: the robot keeps waiting, and nothing is taken.
    let (s, r) = step(&k, Condition::LeastLimiting, Options::default(), st, HumanInput::Wait);
    assert_eq!(r.followed, Some(false));
    assert!(!r.robot_inventory.contains(&"ketchup".to_string()));
    assert_eq!(s.state().phase, Phase::Task(fair.dfa));
}

#[test]
fn the_human_takes_ketchup_alone() {
    let k = study();
    let mut st = start_state(&k);
    st.human = above(3);
    let (_, r) = step(&k, Condition::NoAdvice, Options::default(), st, HumanInput::Key(Dir::Down));
    assert_eq!(r.human_inventory, ["ketchup"]);
    assert_eq!(r.valuation, ["ketchup_h"]);
}

#[test]
fn delivery_with_and_without_a_full_inventory() {
    let k = study();
    for (inv, burger) in [(Inventory(0b11111), true), (Inventory(0b01111), false), (Inventory(0), false)] {
        let mut st = start_state(&k);
        st.human_inventory = inv;
        st.counters.human_burgers = 4;
        let (s, r) = step(&k, Condition::NoAdvice, Options::default(), st, HumanInput::Key(Dir::Left));
        assert_eq!(r.human_move, HumanMove::Reach(Dir::Left));
        assert_eq!(r.human_burgers, 4 + u32::from(burger));
        assert_eq!(s.state().human_inventory, if burger { Inventory(0) } else { inv });
    }
}

#[test]
fn collision_at_each_tray_is_a_violation_with_reset() {
    let k = study();
    for x in 0..5u8 {
        let (robot, q) = robot_about_to_reach(&k, x);
        let help = x == 3;
        for c in Condition::ALL {
            let mut st = start_state(&k);
            st.robot = robot;
            st.phase = Phase::Task(q);
            st.human = above(x);
            st.human_inventory = Inventory(0b1);
            st.robot_inventory = Inventory(0b10);
            st.counters = Counters { human_burgers: 2, robot_burgers: 3, ..Counters::default() };
            let (s, r) = step(&k, c, Options::default(), st, HumanInput::Key(Dir::Down));
            assert_eq!(r.collision, !help, "tray {x}");
            // Under NextMove the violation rule is deviation from the plan, checked elsewhere.
            if c != Condition::NextMove {
                assert_eq!(r.violation, !help, "tray {x} {c}");
                if c == Condition::LeastLimiting && !help {
                    assert!(
                        matches!(&r.advice, kitchen::Advice::LeastLimiting { forbidden, .. } if forbidden.len() == 1)
                    );
                    assert_eq!(r.followed, Some(false));
                }
            }
            if r.violation {
                let st = s.state();
                assert!(r.reset);
                assert_eq!(st.human, Pose::at(Pos::new(2, 4)));
                assert_eq!(st.robot, k.tables().robot.initial);
                assert_eq!((st.human_inventory, st.robot_inventory), (Inventory(0), Inventory(0)));
                assert_eq!(st.phase, Phase::Task(k.tables().dfa.initial));
                assert_eq!((st.counters.human_burgers, st.counters.robot_burgers), (2, 3), "burger counts stay");
                assert!(s.view().fading);
            }
        }
    }
}

#[test]
fn violation_rules_per_condition() {
    let k = study();
    let st = start_state(&k);
    let opts = Options::default();
    // NextMove: any deviation from the advised move is a violation (and resets).
    let s = Session::with_state(k.clone(), Condition::NextMove, opts, st);
    let kitchen::Advice::NextMove { human_move } = s.view().advice else { panic!("NextMove shows a move") };
    let (_, r) = step(&k, Condition::NextMove, opts, st, human_move.input());
    assert!(!r.violation && r.followed == Some(true));
    let other = if human_move == HumanMove::Wait { HumanInput::Key(Dir::Down) } else { HumanInput::Wait };
    let (s2, r) = step(&k, Condition::NextMove, opts, st, other);
    assert!(r.violation && r.reset && !r.collision);
    assert_eq!(s2.state().progress, 0, "the round restarts");
    assert_eq!(s2.state().human, st.human, "back to the start");
    // With the collision-only rule, deviating is fine.
    let co = Options { violation: ViolationRule::CollisionOnly, ..opts };
    let (_, r) = step(&k, Condition::NextMove, co, st, other);
    assert!(!r.violation);
    // Without resets a violation is counted but nothing is reset.
    let nr = Options { reset_on_violation: false, ..opts };
    let (s3, r) = step(&k, Condition::NextMove, nr, st, other);
    assert!(r.violation && !r.reset);
    assert_eq!(s3.state().counters.violations, 1);
    assert!(!s3.state().fading, "nothing was reset");
    assert!(matches!(s3.view().advice, kitchen::Advice::NextMove { .. }), "the policy advises from where both are");
    // LeastLimiting and NoAdvice: an allowed move is no violation.
    for c in [Condition::LeastLimiting, Condition::NoAdvice] {
        let (_, r) = step(&k, c, opts, st, HumanInput::Key(Dir::Down));
        assert!(!r.violation, "{c}");
    }
}

#[test]
fn the_robot_delivers_and_restarts_the_task() {
    let k = study();
    let t = k.tables();
    let d = t.delivery.as_ref().unwrap();
    // The robot at (2,0), plain, with everything: its delivery plan interacts with the plate.
    let mut st = start_state(&k);
    st.phase = Phase::Delivering(t.dfa.accepting[0]);
    st.robot = robot_at(&k, Pose::at(Pos::new(2, 0)));
    st.robot_inventory = Inventory(0b11111);
    let (s, r) = step(&k, Condition::NoAdvice, Options::default(), st, HumanInput::Wait);
    assert!(d.delivery_states.contains(&r.robot));
    assert_eq!(r.robot_burgers, 1);
    assert!(r.robot_inventory.is_empty());
    assert_eq!(s.state().phase, Phase::Task(t.dfa.initial));
    assert_eq!(r.dfa, Some(t.dfa.initial));
}

#[test]
fn the_view_shows_what_the_participant_must_see() {
    let k = study();
    let s = Session::new(k.clone(), Condition::LeastLimiting, 1, Options::default());
    let v = s.view();
    assert_eq!((v.robot.pos, v.human.pos), (Pos::new(2, 0), Pos::new(2, 4)));
    assert_eq!(v.robot_next, "up");
    assert!(!v.delivery_marker && !v.fading && !v.delivering && v.arrow.is_none());
    let s = Session::new(k.clone(), Condition::NextMove, 1, Options::default());
    assert!(s.view().arrow.is_some());
    let s = Session::new(k, Condition::NoAdvice, 1, Options::default());
    assert_eq!(s.view().advice, kitchen::Advice::None);
}

#[test]
fn condition_names_parse_and_print() {
    for c in Condition::ALL {
        assert_eq!(c.name().parse::<Condition>().unwrap(), c);
    }
    assert!("LeastLimiting".parse::<Condition>().is_err());
    assert_eq!(Options::default().max_steps(), 300);
}

#[test]
fn step_fast_changes_the_state_exactly_as_step() {
    use kitchen::{Bot, BotKind, Condition, Options, Session, StepOutcome};
    for (name, k) in [("study", study()), ("slippery", crate::slippery()), ("sandwich", crate::sandwich())] {
        for c in Condition::ALL {
            for (seed, bot) in [(1, BotKind::Random), (2, BotKind::Compliance(0.5)), (3, BotKind::Ignorer)] {
                for reset_on_violation in [true, false] {
                    let opts = Options { reset_on_violation, ..Options::default() };
                    let mut a = Session::new(k.clone(), c, seed, opts);
                    let mut b = Session::new(k.clone(), c, seed, opts);
                    let mut bot = Bot::new(bot, seed);
                    for i in 0..400 {
                        let input = bot.choose(&a);
                        let full = a.step(input);
                        let fast = b.step_fast(input);
                        match (full, fast) {
                            (StepOutcome::Ignored, None) => {}
                            (StepOutcome::Stepped(r), Some(f)) => {
                                assert_eq!(
                                    (r.human_move, r.collision, r.violation, r.reset, r.followed),
                                    (f.human_move, f.collision, f.violation, f.reset, f.followed),
                                    "{name} {c} step {i}"
                                );
                                assert_eq!(f.shown, r.advice.is_shown(), "{name} {c} step {i}");
                            }
                            (x, y) => panic!("{name} {c} step {i}: {x:?} vs {y:?}"),
                        }
                        assert_eq!(a.state(), b.state(), "{name} {c} step {i}");
                    }
                }
            }
        }
    }
}
