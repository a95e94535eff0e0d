//! Cubes by proposition name: what advice forbids or encourages.

use serde::{Deserialize, Serialize};

/// A cube with its literals by proposition name.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NamedCube {
    /// Propositions that must be true.
    pub pos: Vec<String>,
    /// Propositions that must be false.
    pub neg: Vec<String>,
}

impl NamedCube {
    /// Whether the set of true propositions `truth` satisfies the cube.
    pub fn holds(&self, truth: impl Fn(&str) -> bool) -> bool {
        self.pos.iter().all(|p| truth(p)) && self.neg.iter().all(|p| !truth(p))
    }

    /// `a && !b`, or `true`.
    pub fn display(&self) -> String {
        let lits: Vec<String> = self.pos.iter().cloned().chain(self.neg.iter().map(|n| format!("!{n}"))).collect();
        if lits.is_empty() { "true".to_string() } else { lits.join(" && ") }
    }
}
