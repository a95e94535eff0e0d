//! Integration tests of the synthesis crate: solver oracles, assumptions,
//! guarantees by simulation, NextMove replay, scenario errors, tables.

mod assumptions;
mod game_routes;
mod humans;
mod next_move;
mod scenarios;
mod simulation;
mod solver_oracle;

/// A small deterministic generator (splitmix64) for randomised tests.
pub struct Rng(pub u64);

impl Rng {
    /// Next 64 random bits.
    pub fn bits(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.bits() % n
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.bits() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A successor drawn by its probability.
pub fn sample(rng: &mut Rng, succ: &[(synthesis::P1Id, f64)]) -> synthesis::P1Id {
    let mut x = rng.unit();
    for &(t, p) in succ {
        if x < p {
            return t;
        }
        x -= p;
    }
    succ.last().unwrap().0
}

/// Path of a shipped scenario.
pub fn scenario_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenarios").join(name)
}

/// All shipped scenarios, sorted.
pub fn shipped() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenarios");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("scenario folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    out.sort();
    out
}
