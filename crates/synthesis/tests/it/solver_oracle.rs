//! The solver against brute force on thousands of random small games:
//! memoryless strategy enumeration with Markov-chain checks, and an
//! end-component characterisation for fairness.

use synthesis::solve::{Graph, Kind, Mode, almost_sure, fair_graph};

use crate::Rng;

fn random_graph(rng: &mut Rng) -> (Graph, Vec<bool>) {
    let n = 2 + rng.below(6) as u32;
    let mut g = Graph::with_capacity(n as usize, 0);
    let mut target = Vec::new();
    for _ in 0..n {
        let kind = [Kind::P1, Kind::P2, Kind::Random][rng.below(3) as usize];
        let deg = 1 + rng.below(3);
        let mut succ: Vec<u32> = (0..deg).map(|_| rng.below(n as u64) as u32).collect();
        succ.sort_unstable();
        succ.dedup();
        g.push(kind, succ);
        target.push(rng.below(5) == 0);
    }
    (g, target)
}

/// Every non-target node reachable from `s` (without passing targets) can
/// reach a target: the chain reaches the target with probability 1.
fn chain_almost_sure(g: &Graph, choice: &[usize], target: &[bool], s: u32) -> bool {
    let succ_of = |v: u32| -> Vec<u32> {
        match g.kind[v as usize] {
            Kind::Random => g.successors(v).to_vec(),
            _ => vec![g.successors(v)[choice[v as usize]]],
        }
    };
    let n = g.len();
    let mut reach = vec![false; n];
    let mut stack = vec![s];
    reach[s as usize] = true;
    while let Some(v) = stack.pop() {
        if target[v as usize] {
            continue;
        }
        for w in succ_of(v) {
            if !reach[w as usize] {
                reach[w as usize] = true;
                stack.push(w);
            }
        }
    }
    // Nodes that can reach a target.
    let mut good = target.to_vec();
    loop {
        let mut changed = false;
        for v in 0..n as u32 {
            if !good[v as usize] && succ_of(v).iter().any(|&w| good[w as usize]) {
                good[v as usize] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    (0..n).all(|v| !reach[v] || good[v])
}

fn choices(g: &Graph, owner: Kind) -> Vec<Vec<usize>> {
    let n = g.len();
    let mut all = vec![vec![0usize; n]];
    for v in 0..n {
        if g.kind[v] != owner {
            continue;
        }
        let deg = g.successors(v as u32).len();
        all = all
            .into_iter()
            .flat_map(|c| {
                (0..deg).map(move |i| {
                    let mut c = c.clone();
                    c[v] = i;
                    c
                })
            })
            .collect();
    }
    all
}

fn merge(a: &[usize], b: &[usize], g: &Graph) -> Vec<usize> {
    (0..g.len()).map(|v| if g.kind[v] == Kind::P1 { a[v] } else { b[v] }).collect()
}

fn brute(g: &Graph, target: &[bool], mode: Mode) -> Vec<bool> {
    let s1 = choices(g, Kind::P1);
    let s2 = choices(g, Kind::P2);
    (0..g.len() as u32)
        .map(|s| {
            s1.iter().any(|c1| match mode {
                Mode::Adversarial => s2.iter().all(|c2| chain_almost_sure(g, &merge(c1, c2, g), target, s)),
                Mode::Cooperative => s2.iter().any(|c2| chain_almost_sure(g, &merge(c1, c2, g), target, s)),
            })
        })
        .collect()
}

/// Whether, with player 1 fixed to `c1`, player 2 (strongly fair on `live`
/// edges, aligned with `g.succ`) can avoid the target from `s` with positive
/// probability: some "bad" set C is reachable from s avoiding targets, where
/// C is non-target, strongly connected, closed under chance and player 1's
/// choice, every player-2 node in C has a successor in C and all its live
/// successors in C.
fn fair_losing(g: &Graph, c1: &[usize], live: &[bool], target: &[bool], s: u32) -> bool {
    let n = g.len();
    if target[s as usize] {
        return false;
    }
    let all_succ = |v: usize| -> Vec<u32> {
        if g.kind[v] == Kind::P1 { vec![g.successors(v as u32)[c1[v]]] } else { g.successors(v as u32).to_vec() }
    };
    let mut reach = vec![false; n];
    let mut stack = vec![s as usize];
    reach[s as usize] = true;
    while let Some(v) = stack.pop() {
        for w in all_succ(v) {
            let w = w as usize;
            if !target[w] && !reach[w] {
                reach[w] = true;
                stack.push(w);
            }
        }
    }
    'sets: for mask in 1u32..(1 << n) {
        let inc = |v: usize| mask >> v & 1 == 1;
        if !(0..n).any(|v| inc(v) && reach[v]) || (0..n).any(|v| inc(v) && target[v]) {
            continue;
        }
        let mut inner: Vec<Vec<usize>> = vec![Vec::new(); n];
        for v in (0..n).filter(|&v| inc(v)) {
            let start = g.start[v] as usize;
            let succ = g.successors(v as u32);
            match g.kind[v] {
                Kind::P1 => {
                    let w = succ[c1[v]] as usize;
                    if !inc(w) {
                        continue 'sets;
                    }
                    inner[v].push(w);
                }
                Kind::Random => {
                    if succ.iter().any(|&w| !inc(w as usize)) {
                        continue 'sets;
                    }
                    inner[v] = succ.iter().map(|&w| w as usize).collect();
                }
                Kind::P2 => {
                    for (i, &w) in succ.iter().enumerate() {
                        if live[start + i] && !inc(w as usize) {
                            continue 'sets;
                        }
                    }
                    inner[v] = succ.iter().map(|&w| w as usize).filter(|&w| inc(w)).collect();
                    if inner[v].is_empty() {
                        continue 'sets;
                    }
                }
            }
        }
        // Strongly connected within C.
        let first = (0..n).find(|&v| inc(v)).unwrap();
        let reach_from = |from: usize, fwd: bool| -> u32 {
            let mut seen = 1u32 << from;
            let mut st = vec![from];
            while let Some(v) = st.pop() {
                for u in (0..n).filter(|&u| inc(u)) {
                    let edge = if fwd { inner[v].contains(&u) } else { inner[u].contains(&v) };
                    if edge && seen >> u & 1 == 0 {
                        seen |= 1 << u;
                        st.push(u);
                    }
                }
            }
            seen
        };
        if reach_from(first, true) == mask && reach_from(first, false) == mask {
            return true;
        }
    }
    false
}

fn brute_fair(g: &Graph, live: &[bool], target: &[bool]) -> Vec<bool> {
    let s1 = choices(g, Kind::P1);
    (0..g.len() as u32).map(|s| s1.iter().any(|c1| !fair_losing(g, c1, live, target, s))).collect()
}

#[test]
fn almost_sure_and_cooperative_regions_equal_strategy_enumeration() {
    let mut rng = Rng(0x5eed_0001);
    for _ in 0..3000 {
        let (g, target) = random_graph(&mut rng);
        for mode in [Mode::Adversarial, Mode::Cooperative] {
            let sol = almost_sure(&g, &target, mode);
            assert_eq!(sol.win, brute(&g, &target, mode), "{mode:?} on {g:?} target {target:?}");
        }
    }
}

#[test]
fn rank_strategies_are_almost_sure_winning() {
    let mut rng = Rng(0x5eed_0002);
    for _ in 0..2000 {
        let (g, target) = random_graph(&mut rng);
        let sol = almost_sure(&g, &target, Mode::Adversarial);
        // Player 1 takes a successor of least rank.
        let c1: Vec<usize> = (0..g.len())
            .map(|v| {
                let succ = g.successors(v as u32);
                (0..succ.len()).min_by_key(|&i| (sol.rank[succ[i] as usize], i)).unwrap()
            })
            .collect();
        let s2 = choices(&g, Kind::P2);
        for s in 0..g.len() as u32 {
            if sol.win[s as usize] {
                for c2 in &s2 {
                    assert!(
                        chain_almost_sure(&g, &merge(&c1, c2, &g), &target, s),
                        "rank strategy loses from {s} in {g:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn end_component_oracle_agrees_with_chain_oracle_without_fairness() {
    let mut rng = Rng(0x5eed_0003);
    for _ in 0..1000 {
        let (g, target) = random_graph(&mut rng);
        let none = vec![false; g.succ.len()];
        assert_eq!(brute_fair(&g, &none, &target), brute(&g, &target, Mode::Adversarial), "{g:?}");
    }
}

#[test]
fn fair_game_construction_equals_fairness_semantics() {
    let mut rng = Rng(0x5eed_0004);
    for _ in 0..3000 {
        let (g, target) = random_graph(&mut rng);
        let live: Vec<bool> = (0..g.succ.len()).map(|_| rng.below(3) == 0).collect();
        let (fg, copies) = fair_graph(&g, &live);
        let mut ft = target.clone();
        ft.extend(copies.iter().map(|&v| target[v as usize]));
        let sol = almost_sure(&fg, &ft, Mode::Adversarial);
        assert_eq!(&sol.win[..g.len()], &brute_fair(&g, &live, &target)[..], "{g:?} live {live:?} target {target:?}");
    }
}
