//! Next moves for several humans, against their oracles: a crowd of one
//! follows exactly the one-human session's bounded next moves; with two
//! humans (burger-duo and random two-human kitchens), from states that
//! humans keeping to their split reach, every advised joint move keeps the
//! joint assumption, is never blocked and never collides, and following
//! the advice from there keeps the robot winning (its run returns to a
//! delivery forever); compliant followers never violate.

use std::collections::HashMap;
use std::sync::Arc;

use kitchen::crowd::{Crowd, CrowdBot, CrowdOptions, CrowdOutcome, CrowdSession, CrowdState, Priority};
use kitchen::{Advice, Bot, BotKind, Condition, Kitchen, Session, StepOutcome};
use layout::HumanInput;

fn tables_of(src: &str, plan_max_states: usize) -> tables::Tables {
    let opts = synthesis::Options { plan_max_states, ..synthesis::Options::default() };
    synthesis::synthesize(&layout::parse_scenario(src).unwrap(), &opts).unwrap().tables
}

fn crowd_from(src: &str) -> Arc<Crowd> {
    let tables = tables_of(src, synthesis::Options::default().plan_max_states);
    assert_eq!(tables.next_move.as_ref().map(|p| p.planner()), Some("bounded"));
    Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap())
}

#[test]
fn a_crowd_of_one_follows_the_one_human_sessions_bounded_next_moves() {
    let mut compared = 0;
    for name in ["burger-study", "burger-slippery", "sandwich-3"] {
        let tables = tables_of(&crate::source(name), 0);
        let one = Arc::new(Kitchen::new(tables.clone()).unwrap());
        let crowd = Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(tables).unwrap())).unwrap());
        for kind in [BotKind::Compliant, BotKind::Random, BotKind::Compliance(0.5)] {
            for seed in 0..3u64 {
                let what = format!("{name} {kind} seed {seed}");
                let mut a = Session::new(one.clone(), Condition::NextMove, seed, kitchen::Options::default());
                let mut b = CrowdSession::new(crowd.clone(), Condition::NextMove, seed, CrowdOptions::default())
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                let (mut bot, mut cbot) = (Bot::new(kind, seed), CrowdBot::new(kind, 0, seed));
                for step in 0..300 {
                    let at = format!("{what}: step {step}");
                    assert_eq!(b.advice(), vec![a.advice()], "{at}");
                    let input = bot.choose(&a);
                    assert_eq!(cbot.choose(&b), input, "{at}");
                    let (StepOutcome::Stepped(x), CrowdOutcome::Stepped(y)) = (a.step(input), b.step(&[input])) else {
                        panic!("{at}: both step")
                    };
                    assert_eq!(y.advice, vec![x.advice.clone()], "{at}");
                    assert_eq!(
                        (y.followed[0], y.violations[0], y.collisions[0]),
                        (x.followed, x.violation, x.collision),
                        "{at}"
                    );
                    assert_eq!((y.humans[0], y.robot, y.reset), (x.human, x.robot, x.reset), "{at}");
                    compared += 1;
                }
                let (s, t) = (&a.state().counters, &b.state().counters[0]);
                assert_eq!((s.advice_shown, s.advice_followed), (t.advice_shown, t.advice_followed), "{what}");
            }
        }
    }
    assert_eq!(compared, 3 * 3 * 3 * 300);
}

/// What the followed run depends on: the state without its counters (and
/// the rotation's phase under the alternating priority).
type Key = (u32, String, Vec<layout::Pose>, Vec<u32>, u32, u32);

fn key(s: &CrowdState, rotation: u32) -> Key {
    let inv = s.inventories.iter().map(|i| i.0).collect();
    (s.robot.0, format!("{:?}", s.phase), s.humans.clone(), inv, s.robot_inventory.0, s.robot_burgers % rotation)
}

/// Follows every human's next move from `state` until the run repeats a
/// state (the robot is deterministic: the run is a lasso); checks each step
/// and that the lasso's cycle has a robot delivery (and a human burger). The
/// steps it took.
fn follow(crowd: &Arc<Crowd>, opts: CrowdOptions, state: CrowdState, what: &str) -> usize {
    let rotation = if opts.priority == Priority::Alternate { crowd.orders() as u32 } else { 1 };
    let mut s = CrowdSession::with_state(crowd.clone(), Condition::NextMove, opts, state).unwrap();
    let humans = |s: &CrowdSession| s.state().counters.iter().map(|c| c.burgers).sum::<u32>();
    let mut seen: HashMap<Key, (usize, u32, u32)> = HashMap::new();
    for step in 0.. {
        let at = format!("{what}: followed step {step}");
        let k = key(s.state(), rotation);
        if let Some(&(first, burgers, human)) = seen.get(&k) {
            assert!(
                s.state().robot_burgers > burgers,
                "{what}: following the next moves cycles from step {first} to {step} without a robot delivery"
            );
            // Not the robot's guarantee, but no deadlock of the humans either.
            assert!(humans(&s) > human, "{what}: following cycles from step {first} to {step} without a human burger");
            return step;
        }
        seen.insert(k, (step, s.state().robot_burgers, humans(&s)));
        let inputs: Vec<HumanInput> = s
            .advice()
            .iter()
            .enumerate()
            .map(|(h, a)| match a {
                Advice::NextMove { human_move } => human_move.input(),
                other => panic!("{at}: human {} is advised {other:?}", h + 1),
            })
            .collect();
        assert_eq!(s.joint_conflict(&inputs, 0), None, "{at}: the advised joint move breaks the joint assumption");
        let CrowdOutcome::Stepped(r) = s.step(&inputs) else { panic!("{at}: an advised joint move is no step") };
        assert!(r.blocked.iter().all(Option::is_none), "{at}: an advised move is blocked: {:?}", r.blocked);
        assert!(!r.collisions.iter().any(|&c| c), "{at}: an advised move collides");
        assert!(!r.violations.iter().any(|&v| v) && !r.reset, "{at}: following is a violation");
        assert_eq!(r.followed, vec![Some(true); r.humans.len()], "{at}");
    }
    unreachable!()
}

/// States that humans keeping to their split reach (random and half
/// compliant players under least-limiting advice; a violation resets), and
/// from every `every`-th of them the followed run.
fn check_kitchen(crowd: &Arc<Crowd>, name: &str, seeds: u64, every: u32) -> usize {
    let mut starts = 0;
    let mut priorities = vec![Priority::Fixed { order: 0 }];
    if crowd.orders() > 1 {
        priorities.push(Priority::Fixed { order: 1 });
    }
    if crowd.check_options(&CrowdOptions { priority: Priority::Alternate, ..CrowdOptions::default() }).is_ok() {
        priorities.extend([Priority::Alternate, Priority::Nearest]);
    }
    for priority in priorities {
        let opts = CrowdOptions { priority, ..CrowdOptions::default() };
        for seed in 0..seeds {
            let what = format!("{name} {priority:?} seed {seed}");
            let mut walk = CrowdSession::new(crowd.clone(), Condition::LeastLimiting, seed, opts).unwrap();
            let mut bots = [CrowdBot::new(BotKind::Random, 0, seed), CrowdBot::new(BotKind::Compliance(0.5), 1, seed)];
            follow(crowd, opts, walk.state().clone(), &what);
            for step in 1..=120 {
                let inputs: Vec<HumanInput> = bots.iter_mut().map(|b| b.choose(&walk)).collect();
                walk.step_quiet(&inputs);
                if step % every == 0 {
                    let mut from = walk.state().clone();
                    from.fading = false;
                    follow(crowd, opts, from, &format!("{what} from step {step}"));
                    starts += 1;
                }
            }
        }
    }
    starts
}

#[test]
fn next_moves_of_two_humans_keep_the_joint_assumption_and_the_robots_win_on_burger_duo() {
    let crowd = crowd_from(&crate::source("burger-duo"));
    assert!(check_kitchen(&crowd, "burger-duo", 6, 7) >= 6 * 4 * 17);
}

/// A random two-human kitchen: 3 to 5 trays in a row (gaps are walls), one
/// needs help, plates and starts anywhere in the top row (a wall there now
/// and then), and sometimes a tray the two must not share.
fn random_duo(seed: u64) -> String {
    let mut r = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut next = |n: u64| {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        (r % n) as usize
    };
    let names = ["patty", "buns", "tomato", "ketchup", "lettuce"];
    let n = 3 + next(3);
    let width = n + next(3);
    // Tray cells: n of the width's cells, left to right.
    let mut cells: Vec<usize> = (0..width).collect();
    while cells.len() > n {
        cells.remove(next(cells.len() as u64));
    }
    let letters = ['P', 'B', 'T', 'K', 'L'];
    let mut tray_row = vec!['#'; width];
    for (i, &c) in cells.iter().enumerate() {
        tray_row[c] = letters[i];
    }
    // Four distinct top-row cells for the plates and starts.
    let mut top = vec!['.'; width.max(4)];
    let mut free: Vec<usize> = (0..top.len()).collect();
    for sym in ['h', 'H', 'i', 'I'] {
        let c = free.remove(next(free.len() as u64));
        top[c] = sym;
    }
    let width = top.len();
    while tray_row.len() < width {
        tray_row.push('#');
    }
    // A wall in the top row now and then (the floor row below stays whole).
    if next(2) == 0
        && let Some(c) = (0..width).find(|&c| top[c] == '.')
    {
        top[c] = '#';
    }
    let floor = vec!['.'; width];
    // The robot's plate beside its start, delivered to from the start.
    let mut bottom = vec!['#'; width];
    let rp = next(width as u64);
    let rs = if rp + 1 < width && (rp == 0 || next(2) == 0) { rp + 1 } else { rp - 1 };
    bottom[rp] = 'r';
    bottom[rs] = 'R';
    let help = next(n as u64);
    let shared = (next(2) == 0).then(|| next(n as u64)).filter(|&s| s != help);
    let row = |cs: &[char]| format!("  \"#{}#\",", cs.iter().collect::<String>());
    let mut f: Vec<String> = Vec::new();
    for (i, name) in names.iter().enumerate().take(n) {
        if i == help {
            f.push(format!("F ({name}_r && ({name}_h1 || {name}_h2))"));
        } else {
            f.push(format!("F {name}_r"));
            f.push(format!("G !({name}_r && ({name}_h1 || {name}_h2))"));
        }
    }
    if let Some(s) = shared {
        f.push(format!("G !({0}_h1 && {0}_h2)", names[s]));
    }
    let trays: Vec<String> = (0..n)
        .map(|i| {
            let help = if i == help { ", needs_help = true" } else { "" };
            format!("  {{ symbol = \"{}\", ingredient = \"{}\"{help} }},", letters[i], names[i])
        })
        .collect();
    format!(
        "id = \"random-duo-{seed}\"\ntitle = \"random\"\nformula = \"{}\"\n[kitchen]\nmap = [\n{}\n{}\n{}\n{}\n{}\n]\ntrays = [\n{}\n]\nrobot_plate_from = [[{}, 0]]\nhumans = [\n  {{ start = \"H\", plate = \"h\" }},\n  {{ start = \"I\", plate = \"i\" }},\n]\n",
        f.join(" && "),
        row(&top),
        row(&floor),
        row(&tray_row),
        row(&vec!['.'; width]),
        row(&bottom),
        trays.join("\n"),
        rs + 1,
    )
}

#[test]
fn next_moves_of_two_humans_keep_the_joint_assumption_and_the_robots_win_on_random_kitchens() {
    // ADVISER_RANDOM_KITCHENS=N checks N kitchens (default 40).
    let n: u64 = std::env::var("ADVISER_RANDOM_KITCHENS").ok().and_then(|v| v.parse().ok()).unwrap_or(40);
    let mut kitchens = 0;
    for seed in 1..=n {
        let src = random_duo(seed);
        let scenario = layout::parse_scenario(&src).unwrap_or_else(|e| panic!("{e}\n{src}"));
        // The robot may have no way to win (a split may be unsound): skip those.
        let Ok(synth) = synthesis::synthesize(&scenario, &synthesis::Options::default()) else { continue };
        let crowd = Arc::new(Crowd::new(Arc::new(Kitchen::with_humans(synth.tables).unwrap())).unwrap());
        check_kitchen(&crowd, &format!("random kitchen {seed}:\n{src}"), 1, 12);
        kitchens += 1;
    }
    assert!(kitchens * 4 >= n * 3, "only {kitchens} of {n} random kitchens synthesized");
}

#[test]
fn two_next_move_followers_never_violate_collide_or_block_on_burger_duo() {
    let crowd = crowd_from(&crate::source("burger-duo"));
    for priority in [Priority::Fixed { order: 0 }, Priority::Alternate, Priority::Nearest] {
        let opts = CrowdOptions { priority, ..CrowdOptions::default() };
        let ids = vec!["1".to_string(), "2".to_string()];
        let (mut burgers, mut robot) = ([0u32; 2], 0);
        for seed in 0..40 {
            let bots = [BotKind::NextmoveFollower];
            let results =
                kitchen::crowd::simulate_crowd_results(&crowd, Condition::NextMove, &bots, seed, "s", &ids, 300, opts)
                    .unwrap();
            for (h, r) in results.iter().enumerate() {
                let what = format!("{priority:?} seed {seed} human {}", h + 1);
                assert_eq!((r.violations, r.collisions, r.blocked), (0, 0, 0), "{what}: {r:?}");
                assert_eq!(r.advice_shown, r.advice_followed, "{what}");
                burgers[h] += r.burgers;
                robot = r.robot_burgers;
            }
        }
        assert!(robot > 0, "{priority:?}: the robot delivers");
        match priority {
            // The fixed split keeps human 2 out of the lettuce for good.
            Priority::Fixed { .. } => assert!(burgers[0] > 0, "{priority:?}: {burgers:?}"),
            _ => assert!(burgers.iter().all(|&b| b > 0), "{priority:?}: {burgers:?}"),
        }
    }
}

/// Followers on generated kitchens of two and three humans (side by side
/// along one row of trays): no violation, collision or blocked move, and
/// every human makes burgers; from reachable states the robot keeps winning.
#[test]
fn next_move_followers_on_generated_kitchens_of_two_and_three_humans() {
    for name in ["kitchen:6:2", "kitchen:8:2", "kitchen:6:3"] {
        let src = layout::KitchenFamily::parse(name).unwrap().scenario();
        let crowd = crowd_from(&src);
        let k = crowd.num_humans();
        let ids: Vec<String> = (1..=k).map(|h| h.to_string()).collect();
        // The rotating priority where mixing the split orders is sound (a
        // fixed one can keep a human out of a shared tray for good).
        let rotating = CrowdOptions { priority: Priority::Alternate, ..CrowdOptions::default() };
        let opts = if crowd.check_options(&rotating).is_ok() { rotating } else { CrowdOptions::default() };
        let mut burgers = vec![0; k];
        for seed in 0..4 {
            let bots = [BotKind::NextmoveFollower];
            let results =
                kitchen::crowd::simulate_crowd_results(&crowd, Condition::NextMove, &bots, seed, "s", &ids, 300, opts)
                    .unwrap();
            for (h, r) in results.iter().enumerate() {
                assert_eq!((r.violations, r.collisions, r.blocked), (0, 0, 0), "{name} seed {seed}: {r:?}");
                burgers[h] += r.burgers;
            }
        }
        eprintln!("{name} {:?}: burgers per human over 4 sessions {burgers:?}", opts.priority);
        assert!(burgers.iter().all(|&b| b > 0), "{name}: {burgers:?}");
        check_kitchen(&crowd, name, 1, 20);
    }
}
