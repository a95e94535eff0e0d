//! The per-human split written into tables (version 4): the split advice
//! per node with every distinct per-human cover stored once, the report per
//! human and per order, and the refusals in words.

use std::collections::HashMap;

use ltlf::Dfa;

use crate::cover::{BitCube, minimal_cover_of_cubes};
use crate::game::Game;
use crate::humans::Humans;
use crate::mdp::Mdp;
use crate::split::Split;
use tables::{
    DutyEntry, HumanReport, HumansTable, NamedCube, OrderCost, RefusedOrder, SplitEntry, Tables, VERSION_HUMANS,
};

/// Why order `o` of a split was refused, in words.
pub(crate) fn refusal(sp: &Split, game: &Game, mdp: &Mdp, dfa: &Dfa, o: usize) -> String {
    let order: Vec<String> = sp.orders[o].iter().map(|h| h.to_string()).collect();
    let check = &sp.checks[o];
    if check.blocked.is_empty() {
        return format!("with {} choosing first the robot no longer wins almost surely", order.join(", "));
    }
    let edges: Vec<String> = check
        .blocked
        .iter()
        .take(3)
        .map(|&(e, robot, action, q)| {
            let cubes: Vec<BitCube> =
                game.cubes_of(e, mdp, dfa).into_iter().map(|(care, value)| BitCube { care, value }).collect();
            let cubes: Vec<String> = minimal_cover_of_cubes(&cubes, game.human.len() as u32)
                .into_iter()
                .map(|c| c.display(&game.human))
                .collect();
            let state = &mdp.states[robot as usize];
            format!(
                "at robot state `{}`, action `{}`, DFA state {q} the split forbids every valuation of the fairness edge `{}`",
                state.name,
                state.actions[action as usize].name,
                cubes.join(" || ")
            )
        })
        .collect();
    let more = check.blocked.len().saturating_sub(3);
    format!(
        "with {} choosing first, {}{}",
        order.join(", "),
        edges.join("; "),
        if more > 0 { format!(" (and {more} more)") } else { String::new() }
    )
}

/// `tables` with the per-human split (version 4).
pub(crate) fn with_humans(mut t: Tables, game: &Game, mdp: &Mdp, dfa: &Dfa, humans: &Humans, sp: &Split) -> Tables {
    let n = game.human.len() as u32;
    let names = &game.human;
    let sound: Vec<usize> = (0..sp.orders.len()).filter(|&o| sp.checks[o].sound).collect();
    // Minimal covers of what each human must avoid, computed once per set.
    let mut covers: HashMap<Vec<BitCube>, Vec<BitCube>> = HashMap::new();
    let mut cover_of = |mut cubes: Vec<BitCube>| -> Vec<BitCube> {
        cubes.sort_unstable();
        covers.entry(cubes).or_insert_with_key(|c| minimal_cover_of_cubes(c, n)).clone()
    };
    let mut report = empty_report(humans, names);
    let mut costs: Vec<OrderCost> = sound
        .iter()
        .map(|&o| OrderCost {
            order: sp.orders[o].iter().map(|h| h.0).collect(),
            restricted_states: 0,
            lost_valuations: 0,
            removed_edges: sp.checks[o].removed_edges,
        })
        .collect();
    // Entries with their covers as bits, sorted; the pool is numbered in that order.
    let mut entries: Vec<Entry> = Vec::with_capacity(sp.nodes.len());
    for node in &sp.nodes {
        let exact = node.exact();
        let used: Vec<usize> = if exact { vec![sound[0]] } else { sound.clone() };
        let forbidden: Bits = used
            .iter()
            .map(|&o| humans.ids().map(|i| cover_of(node.products[o].avoid[i.0 as usize].clone())).collect())
            .collect();
        let lost: Vec<u64> = used.iter().map(|&o| node.products[o].lost).collect();
        for (c, &o) in costs.iter_mut().zip(&sound) {
            let l = node.products[o].lost;
            if l > 0 {
                c.restricted_states += 1;
                c.lost_valuations += l;
            }
        }
        let duties: Vec<Vec<DutyEntry>> = node
            .duties
            .iter()
            .map(|opts| {
                opts.iter()
                    .map(|d| DutyEntry { humans: d.humans.iter().map(|h| h.0).collect(), cube: d.cube.named(names) })
                    .collect()
            })
            .collect();
        for (i, r) in humans.ids().zip(report.iter_mut()) {
            let told = !forbidden[0][i.0 as usize].is_empty();
            let duty = node.duties.iter().flatten().any(|d| d.humans.contains(&i));
            if told || duty {
                r.advised_states += 1;
                if exact {
                    r.exact_states += 1
                } else {
                    r.restricted_states += 1;
                    r.lost_valuations += lost[0];
                }
            }
            r.duty_states += usize::from(duty);
        }
        let p2 = game.p2[node.p2.0 as usize];
        let p1 = game.p1[p2.p1.0 as usize];
        entries.push(((p1.robot.0, p2.action, p1.q.0), forbidden, lost, duties));
    }
    entries.sort_by_key(|e| e.0);
    let (advice, pool_covers) = pooled(entries, names);
    let refused = (0..sp.orders.len())
        .filter(|&o| !sp.checks[o].sound)
        .map(|o| RefusedOrder {
            order: sp.orders[o].iter().map(|h| h.0).collect(),
            reason: refusal(sp, game, mdp, dfa, o),
        })
        .collect();
    t.humans = Some(HumansTable {
        propositions: report.iter().map(|r| r.propositions.clone()).collect(),
        orders: sound.iter().map(|&o| sp.orders[o].iter().map(|h| h.0).collect()).collect(),
        mixed_sound: sp.mixed.sound,
        refused,
        covers: pool_covers,
        advice,
        report,
        costs,
    });
    t.version = VERSION_HUMANS;
    t.seal();
    t
}

/// Per order, per human: a cover as bit cubes.
type Bits = Vec<Vec<Vec<BitCube>>>;
/// A split entry before its covers are pooled: (robot, action, DFA state),
/// the covers, the valuations lost per order, the duties.
type Entry = ((u32, u32, u32), Bits, Vec<u64>, Vec<Vec<DutyEntry>>);

/// Each human's report, its propositions named and nothing counted yet.
fn empty_report(humans: &Humans, names: &[String]) -> Vec<HumanReport> {
    humans
        .ids()
        .map(|i| HumanReport {
            human: i.to_string(),
            propositions: names
                .iter()
                .enumerate()
                .filter(|(b, _)| humans.mask(i) >> b & 1 == 1)
                .map(|(_, p)| p.clone())
                .collect(),
            advised_states: 0,
            exact_states: 0,
            restricted_states: 0,
            lost_valuations: 0,
            duty_states: 0,
        })
        .collect()
}

/// The sorted `entries` with each cover replaced by its number in a pool of
/// distinct covers (0 the empty one), numbered in first-use order; and the pool.
fn pooled(entries: Vec<Entry>, names: &[String]) -> (Vec<SplitEntry>, Vec<Vec<NamedCube>>) {
    let mut pool: HashMap<Vec<BitCube>, u32> = HashMap::new();
    let mut pool_covers: Vec<Vec<NamedCube>> = vec![Vec::new()];
    pool.insert(Vec::new(), 0);
    let mut intern = |c: Vec<BitCube>| -> u32 {
        let next = pool.len() as u32;
        *pool.entry(c).or_insert_with_key(|c| {
            pool_covers.push(c.iter().map(|&b| b.named(names)).collect());
            next
        })
    };
    let advice = entries
        .into_iter()
        .map(|((robot, action, dfa), forbidden, lost, duties)| SplitEntry {
            robot,
            action,
            dfa,
            forbidden: forbidden.into_iter().map(|per| per.into_iter().map(&mut intern).collect()).collect(),
            lost,
            duties,
        })
        .collect();
    (advice, pool_covers)
}
