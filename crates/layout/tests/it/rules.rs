//! The study kitchen as `study-kitchen.md` describes it, and the shared rules.

use layout::{
    Actor, Cell, Dir, HumanInput, HumanMove, Inventories, Inventory, Pos, Pose, RobotAction, RobotModel, Target,
    TrayId, parse_scenario,
};

fn study() -> layout::Scenario {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml"))
        .unwrap();
    parse_scenario(&src).unwrap()
}

#[test]
fn study_kitchen_matches_the_original() {
    let s = study();
    let k = s.layout().unwrap();
    assert_eq!((k.width, k.height), (5, 5));
    let names: Vec<&str> = k.trays.iter().map(|t| t.ingredient.as_str()).collect();
    assert_eq!(names, ["patty", "buns", "tomato", "ketchup", "lettuce"]);
    for (x, t) in k.trays.iter().enumerate() {
        assert_eq!(t.pos, Pos::new(x as u8, 2));
        assert_eq!(t.needs_help, t.ingredient == "ketchup");
    }
    let mut robot_floor: Vec<Pos> = (0..5).map(|x| Pos::new(x, 1)).collect();
    robot_floor.insert(0, Pos::new(2, 0));
    assert_eq!(k.floor(Actor::Robot), robot_floor);
    let mut human_floor: Vec<Pos> = (0..5).map(|x| Pos::new(x, 3)).collect();
    human_floor.push(Pos::new(2, 4));
    assert_eq!(k.floor(Actor::Human), human_floor);
    assert_eq!(k.cell(Pos::new(1, 0)), Some(Cell::Plate(Actor::Robot)));
    assert_eq!(k.cell(Pos::new(1, 4)), Some(Cell::Plate(Actor::Human)));
    assert_eq!((k.robot.start, k.human.start), (Pos::new(2, 0), Pos::new(2, 4)));
    // 12 robot decision states and 34 actions.
    let poses = k.poses(Actor::Robot);
    assert_eq!(poses.len(), 12);
    let actions: usize = poses.iter().map(|&p| k.robot_actions(p).len()).sum();
    assert_eq!(actions, 34);
    // From (2,0) only up, idle and interact (the plate).
    assert_eq!(
        k.robot_actions(Pose::at(Pos::new(2, 0))),
        [RobotAction::Idle, RobotAction::Move(Dir::Up), RobotAction::Interact]
    );
    assert_eq!(k.robot_target(Pos::new(2, 0)), Some(Target::Plate));
    assert_eq!(k.robot_target(Pos::new(1, 1)), Some(Target::Tray(TrayId(1))));
    assert!(matches!(s.robot, RobotModel::Grid(ref g) if g.move_success == 1.0));
}

#[test]
fn human_moves_reaches_and_withdraws() {
    let s = study();
    let k = s.layout().unwrap();
    let start = Pose::at(k.human.start);
    // Left at (2,4) reaches the plate; right is a wall: no step.
    let (p, m) = k.human_step(start, HumanInput::Key(Dir::Left)).unwrap();
    assert_eq!((p.reach, m), (Some(Target::Plate), HumanMove::Reach(Dir::Left)));
    assert_eq!(k.human_step(start, HumanInput::Key(Dir::Right)), None);
    assert_eq!(k.human_step(start, HumanInput::None), None);
    // Up from (1,3) would be the plate, but the plate is reached only from (2,4).
    assert_eq!(k.human_step(Pose::at(Pos::new(1, 3)), HumanInput::Key(Dir::Up)), None);
    // Down from (3,3) reaches ketchup; any input then withdraws.
    let (p, _) = k.human_step(Pose::at(Pos::new(3, 3)), HumanInput::Key(Dir::Down)).unwrap();
    assert_eq!(p.reach, Some(Target::Tray(TrayId(3))));
    for input in [HumanInput::None, HumanInput::Wait, HumanInput::Key(Dir::Left)] {
        assert_eq!(k.human_step(p, input), Some((Pose::at(Pos::new(3, 3)), HumanMove::Withdraw)));
    }
    assert_eq!(k.human_moves(p).len(), 1);
}

#[test]
fn ketchup_help_collisions_and_burgers() {
    let s = study();
    let k = s.layout().unwrap();
    let empty = Inventories { human: Inventory::default(), robot: Inventory::default() };
    let t = |i| Some(Target::Tray(TrayId(i)));
    // Both at ketchup: the robot takes it, the helping human does not.
    let ex = k.exchange(t(3), t(3), empty);
    assert!(ex.human_helped && ex.robot_takes == Some(TrayId(3)) && ex.human_takes.is_none() && ex.collision.is_none());
    // Robot alone at ketchup takes nothing; human alone takes it.
    assert_eq!(k.exchange(None, t(3), empty).robot_takes, None);
    assert_eq!(k.exchange(t(3), None, empty).human_takes, Some(TrayId(3)));
    // Both at patty: a collision, nobody takes anything.
    let ex = k.exchange(t(0), t(0), empty);
    assert_eq!((ex.collision, ex.human_takes, ex.robot_takes), (Some(TrayId(0)), None, None));
    // A full inventory delivered makes a burger and empties it; a partial one does nothing.
    let full = Inventories { human: k.full_inventory(), robot: Inventory(0b1) };
    let ex = k.exchange(Some(Target::Plate), Some(Target::Plate), full);
    assert!(ex.human_burger && !ex.robot_burger);
    let after = k.apply(&ex, full);
    assert!(after.human.is_empty() && after.robot == Inventory(0b1));
}

#[test]
fn generated_kitchen_of_five_has_the_study_shape() {
    let g = parse_scenario(&layout::generated_kitchen(5)).unwrap();
    let s = study();
    assert_eq!(g.layout().unwrap().cells, s.layout().unwrap().cells);
    for n in 3..=10 {
        let k = parse_scenario(&layout::generated_kitchen(n)).unwrap();
        assert_eq!(k.layout().unwrap().trays.len(), n);
        assert_eq!(k.layout().unwrap().poses(Actor::Robot).len(), 2 * (n + 1));
    }
}
