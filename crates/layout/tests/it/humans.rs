//! Several humans: the scenario format (a `humans` table) with its errors,
//! the lockstep rules (blocking), and the exchange, which for one human is
//! exactly the one-human rule.

use layout::{Dir, HumanId, HumanInput, HumanMove, Inventories, Inventory, Pos, Pose, Target, TrayId, parse_scenario};

const DUO: &str = r##"
id = "duo"
formula = "F salt_r"
[kitchen]
map = ["hH.Ii", ".....", "#SPK#", ".....", "#rR##"]
trays = [{ symbol = "S", ingredient = "salt" }, { symbol = "P", ingredient = "pepper" },
         { symbol = "K", ingredient = "ketchup", needs_help = true }]
robot_plate_from = [[2, 0]]
humans = [{ start = "H", plate = "h" }, { start = "I", plate = "i", plate_from = [[3, 4]] }]
"##;

fn duo() -> layout::Layout {
    parse_scenario(DUO).unwrap().layout().unwrap().clone()
}

fn err(src: &str) -> (usize, usize, String) {
    let e = parse_scenario(src).expect_err("must be rejected");
    let (l, c) = e.line_column(src);
    (l, c, e.message)
}

#[test]
fn a_humans_table_gives_each_human_a_start_a_plate_and_numbered_propositions() {
    let l = duo();
    assert_eq!(l.num_humans(), 2);
    assert_eq!(l.human_side(HumanId(0)).start, Pos::new(1, 4));
    assert_eq!(l.human_side(HumanId(1)).start, Pos::new(3, 4));
    assert_eq!(l.human_side(HumanId(1)).plate, Pos::new(4, 4));
    assert_eq!(l.human_side(HumanId(1)).plate_from, vec![Pos::new(3, 4)]);
    assert_eq!(
        l.propositions(layout::Actor::Human),
        ["salt_h1", "pepper_h1", "ketchup_h1", "delivery_h1", "salt_h2", "pepper_h2", "ketchup_h2", "delivery_h2"]
    );
    // Each human reaches only its own plate.
    assert_eq!(l.human_target_in_dir(HumanId(0), Pos::new(1, 4), Dir::Left), Some(Target::Plate));
    assert_eq!(l.human_target_in_dir(HumanId(1), Pos::new(3, 4), Dir::Right), Some(Target::Plate));
    assert_eq!(l.human_target_in_dir(HumanId(1), Pos::new(1, 4), Dir::Left), None);
    // A one-entry table is the one-human kitchen, propositions `_h`.
    let one = DUO.replace(", { start = \"I\", plate = \"i\", plate_from = [[3, 4]] }", "").replace("Ii", "..");
    let l1 = parse_scenario(&one).unwrap().layout().unwrap().clone();
    assert_eq!(l1.num_humans(), 1);
    assert_eq!(l1.propositions(layout::Actor::Human)[0], "salt_h");
}

#[test]
fn humans_block_each_other_and_never_depend_on_their_order() {
    let l = duo();
    let at = |x, y| Pose::at(Pos::new(x, y));
    // Both step into (2, 4): both stay.
    let out = l.humans_step(&[at(1, 4), at(3, 4)], &[HumanInput::Key(Dir::Right), HumanInput::Key(Dir::Left)]);
    for s in &out {
        let s = s.unwrap();
        assert_eq!(s.human_move, HumanMove::Wait);
        assert!(s.blocked.is_some());
    }
    assert_eq!(out[0].unwrap().pose, at(1, 4));
    // Into a cell the other stands on, even if it leaves: blocked.
    let out = l.humans_step(&[at(1, 4), at(2, 4)], &[HumanInput::Key(Dir::Right), HumanInput::Key(Dir::Down)]);
    assert_eq!(out[0].unwrap().blocked, Some(Dir::Right));
    assert_eq!(out[1].unwrap().pose, at(2, 3));
    // Listed the other way round, the same outcome.
    let back = l.humans_step(&[at(2, 4), at(1, 4)], &[HumanInput::Key(Dir::Down), HumanInput::Key(Dir::Right)]);
    assert_eq!((back[0], back[1]), (out[1], out[0]));
    // Free moves, reaches and no-ops are the single-human step.
    let out = l.humans_step(&[at(1, 3), at(3, 3)], &[HumanInput::Key(Dir::Down), HumanInput::None]);
    assert_eq!(out[0].unwrap().pose.reach, Some(Target::Tray(TrayId(0))));
    assert_eq!(out[1], None);
}

#[test]
fn the_exchange_with_one_human_is_the_one_human_rule() {
    let l = duo();
    let targets: Vec<Option<Target>> =
        [None, Some(Target::Plate)].into_iter().chain((0..3).map(|t| Some(Target::Tray(TrayId(t))))).collect();
    let full = l.full_inventory();
    for &h in &targets {
        for &r in &targets {
            for hi in [Inventory::default(), full] {
                for ri in [Inventory::default(), full] {
                    let one = l.exchange(h, r, Inventories { human: hi, robot: ri });
                    let k = l.humans_exchange(&[h], r, &[hi], ri);
                    assert_eq!(k.collision[0], one.collision, "{h:?} {r:?}");
                    assert_eq!(k.helped[0], one.human_helped, "{h:?} {r:?}");
                    assert_eq!(k.robot_takes, one.robot_takes, "{h:?} {r:?}");
                    if one.collision.is_none() {
                        assert_eq!(k.takes[0], one.human_takes, "{h:?} {r:?}");
                        assert_eq!(k.burger[0], one.human_burger, "{h:?} {r:?}");
                        assert_eq!(k.robot_burger, one.robot_burger, "{h:?} {r:?}");
                        let (hs, ro) = l.humans_apply(&k, &[hi], ri);
                        let a = l.apply(&one, Inventories { human: hi, robot: ri });
                        assert_eq!((hs[0], ro), (a.human, a.robot));
                    }
                }
            }
        }
    }
}

#[test]
fn help_collisions_and_burgers_are_per_human() {
    let l = duo();
    let salt = Some(Target::Tray(TrayId(0)));
    let ketchup = Some(Target::Tray(TrayId(2)));
    let none = Inventory::default();
    // Both help with ketchup: the robot takes it once, neither human takes any.
    let ex = l.humans_exchange(&[ketchup, ketchup], ketchup, &[none, none], none);
    assert_eq!(ex.helped, vec![true, true]);
    assert_eq!(ex.robot_takes, Some(TrayId(2)));
    assert_eq!(ex.takes, vec![None, None]);
    // Human 2 collides with the robot at the salt; human 1 still takes ketchup.
    let ex = l.humans_exchange(&[ketchup, salt], salt, &[none, none], none);
    assert_eq!(ex.collision, vec![None, Some(TrayId(0))]);
    assert_eq!(ex.takes, vec![Some(TrayId(2)), None]);
    assert_eq!(ex.robot_takes, None);
    // Both at the salt without the robot: both take.
    let ex = l.humans_exchange(&[salt, salt], None, &[none, none], none);
    assert_eq!(ex.takes, vec![Some(TrayId(0)), Some(TrayId(0))]);
    // Burgers per human.
    let full = l.full_inventory();
    let ex = l.humans_exchange(&[Some(Target::Plate), Some(Target::Plate)], None, &[full, none], none);
    assert_eq!(ex.burger, vec![true, false]);
}

#[test]
fn every_mistake_in_a_humans_table_is_reported_where_it_is() {
    // Overlapping starts: one symbol for two humans.
    let src = DUO.replace("start = \"I\"", "start = \"H\"");
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (9, 51), "{m}");
    assert!(m.contains("symbol `H` is human 1's start already"), "{m}");
    // A human without a plate on the map.
    let src = DUO.replace("hH.Ii", "hH.I.");
    let (l, c, m) = err(&src);
    assert_eq!((l, c), (9, 64), "{m}");
    assert!(m.contains("no human 2 plate `i`"), "{m}");
    // A human without a start.
    let src = DUO.replace("hH.Ii", "hH..i");
    let (_, _, m) = err(&src);
    assert!(m.contains("no human 2 start cell `I`"), "{m}");
    // The one-human key next to the table.
    let src = DUO.replace("robot_plate_from", "human_plate_from = [[1, 4]]\nrobot_plate_from");
    let (l, _, m) = err(&src);
    assert_eq!(l, 8, "{m}");
    assert!(m.contains("its own `plate_from`"), "{m}");
    // Reserved and tray symbols.
    let src = DUO.replace("plate = \"i\"", "plate = \"r\"");
    assert!(err(&src).2.contains("`r` is reserved"), "{}", err(&src).2);
    let src = DUO.replace("{ symbol = \"S\"", "{ symbol = \"I\"").replace("#SPK#", "#IPK#");
    assert!(err(&src).2.contains("`I` is reserved"), "{}", err(&src).2);
    // A plate cell that is not next to the human's plate.
    let src = DUO.replace("plate_from = [[3, 4]]", "plate_from = [[1, 3]]");
    assert!(err(&src).2.contains("(1,3) is not the human 2's floor"), "{}", err(&src).2);
    // An empty table, and too many humans.
    let src = DUO.replace(
        "humans = [{ start = \"H\", plate = \"h\" }, { start = \"I\", plate = \"i\", plate_from = [[3, 4]] }]",
        "humans = []",
    );
    assert!(err(&src).2.contains("lists no human"), "{}", err(&src).2);
}
