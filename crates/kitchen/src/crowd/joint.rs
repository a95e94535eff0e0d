//! The humans' walks planned together: the first joint step of the walks
//! that bring every human to its next goal (a cell it reaches its next
//! target from) with the fewest steps summed over the humans, where no two
//! humans share a cell and nobody walks onto a cell someone stands on
//! (the lockstep rule: such a move is blocked). Exact, by A* over the
//! humans' joint cells and who has arrived (each human's own walk is the
//! bound); deterministic (fixed expansion order, ties to the state found
//! first). A human that has arrived may
//! still step aside for the others at no cost, which is what keeps two
//! humans from blocking each other in a dead end.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use layout::{HumanMove, Pos, Pose, Target, TrayId};

/// One human's walking cells: their positions, the walking steps between
/// them, and per target the cells it is reached from.
#[derive(Clone, Debug)]
pub(crate) struct WalkGraph {
    /// Per cell: its position.
    pub(crate) pos: Vec<Pos>,
    /// Per cell: its walking steps (cell, move).
    pub(crate) steps: Vec<Vec<(u16, HumanMove)>>,
    /// Per target (trays, then the plate), per cell: the target is reached
    /// from there; one more entry, every cell (no goal).
    pub(crate) goals: Vec<Vec<bool>>,
}

impl WalkGraph {
    /// From a human's poses and moves (target pose index, move), with
    /// `targets` targets (trays, then the plate).
    pub(crate) fn of(poses: &[Pose], moves: &[Vec<(u32, HumanMove)>], targets: usize) -> WalkGraph {
        let cells: Vec<usize> = (0..poses.len()).filter(|&p| poses[p].reach.is_none()).collect();
        let mut cell_of = vec![u16::MAX; poses.len()];
        for (c, &p) in cells.iter().enumerate() {
            cell_of[p] = c as u16;
        }
        let pos: Vec<Pos> = cells.iter().map(|&p| poses[p].pos).collect();
        let steps = cells
            .iter()
            .map(|&p| {
                moves[p]
                    .iter()
                    .filter(|&&(w, m)| matches!(m, HumanMove::Move(_)) && cell_of[w as usize] != u16::MAX)
                    .map(|&(w, m)| (cell_of[w as usize], m))
                    .collect()
            })
            .collect();
        let mut goals: Vec<Vec<bool>> = (0..targets)
            .map(|t| {
                let target = if t + 1 == targets { Target::Plate } else { Target::Tray(TrayId(t as u8)) };
                let from: Vec<Pos> = poses.iter().filter(|p| p.reach == Some(target)).map(|p| p.pos).collect();
                pos.iter().map(|p| from.is_empty() || from.contains(p)).collect()
            })
            .collect();
        goals.push(vec![true; pos.len()]);
        WalkGraph { pos, steps, goals }
    }

    /// The cell at `p`.
    pub(crate) fn cell(&self, p: Pos) -> Option<u16> {
        self.pos.iter().position(|&q| q == p).map(|c| c as u16)
    }
}

/// One human's walk in a plan: its graph, where it stands and where it
/// goes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Walker<'g> {
    pub(crate) graph: &'g WalkGraph,
    /// Its cell now.
    pub(crate) at: u16,
    /// Per cell: whether it is a goal.
    pub(crate) goal: &'g [bool],
    /// It cannot walk in the first step (it is reaching in, or about to).
    pub(crate) frozen: bool,
}

/// The most joint states one plan may visit (past it: no plan).
pub(crate) const MAX_JOINT_STATES: usize = 60_000;

/// The best joint walk's steps summed over the humans, and per human its
/// first step (`Wait` or a walking move); `None` when the search passes
/// [`MAX_JOINT_STATES`] or no joint walk brings everyone to a goal.
pub(crate) fn first_steps(walkers: &[Walker]) -> Option<(u32, Vec<HumanMove>)> {
    let k = walkers.len();
    if k == 0 || k > 7 {
        return None;
    }
    let radix: Vec<u64> = walkers.iter().map(|w| w.graph.pos.len() as u64).collect();
    if radix.contains(&0) {
        return None;
    }
    // A key: the cells (mixed radix), who has arrived (k bits), and a bit
    // for the start.
    let shift = k as u32 + 1;
    let space = radix.iter().try_fold(1u64 << shift, |a, &r| a.checked_mul(r)).filter(|&p| p <= 1 << 62)?;
    let encode = |cells: &[u16], flags: u8| -> u64 {
        cells.iter().zip(&radix).rev().fold(0u64, |a, (&c, &r)| a * r + c as u64) << shift | (flags as u64) << 1
    };
    let decode = |key: u64, cells: &mut Vec<u16>| -> u8 {
        let mut rest = key >> shift;
        cells.clear();
        for &r in &radix {
            cells.push((rest % r) as u16);
            rest /= r;
        }
        (key >> 1 & ((1 << k) - 1)) as u8
    };
    let all = ((1u16 << k) - 1) as u8;
    let start_cells: Vec<u16> = walkers.iter().map(|w| w.at).collect();
    let start_flags = walkers.iter().enumerate().fold(0u8, |f, (h, w)| f | (u8::from(w.goal[w.at as usize]) << h));
    if start_flags == all {
        return Some((0, vec![HumanMove::Wait; k]));
    }
    // Per state: its key, best cost and the first joint step that leads to
    // it. The start's key alone has its lowest bit set (the first step is
    // not the others': a frozen human waits in it).
    let mut keys: Vec<u64> = vec![encode(&start_cells, start_flags) | 1];
    let mut cost: Vec<u32> = vec![0];
    let mut first: Vec<Option<u32>> = vec![None];
    let mut index = Index::new(space);
    index.insert(keys[0], 0);
    let mut firsts: Vec<Vec<HumanMove>> = Vec::new();
    // A*: each human that has not arrived needs at least its own walk.
    let alone: Vec<Vec<u32>> = walkers.iter().map(to_goal).collect();
    let rest = |cells: &[u16], flags: u8| -> Option<u32> {
        (0..k).filter(|&h| flags >> h & 1 == 0).try_fold(0u32, |a, h| {
            let d = alone[h][cells[h] as usize];
            (d != u32::MAX).then_some(a + d)
        })
    };
    let mut heap = BinaryHeap::from([Reverse((rest(&start_cells, start_flags)?, 0u32, 0u32))]);
    let (mut cells, mut next, mut moves) = (Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k));
    let mut choice = vec![0usize; k];
    while let Some(Reverse((_, s, c))) = heap.pop() {
        if c > cost[s as usize] {
            continue;
        }
        let flags = decode(keys[s as usize], &mut cells);
        if flags == all {
            return first[s as usize].map(|f| (c, firsts[f as usize].clone()));
        }
        let root = s == 0;
        let step_cost = (k as u32) - flags.count_ones();
        // Every joint step: per human, wait (option 0) or one of its steps.
        let options =
            |h: usize| if root && walkers[h].frozen { 1 } else { 1 + walkers[h].graph.steps[cells[h] as usize].len() };
        choice.iter_mut().for_each(|x| *x = 0);
        loop {
            if joint_step(walkers, &cells, &choice, &mut next, &mut moves) {
                let nflags = (0..k).fold(flags, |f, h| f | (u8::from(walkers[h].goal[next[h] as usize]) << h));
                // A state from which someone can no longer arrive is no way.
                if let Some(hint) = rest(&next, nflags) {
                    let key = encode(&next, nflags);
                    let nc = c + step_cost;
                    let t = match index.get(key) {
                        Some(t) => t,
                        None => {
                            if keys.len() >= MAX_JOINT_STATES {
                                return None;
                            }
                            let t = keys.len() as u32;
                            index.insert(key, t);
                            keys.push(key);
                            cost.push(u32::MAX);
                            first.push(None);
                            t
                        }
                    };
                    if nc < cost[t as usize] {
                        cost[t as usize] = nc;
                        first[t as usize] = if root {
                            firsts.push(moves.clone());
                            Some(firsts.len() as u32 - 1)
                        } else {
                            first[s as usize]
                        };
                        heap.push(Reverse((nc + hint, t, nc)));
                    }
                }
            }
            // The next choice, odometer-wise.
            let mut h = 0;
            while h < k {
                choice[h] += 1;
                if choice[h] < options(h) {
                    break;
                }
                choice[h] = 0;
                h += 1;
            }
            if h == k {
                break;
            }
        }
    }
    None
}

/// Per cell of `w`'s graph, the fewest walking steps to one of its goal
/// cells alone (`u32::MAX`: none).
fn to_goal(w: &Walker<'_>) -> Vec<u32> {
    let n = w.graph.pos.len();
    let mut back: Vec<Vec<u16>> = vec![Vec::new(); n];
    for (c, steps) in w.graph.steps.iter().enumerate() {
        for &(to, _) in steps {
            back[to as usize].push(c as u16);
        }
    }
    let mut dist = vec![u32::MAX; n];
    let mut queue: std::collections::VecDeque<u16> = (0..n as u16).filter(|&c| w.goal[c as usize]).collect();
    for &c in &queue {
        dist[c as usize] = 0;
    }
    while let Some(c) = queue.pop_front() {
        for &b in &back[c as usize] {
            if dist[b as usize] == u32::MAX {
                dist[b as usize] = dist[c as usize] + 1;
                queue.push_back(b);
            }
        }
    }
    dist
}

/// The cells after the joint step `choice` from `cells` (into `next`) and
/// its moves (into `moves`); whether the step is possible: no walking onto
/// a cell someone stands on, no two onto one cell.
fn joint_step(
    walkers: &[Walker],
    cells: &[u16],
    choice: &[usize],
    next: &mut Vec<u16>,
    moves: &mut Vec<HumanMove>,
) -> bool {
    next.clear();
    moves.clear();
    for (h, w) in walkers.iter().enumerate() {
        if choice[h] == 0 {
            next.push(cells[h]);
            moves.push(HumanMove::Wait);
            continue;
        }
        let (to, m) = w.graph.steps[cells[h] as usize][choice[h] - 1];
        let p = w.graph.pos[to as usize];
        if walkers.iter().zip(cells).enumerate().any(|(j, (v, &c))| j != h && v.graph.pos[c as usize] == p) {
            return false;
        }
        next.push(to);
        moves.push(m);
    }
    for h in 0..walkers.len() {
        if matches!(moves[h], HumanMove::Move(_)) {
            let p = walkers[h].graph.pos[next[h] as usize];
            if (0..h).any(|j| walkers[j].graph.pos[next[j] as usize] == p) {
                return false;
            }
        }
    }
    true
}

/// State numbers by key: a table over every key when there are few, else
/// a hash map.
enum Index {
    Dense(Vec<u32>),
    Sparse(HashMap<u64, u32>),
}

impl Index {
    /// Keys below this many get a table.
    const DENSE: u64 = 1 << 14;

    fn new(space: u64) -> Index {
        if space <= Index::DENSE { Index::Dense(vec![u32::MAX; space as usize]) } else { Index::Sparse(HashMap::new()) }
    }

    fn get(&self, key: u64) -> Option<u32> {
        match self {
            Index::Dense(v) => v.get(key as usize).copied().filter(|&t| t != u32::MAX),
            Index::Sparse(m) => m.get(&key).copied(),
        }
    }

    fn insert(&mut self, key: u64, t: u32) {
        match self {
            Index::Dense(v) => v[key as usize] = t,
            Index::Sparse(m) => {
                m.insert(key, t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use layout::Dir;

    use super::*;

    /// A corridor of `n` cells in a row (x = 0..n at y = 0), the goal cells
    /// (as its one target) and no-goal.
    fn corridor(n: u8, goal: &[u16]) -> WalkGraph {
        let pos: Vec<Pos> = (0..n).map(|x| Pos { x, y: 0 }).collect();
        let steps = (0..n as u16)
            .map(|c| {
                let mut s = Vec::new();
                if c > 0 {
                    s.push((c - 1, HumanMove::Move(Dir::Left)));
                }
                if c + 1 < n as u16 {
                    s.push((c + 1, HumanMove::Move(Dir::Right)));
                }
                s
            })
            .collect();
        let goals = vec![(0..n as u16).map(|c| goal.contains(&c)).collect(), vec![true; n as usize]];
        WalkGraph { pos, steps, goals }
    }

    fn walker(g: &WalkGraph, at: u16) -> Walker<'_> {
        Walker { graph: g, at, goal: &g.goals[0], frozen: false }
    }

    #[test]
    fn one_human_walks_a_shortest_way() {
        let g = corridor(5, &[4]);
        assert_eq!(first_steps(&[walker(&g, 1)]), Some((3, vec![HumanMove::Move(Dir::Right)])));
        assert_eq!(first_steps(&[walker(&g, 4)]), Some((0, vec![HumanMove::Wait])));
    }

    #[test]
    fn two_humans_that_must_swap_in_a_corridor_have_no_plan() {
        // Nobody can pass in a corridor: no joint walk brings both home.
        let (a, b) = (corridor(4, &[3]), corridor(4, &[0]));
        assert_eq!(first_steps(&[walker(&a, 0), walker(&b, 3)]), None);
    }

    #[test]
    fn a_human_that_has_arrived_steps_out_of_a_dead_end_for_the_other() {
        // Cells 0 - 1 - 2 in a row, 2 a dead end, and a pocket 3 above 1.
        // Human 2 stands in the dead end, where it has arrived; human 1
        // must get there. Human 1 makes way (into the pocket or back),
        // human 2 comes out, and human 1 goes in.
        let pos = vec![Pos { x: 0, y: 0 }, Pos { x: 1, y: 0 }, Pos { x: 2, y: 0 }, Pos { x: 1, y: 1 }];
        let (l, r) = (HumanMove::Move(Dir::Left), HumanMove::Move(Dir::Right));
        let (u, d) = (HumanMove::Move(Dir::Up), HumanMove::Move(Dir::Down));
        let steps = vec![vec![(1, r)], vec![(0, l), (2, r), (3, u)], vec![(1, l)], vec![(1, d)]];
        let goals = vec![(0..4).map(|c| c == 2).collect(), vec![true; 4]];
        let t = WalkGraph { pos, steps, goals };
        let (cost, plan) = first_steps(&[walker(&t, 1), walker(&t, 2)]).unwrap();
        assert_eq!(cost, 5);
        assert!(matches!(plan[0], HumanMove::Move(Dir::Left | Dir::Up)), "{plan:?}");
        assert_eq!(plan[1], HumanMove::Wait);
        // Without the pocket and with no cell behind, nobody can make way.
        let c = corridor(2, &[1]);
        assert_eq!(first_steps(&[walker(&c, 0), walker(&c, 1)]), None);
        // A human without a goal makes way at no cost.
        let free = Walker { graph: &t, at: 2, goal: &t.goals[1], frozen: false };
        assert!(first_steps(&[walker(&t, 1), free]).is_some());
    }

    #[test]
    fn a_frozen_human_does_not_walk_in_the_first_step() {
        let g = corridor(5, &[4]);
        let a = Walker { frozen: true, ..walker(&g, 1) };
        // It waits, then walks the three cells.
        assert_eq!(first_steps(&[a]), Some((4, vec![HumanMove::Wait])));
    }
}
