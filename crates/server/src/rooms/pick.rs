//! The matching rule, for this instance's lobby and the database's alike:
//! the first waiting participant (by arrival) that has `humans` of its kind
//! (pilots only with pilots of the same condition) from itself on, or has
//! waited past the lobby timeout, is matched with the next of its kind.

use kitchen::Condition;

/// The indices (ascending) of the group to match first in `waiting`
/// (first arrival first): `kind` is (pilot, forced condition),
/// `waited_long` says the lobby timeout has passed. `None`: nobody can be
/// matched now.
pub(super) fn group<T>(
    waiting: &[T],
    humans: usize,
    kind: impl Fn(&T) -> (bool, Option<Condition>),
    waited_long: impl Fn(&T) -> bool,
) -> Option<Vec<usize>> {
    for (i, w) in waiting.iter().enumerate() {
        let same: Vec<usize> = (i..waiting.len()).filter(|&j| kind(&waiting[j]) == kind(w)).take(humans).collect();
        if same.len() == humans || waited_long(w) {
            return Some(same);
        }
    }
    None
}

/// Every group [`group`] matches in turn, until nobody can be matched.
pub(super) fn groups<T>(
    waiting: &[T],
    humans: usize,
    kind: impl Fn(&T) -> (bool, Option<Condition>),
    waited_long: impl Fn(&T) -> bool,
) -> Vec<Vec<usize>> {
    let mut left: Vec<usize> = (0..waiting.len()).collect();
    let mut out = Vec::new();
    loop {
        let view: Vec<&T> = left.iter().map(|&i| &waiting[i]).collect();
        let Some(g) = group(&view, humans, |w| kind(w), |w| waited_long(w)) else { return out };
        let picked: Vec<usize> = g.iter().map(|&j| left[j]).collect();
        left.retain(|i| !picked.contains(i));
        out.push(picked);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type W = (bool, Option<Condition>, bool);

    fn run(w: &[W]) -> Vec<Vec<usize>> {
        groups(w, 2, |x| (x.0, x.1), |x| x.2)
    }

    #[test]
    fn pairs_by_arrival_pilots_with_pilots_of_their_condition_and_the_long_waiting_alone() {
        let p = Some(Condition::NoAdvice);
        let q = Some(Condition::LeastLimiting);
        assert_eq!(run(&[(false, None, false); 5]), vec![vec![0, 1], vec![2, 3]]);
        // A pilot is skipped by the others and waits for a pilot of its condition.
        let w = [(false, None, false), (true, p, false), (true, q, false), (false, None, false), (true, p, false)];
        assert_eq!(run(&w), vec![vec![0, 3], vec![1, 4]]);
        // Past the timeout: alone (with simulated partners), if nobody of its kind waits.
        let w = [(true, q, true), (false, None, false), (false, None, true)];
        assert_eq!(run(&w), vec![vec![0], vec![1, 2]]);
        assert!(run(&[(false, None, false)]).is_empty());
        // `group` gives the first of these.
        assert_eq!(group(&w, 2, |x| (x.0, x.1), |x| x.2), Some(vec![0]));
    }
}
