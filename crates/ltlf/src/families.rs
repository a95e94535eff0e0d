//! Generated formula families for benchmarks and tests: the two scaling
//! families of the study shape and SYNTCOMP-style arbiter specifications.
//!
//! ```
//! use ltlf::{Dfa, families};
//!
//! // 2^n goal combinations and a collision sink.
//! assert_eq!(Dfa::from_formula(&families::study_shape(3))?.num_states(), 9);
//! // The arbiter's guarantees alone: 2^n + 3 states; under its assumption
//! // the specification is valid.
//! assert_eq!(Dfa::from_formula(&families::arbiter(4, false))?.num_states(), 19);
//! assert_eq!(Dfa::from_formula(&families::arbiter(4, true))?.num_states(), 1);
//! # Ok::<(), ltlf::DfaError>(())
//! ```

use crate::syntax::Formula;

fn p(name: String) -> Formula {
    Formula::prop(name)
}

/// `F a1 && ... && F an`: `2^n` states.
pub fn f_family(n: usize) -> Formula {
    Formula::and_all((1..=n).map(|i| p(format!("a{i}")).eventually()))
}

/// The study's shape, `F a1 && ... && F an && G !(a1 && b1) && ... &&
/// G !(an && bn)`: `2^n + 1` states.
pub fn study_shape(n: usize) -> Formula {
    let goals = (1..=n).map(|i| p(format!("a{i}")).eventually());
    let safety = (1..=n).map(|i| Formula::And(vec![p(format!("a{i}")), p(format!("b{i}"))]).not().always());
    Formula::and_all(goals.chain(safety))
}

/// A request/grant arbiter for `n` clients in the style of the SYNTCOMP
/// specifications of the LTLf-synthesis literature, over requests `r1..rn`,
/// grants `g1..gn` and a service signal `s`. Guarantees, in this order:
///
/// - `G(!X gi || ri)` for each client: a grant answers a request;
/// - `G` of `!X gi || !X gj` for every ordered pair `i != j`: mutual
///   exclusion;
/// - `!G F ri || G F X gi` for each client (on finite traces `G F X gi` is
///   unsatisfiable, so this says that the last letter has no request);
/// - `G((!X g1 && ... && !X gn) || s)`: grants only while the service is on.
///
/// With `assumption`, the guarantees are implied by
/// `G(!(s && !X g1 && ... && !X gn) || X s) && G F s`, which no finite trace
/// satisfies (its last letter would need `s` and `!s`), so the specification
/// is valid. Without it the antecedent is `true`, and the minimal DFA has
/// `2^n + 3` states.
pub fn arbiter(n: usize, assumption: bool) -> Formula {
    let r = |i: usize| p(format!("r{i}"));
    let xg = |i: usize| p(format!("g{i}")).next();
    let no_grant_next = || Formula::and_all((1..=n).map(|i| xg(i).not()));
    let mut guarantees: Vec<Formula> = (1..=n).map(|i| Formula::Or(vec![xg(i).not(), r(i)]).always()).collect();
    let exclusion = (1..=n)
        .flat_map(|i| (1..=n).filter(move |&j| j != i).map(move |j| (i, j)))
        .map(|(i, j)| Formula::Or(vec![xg(i).not(), xg(j).not()]));
    guarantees.push(Formula::and_all(exclusion).always());
    guarantees
        .extend((1..=n).map(|i| Formula::Or(vec![r(i).eventually().always().not(), xg(i).eventually().always()])));
    guarantees.push(Formula::Or(vec![no_grant_next(), p("s".into())]).always());
    let antecedent = if assumption {
        let s = || p("s".into());
        let hold = Formula::Or(vec![Formula::And(vec![s(), no_grant_next()]).not(), s().next()]).always();
        Formula::And(vec![hold, s().eventually().always()])
    } else {
        Formula::True
    };
    Formula::Implies(Box::new(antecedent), Box::new(Formula::and_all(guarantees)))
}
