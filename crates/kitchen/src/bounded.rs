//! The bounded NextMove planner: the advised move decided as the session
//! steps, for kitchens whose exact policy is too large to tabulate (its
//! joint states grow with every subset of the trays). The rule
//! ([`tables::BOUNDED_RULE`]): among the human's moves that the safety
//! advice of the coming step allows (so the robot keeps its almost-sure
//! win: NextMove only ever strengthens the least-limiting advice), the one
//! after which the walk still ahead is shortest, ties to the first move in
//! the layout's order. The walk ahead is to the tray the robot asks help at
//! (the fairness advice of the step), else through the missing ingredients
//! to the plate, ordered by nearest neighbour and improved by 2-opt over the
//! exact walking distances of the grid. Deterministic: integers only, fixed
//! orders.

use layout::{HumanMove, Inventory, Pose, Target, TrayId};

/// What the rule needs beyond the kitchen's index, for one human: the
/// walking distance between targets and its trays' proposition bits.
#[derive(Clone, Debug)]
pub(crate) struct Bounded {
    /// `between[a][b]`: the fewest steps from reaching into target `a` to
    /// reaching into target `b` (targets: the trays, then the plate;
    /// `u32::MAX`: never).
    between: Vec<Vec<u32>>,
    /// Per tray: the human's proposition as a bit mask over
    /// `propositions.human` (0: none).
    tray_bits: Vec<u32>,
}

/// A distance that cannot be walked.
const FAR: u64 = u32::MAX as u64;

impl Bounded {
    /// The distances between targets, from the human's poses and the
    /// walking distances from each (`dist[target][pose]`), and its trays'
    /// proposition bits.
    pub(crate) fn new(poses: &[Pose], dist: &[Vec<u32>], tray_bits: Vec<u32>) -> Bounded {
        let targets = dist.len();
        let between = (0..targets)
            .map(|a| {
                let from: Vec<usize> = poses
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| p.reach == Some(target(a, targets)))
                    .map(|(i, _)| i)
                    .collect();
                (0..targets).map(|b| from.iter().map(|&i| dist[b][i]).min().unwrap_or(u32::MAX)).collect()
            })
            .collect();
        Bounded { between, tray_bits }
    }

    /// The advised move of a step (`None` when the safety advice allows
    /// no move).
    pub(crate) fn advise(&self, step: &Step<'_>) -> Option<HumanMove> {
        self.ranked(step).first().map(|r| r.1)
    }

    /// Every move the step's safety advice allows, as (cost, move, target
    /// pose index), cheapest first; among equal costs, in the layout's move
    /// order (so the first is [`Bounded::advise`]'s).
    pub(crate) fn ranked(&self, step: &Step<'_>) -> Vec<(u64, HumanMove, u32)> {
        let trays = step.dist.len() - 1;
        let help = helped_trays(&self.tray_bits, step.encouraged);
        let missing = self.missing(step, &help);
        let mut out: Vec<(u64, HumanMove, u32)> = Vec::with_capacity(step.moves.len());
        for &(w, m) in step.moves {
            let next = step.poses[w as usize];
            let sigma = layout::Layout::reach_tray(next.reach).map_or(0u32, |t| self.tray_bits[t.0 as usize]);
            if step.forbidden.iter().any(|&(care, value)| sigma & care == value) {
                continue;
            }
            let dist = |t: usize| step.dist[t][w as usize] as u64;
            let cost = if !help.is_empty() {
                help.iter().map(|&t| dist(t)).min().unwrap_or(FAR)
            } else {
                self.tour(dist, &missing, trays)
            };
            out.push((cost, m, w));
        }
        // Stable: equal costs keep the move order.
        out.sort_by_key(|r| r.0);
        out
    }

    /// The length of a walk from the candidate pose (`first`: its distance
    /// to each target) through every tray of `missing` and then to the plate
    /// (target `plate`): the order by nearest neighbour, then 2-opt.
    fn tour(&self, first: impl Fn(usize) -> u64, missing: &[usize], plate: usize) -> u64 {
        self.tour_order(first, missing, plate).0
    }

    /// [`Bounded::tour`]'s length and its order of the trays.
    fn tour_order(&self, first: impl Fn(usize) -> u64, missing: &[usize], plate: usize) -> (u64, Vec<usize>) {
        let d = |a: usize, b: usize| self.between[a][b] as u64;
        // Nearest neighbour from the pose (ties: the lower tray).
        let mut order: Vec<usize> = Vec::with_capacity(missing.len());
        let mut left: Vec<usize> = missing.to_vec();
        let mut at: Option<usize> = None;
        while !left.is_empty() {
            let dist = |t: usize| at.map_or_else(|| first(t), |a| d(a, t));
            let (i, _) = left.iter().enumerate().min_by_key(|&(_, &t)| (dist(t), t)).expect("not empty");
            let t = left.remove(i);
            order.push(t);
            at = Some(t);
        }
        // 2-opt: reverse a stretch while that shortens the walk (the start
        // at the pose and the end at the plate stay).
        let len = |o: &[usize]| -> u64 {
            let Some(&head) = o.first() else { return first(plate) };
            let inner: u64 = o.windows(2).map(|w| d(w[0], w[1])).sum();
            first(head).saturating_add(inner).saturating_add(d(o[o.len() - 1], plate))
        };
        let mut best = len(&order);
        let mut improved = true;
        let mut rounds = 0;
        while improved && rounds < 8 {
            improved = false;
            rounds += 1;
            for i in 0..order.len() {
                for j in i + 1..order.len() {
                    order[i..=j].reverse();
                    let l = len(&order);
                    if l < best {
                        best = l;
                        improved = true;
                    } else {
                        order[i..=j].reverse();
                    }
                }
            }
        }
        (best, order)
    }

    /// The target (trays, then the plate) the walk ahead from the step's
    /// own pose goes to first: the nearest tray the robot asks help at, else
    /// the first tray of the walk through the missing ones, else the plate
    /// (with every ingredient); `None` when the only trays still missing are
    /// put off (nothing to walk to now).
    pub(crate) fn goal(&self, step: &Step<'_>) -> Option<usize> {
        let trays = step.dist.len() - 1;
        let from = |t: usize| step.dist[t][step.from as usize] as u64;
        let help = helped_trays(&self.tray_bits, step.encouraged);
        if let Some(&t) = help.iter().min_by_key(|&&t| (from(t), t)) {
            return Some(t);
        }
        let missing = self.missing(step, &help);
        match self.tour_order(from, &missing, trays).1.first() {
            Some(&t) => Some(t),
            None if (0..trays).all(|t| step.inventory.has(TrayId(t as u8))) => Some(trays),
            None => None,
        }
    }

    /// The trays the walk ahead goes through: not held, not asked help at,
    /// not put off.
    fn missing(&self, step: &Step<'_>, help: &[usize]) -> Vec<usize> {
        (0..step.dist.len() - 1)
            .filter(|&t| !step.inventory.has(TrayId(t as u8)) && !help.contains(&t) && !step.put_off.contains(&t))
            .collect()
    }
}

/// Target number `i` of `targets` (the trays, then the plate).
fn target(i: usize, targets: usize) -> Target {
    if i + 1 == targets { Target::Plate } else { Target::Tray(TrayId(i as u8)) }
}

/// What one step's decision reads: the human's pose and its moves from it
/// (target pose index, move), the poses, the walking distances
/// (`dist[target][pose]`), the step's safety
/// and fairness advice as bit cubes `(care, value)`, the inventory and the
/// trays put off.
pub(crate) struct Step<'a> {
    /// The human's pose (index into `poses`).
    pub(crate) from: u32,
    pub(crate) moves: &'a [(u32, HumanMove)],
    pub(crate) poses: &'a [Pose],
    pub(crate) dist: &'a [Vec<u32>],
    pub(crate) forbidden: &'a [(u32, u32)],
    pub(crate) encouraged: &'a [(u32, u32)],
    pub(crate) inventory: Inventory,
    /// Trays left out of the walk ahead for now (with other humans around,
    /// the trays the step forbids: waiting at one could block a partner).
    pub(crate) put_off: &'a [usize],
}

/// The trays whose reaching-in the step's fairness advice encourages (the
/// robot asks help there).
fn helped_trays(tray_bits: &[u32], encouraged: &[(u32, u32)]) -> Vec<usize> {
    (0..tray_bits.len())
        .filter(|&t| {
            let bit = tray_bits[t];
            bit != 0 && encouraged.iter().any(|&(care, value)| care & value & bit != 0)
        })
        .collect()
}
