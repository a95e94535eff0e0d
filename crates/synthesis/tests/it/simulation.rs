//! Guarantees by simulation: random human behaviours that respect the
//! assumptions always let the robot's strategy reach acceptance; a human who
//! breaks the safety advice can make the task fail.

use layout::parse_scenario;
use synthesis::{GroupId, Options, P1Id, P2Id, Synthesis, synthesize};

use crate::{Rng, shipped};

/// Play from `start` with a random assumption-respecting human; the number of
/// robot steps to acceptance, or `None` beyond `bound`.
fn play(out: &Synthesis, rng: &mut Rng, start: P1Id, bound: usize) -> Option<usize> {
    let g = &out.game;
    let mut fair = vec![false; g.groups.len()];
    for e in &out.fairness.edges {
        fair[e.0 as usize] = true;
    }
    let mut v = start;
    for step in 0..bound {
        if g.accepting[v.0 as usize] {
            return Some(step);
        }
        let u = P2Id(g.actions(v).start + out.strategy.action[v.0 as usize]);
        let allowed: Vec<u32> = g.groups_of(u).filter(|&e| !out.safety.removed[e as usize]).collect();
        let fair_here: Vec<u32> = allowed.iter().copied().filter(|&e| fair[e as usize]).collect();
        let e = if !fair_here.is_empty() && rng.below(2) == 0 {
            fair_here[rng.below(fair_here.len() as u64) as usize]
        } else {
            allowed[rng.below(allowed.len() as u64) as usize]
        };
        v = crate::sample(rng, g.successors(GroupId(e)));
    }
    None
}

#[test]
fn assumption_respecting_humans_always_let_the_robot_finish() {
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
        let mut rng = Rng(0x51a1);
        for &root in &out.game.roots {
            for run in 0..1500 {
                let steps = play(&out, &mut rng, root, 20_000);
                assert!(steps.is_some(), "{name}: run {run} from {root:?} did not finish");
            }
        }
    }
}

#[test]
fn breaking_safety_advice_can_violate_the_formula() {
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &Options::default()).unwrap();
        let g = &out.game;
        // Co-reachability of acceptance in the DFA: a dead DFA state means the formula is violated.
        let dfa = &out.dfa;
        let mut alive: Vec<bool> = dfa.states().map(|q| dfa.is_accepting(q)).collect();
        loop {
            let before = alive.clone();
            for q in dfa.states() {
                if dfa.successors(q).iter().any(|t| alive[t.0 as usize]) {
                    alive[q.0 as usize] = true;
                }
            }
            if alive == before {
                break;
            }
        }
        let mut rng = Rng(0xbad);
        let mut broke = 0;
        for _ in 0..300 {
            let mut v = g.roots[0];
            for _ in 0..200 {
                if g.accepting[v.0 as usize] {
                    break;
                }
                let u = P2Id(g.actions(v).start + out.strategy.action[v.0 as usize]);
                let bad: Vec<u32> = g.groups_of(u).filter(|&e| out.safety.removed[e as usize]).collect();
                if let Some(&e) = bad.first() {
                    let t = crate::sample(&mut rng, g.successors(GroupId(e)));
                    assert!(!out.safety.coop.win[t.0 as usize], "{name}");
                    if out.tables.kitchen.is_some() {
                        // In the kitchens a forbidden reach is a collision: the formula is violated for good.
                        assert!(!alive[g.p1[t.0 as usize].q.0 as usize], "{name}: forbidden move should violate");
                    }
                    broke += 1;
                    break;
                }
                let ok: Vec<u32> = g.groups_of(u).collect();
                let pick = ok[rng.below(ok.len() as u64) as usize];
                v = crate::sample(&mut rng, g.successors(GroupId(pick)));
            }
        }
        assert!(broke > 0, "{name}: safety advice never came up");
    }
}
