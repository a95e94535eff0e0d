//! The direct construction: derivatives of canonical states over the shared
//! decision diagram, then minimisation.

use crate::dd::{FxHashMap, Node, Ref};
use crate::dfa::Dfa;
use crate::error::DfaError;
use crate::minimize::Raw;
use crate::progress::{MAX_ATOMS, Progression, ReadError, decode, encode};
use crate::stats::BuildStats;
use crate::syntax::Formula;

/// The direct construction of `f` over `props`: derivatives of canonical
/// states, then minimisation; [`DfaError::TooLarge`] beyond `max_nodes`
/// diagram nodes or states.
pub(crate) fn build(f: &Formula, props: Vec<String>, max_nodes: usize) -> Result<(Dfa, BuildStats), DfaError> {
    let vars: FxHashMap<String, u32> = props.iter().enumerate().map(|(i, p)| (p.clone(), i as u32)).collect();
    let mut pg = Progression::new();
    let init = pg.read(f, &vars, &mut FxHashMap::default()).map_err(|e| match e {
        ReadError::TooManyAtoms => DfaError::TooManyAtoms { limit: MAX_ATOMS },
    })?;

    // Breadth-first over the reachable states. A state is a state BDD;
    // terminals of the derivative diagrams are encoded state BDDs.
    let mut states: Vec<Ref> = vec![init];
    // Terminal payload (encoded state BDD) -> state number.
    const NONE: u32 = u32::MAX;
    let mut index: Vec<u32> = vec![NONE; pg.states.len() + 2];
    index[encode(init).payload() as usize] = 0;
    let mut roots = Vec::new();
    let mut seen_node: Vec<bool> = Vec::new();
    let mut stack = Vec::new();
    let mut i = 0;
    while i < states.len() {
        let root = pg.delta(states[i]);
        roots.push(root);
        if pg.letters.len() > max_nodes || pg.states.len() > max_nodes {
            return Err(DfaError::TooLarge { limit: max_nodes });
        }
        seen_node.resize(pg.letters.len(), false);
        stack.push(root);
        while let Some(r) = stack.pop() {
            if r.is_leaf() {
                let p = r.payload() as usize;
                if p >= index.len() {
                    index.resize(pg.states.len() + 2, NONE);
                }
                if index[p] == NONE {
                    index[p] = states.len() as u32;
                    states.push(decode(r.payload()));
                }
            } else if !seen_node[r.index()] {
                seen_node[r.index()] = true;
                let n = pg.letters.nodes[r.index()];
                stack.push(n.hi);
                stack.push(n.lo);
            }
        }
        i += 1;
    }

    // Compact the reachable part, terminals renamed to state indices.
    let mut compact: Vec<Ref> = vec![Ref::leaf(0); pg.letters.len()];
    let mut nodes: Vec<Node> = Vec::new();
    let rename = |r: Ref, compact: &[Ref]| {
        if r.is_leaf() { Ref::leaf(index[r.payload() as usize]) } else { compact[r.index()] }
    };
    for (k, n) in pg.letters.nodes.iter().enumerate() {
        if seen_node[k] {
            compact[k] = Ref::node(nodes.len() as u32);
            nodes.push(Node { var: n.var, lo: rename(n.lo, &compact), hi: rename(n.hi, &compact) });
        }
    }
    let raw = Raw {
        roots: roots.iter().map(|&r| rename(r, &compact)).collect(),
        accepting: states.iter().map(|&s| pg.accepts_empty(s)).collect(),
        nodes,
        initial: 0,
    };
    let mut stats = BuildStats {
        atoms: pg.num_atoms(),
        state_bdd_nodes: pg.states.len(),
        unminimised_states: states.len(),
        construction_nodes: pg.letters.len(),
        refinement_rounds: 0,
        components: 1,
        ..BuildStats::default()
    };
    drop(pg);
    let (dfa, rounds) = raw.minimize(props);
    stats.refinement_rounds = rounds;
    Ok((dfa, stats))
}
