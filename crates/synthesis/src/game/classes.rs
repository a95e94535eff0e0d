//! The valuation classes of the synthesis game: per (DFA state, robot
//! label), the diagram's paths as cubes over the human propositions (the
//! symbolic route), or every valuation stepped and grouped by its tuple of
//! DFA successors (the explicit route, kept as the oracle).

use std::collections::HashMap;

use ltlf::{Dfa, StateId};

use crate::mdp::RobotStateId;

/// The paths of DFA state `q`'s diagram under robot label `rl` (robot
/// propositions fixed, human ones free), each as its target and a cube
/// `(care, value)` over the human valuation bits.
pub(super) fn human_paths(dfa: &Dfa, q: StateId, rl: u64, human_of_prop: &[Option<u32>]) -> Vec<(StateId, (u32, u32))> {
    dfa.paths_under(q, |p| match human_of_prop.get(p.0 as usize) {
        Some(Some(_)) => None,
        _ => Some(p.0 < 64 && rl >> p.0 & 1 == 1),
    })
    .into_iter()
    .map(|(t, cube)| {
        let (mut care, mut val) = (0u32, 0u32);
        for (p, b) in cube.literals {
            let h = human_of_prop[p.0 as usize].expect("only human propositions are free");
            care |= 1 << h;
            val |= u32::from(b) << h;
        }
        (t, (care, val))
    })
    .collect()
}

/// One path of a DFA state's diagram under a robot label: its target and
/// the cube of human valuations (`val` on the bits of `care`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Class {
    pub(super) target: u32,
    pub(super) care: u32,
    pub(super) val: u32,
}

/// Per (DFA state, robot label), the diagram's paths as human cubes.
pub(super) struct ClassCache {
    pub(super) rows: Vec<Option<Box<[Class]>>>,
    pub(super) nh: u32,
}

impl ClassCache {
    pub(super) fn row(
        &mut self,
        dfa: &Dfa,
        q: StateId,
        s: RobotStateId,
        steps: &StepCache,
        robot_letter: &[u64],
        human_of_prop: &[Option<u32>],
    ) {
        let li = steps.label_of[s.0 as usize] as usize;
        let idx = q.0 as usize * steps.labels.len() + li;
        if self.rows[idx].is_some() {
            return;
        }
        let row: Vec<Class> = human_paths(dfa, q, robot_letter[s.0 as usize], human_of_prop)
            .into_iter()
            .map(|(t, (care, val))| Class { target: t.0, care, val })
            .collect();
        self.rows[idx] = Some(row.into_boxed_slice());
    }

    pub(super) fn get<'a>(&'a self, q: StateId, s: RobotStateId, steps: &StepCache) -> &'a [Class] {
        let li = steps.label_of[s.0 as usize] as usize;
        self.rows[q.0 as usize * steps.labels.len() + li].as_deref().expect("filled by row()")
    }

    /// The classes of valuations by their tuple of targets over the
    /// outcomes (`per`, one row each): intersected cubes grouped by tuple,
    /// each group's smallest valuation and size, ordered by the smallest
    /// valuation (the explicit route's order of first appearance).
    pub(super) fn partition(
        &self,
        per: &[&[Class]],
        multi: &mut std::collections::HashMap<Vec<u32>, u32>,
        reps: &mut Vec<u32>,
        sizes: &mut Vec<u64>,
        tuples: &mut Vec<Vec<u32>>,
    ) -> u64 {
        if let [row] = per {
            // One outcome (a sure robot move): the classes are the row's
            // targets, grouped without building tuples to hash.
            let mut found: Vec<(u32, u64, u32)> = Vec::new(); // (smallest valuation, size, target)
            for c in row.iter() {
                let size = 1u64 << (self.nh - c.care.count_ones());
                match found.iter_mut().find(|f| f.2 == c.target) {
                    Some(f) => {
                        f.0 = f.0.min(c.val);
                        f.1 += size;
                    }
                    None => found.push((c.val, size, c.target)),
                }
            }
            found.sort_unstable_by_key(|f| f.0);
            for (rep, size, t) in found {
                reps.push(rep);
                sizes.push(size);
                tuples.push(vec![t]);
            }
            return row.len() as u64;
        }
        let mut parts: Vec<(Vec<u32>, u32, u32)> = vec![(Vec::new(), 0, 0)];
        for row in per {
            let mut next = Vec::with_capacity(parts.len() * row.len());
            for (t, care, val) in &parts {
                for c in row.iter() {
                    if (val ^ c.val) & care & c.care == 0 {
                        let mut tt = t.clone();
                        tt.push(c.target);
                        next.push((tt, care | c.care, val | c.val));
                    }
                }
            }
            parts = next;
        }
        let cubes = parts.len() as u64;
        multi.clear();
        let mut found: Vec<(u32, u64, Vec<u32>)> = Vec::new(); // (smallest valuation, size, tuple)
        for (t, care, val) in parts {
            let size = 1u64 << (self.nh - care.count_ones());
            match multi.get(&t) {
                Some(&k) => {
                    let f = &mut found[k as usize];
                    f.0 = f.0.min(val);
                    f.1 += size;
                }
                None => {
                    multi.insert(t.clone(), found.len() as u32);
                    found.push((val, size, t));
                }
            }
        }
        found.sort_unstable_by_key(|f| f.0);
        for (rep, size, t) in found {
            reps.push(rep);
            sizes.push(size);
            tuples.push(t);
        }
        cubes
    }
}

/// The explicit route's scratch: per DFA state, the tag of the last node
/// that used it and its class there; classes by DFA-state tuple.
pub(super) struct Scratch {
    pub(super) stamp: Vec<u32>,
    pub(super) slot: Vec<u32>,
    pub(super) multi: HashMap<Vec<u32>, u32>,
}

/// The explicit route: partition all `nv` valuations by their tuple of DFA
/// successors (`rows`, one per robot outcome), filling `reps` (each class's
/// smallest valuation) and `sizes` in increasing order of that valuation.
/// `tag` is the player-2 node's id (it marks `scratch.stamp`).
pub(super) fn partition_explicit(
    rows: &[&[u32]],
    nv: usize,
    tag: u32,
    scratch: &mut Scratch,
    reps: &mut Vec<u32>,
    sizes: &mut Vec<u64>,
) {
    if let [row] = rows {
        for (vv, &q) in row.iter().enumerate() {
            let q = q as usize;
            if scratch.stamp[q] != tag {
                scratch.stamp[q] = tag;
                scratch.slot[q] = reps.len() as u32;
                reps.push(vv as u32);
                sizes.push(0);
            }
            sizes[scratch.slot[q] as usize] += 1;
        }
        return;
    }
    scratch.multi.clear();
    for vv in 0..nv {
        let key: Vec<u32> = rows.iter().map(|r| r[vv]).collect();
        let k = *scratch.multi.entry(key).or_insert_with(|| {
            reps.push(vv as u32);
            sizes.push(0);
            (reps.len() - 1) as u32
        });
        sizes[k as usize] += 1;
    }
}

/// Cache of DFA successors per (DFA state, robot label) for all valuations.
pub(super) struct StepCache {
    pub(super) labels: Vec<u64>,
    pub(super) label_of: Vec<u32>,
    pub(super) rows: Vec<Option<Box<[u32]>>>,
}

impl StepCache {
    pub(super) fn row(&mut self, dfa: &Dfa, q: StateId, s: RobotStateId, robot_letter: &[u64], human_letter: &[u64]) {
        let li = self.label_of[s.0 as usize] as usize;
        let idx = q.0 as usize * self.labels.len() + li;
        if self.rows[idx].is_none() {
            let rl = robot_letter[s.0 as usize];
            self.rows[idx] = Some(human_letter.iter().map(|&h| dfa.step(q, h | rl).0).collect());
        }
    }

    pub(super) fn get(&self, q: StateId, s: RobotStateId) -> &[u32] {
        let li = self.label_of[s.0 as usize] as usize;
        self.rows[q.0 as usize * self.labels.len() + li].as_deref().expect("filled by row()")
    }
}
