//! Simulated participants that play through the same step function as
//! people: seeded and deterministic.

use layout::{HumanInput, HumanMove, Inventory, Pose, Target, TrayId};
use serde::{Deserialize, Serialize};

use crate::advice::Advice;
use crate::kitchen::Kitchen;
use crate::rng::splitmix64;
use crate::session::Session;

/// How a simulated participant behaves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BotKind {
    /// Plays for its own burger by shortest path, obeys every advice, and
    /// goes to help when fairness advice asks.
    Compliant,
    /// Makes the advised NextMove move (plays like `compliant` when none is shown).
    NextmoveFollower,
    /// Plays for its own burger and ignores all advice.
    Ignorer,
    /// Picks a possible move uniformly at random.
    Random,
    /// At each step with advice, obeys it with probability p (else ignores it).
    Compliance(f64),
}

/// A bot name that is not known.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown bot `{0}`; expected compliant, nextmove-follower, ignorer, random or compliance=P with 0 <= P <= 1")]
pub struct UnknownBot(pub String);

impl std::str::FromStr for BotKind {
    type Err = UnknownBot;
    fn from_str(s: &str) -> Result<BotKind, UnknownBot> {
        Ok(match s {
            "compliant" => BotKind::Compliant,
            "nextmove-follower" => BotKind::NextmoveFollower,
            "ignorer" => BotKind::Ignorer,
            "random" => BotKind::Random,
            _ => match s.strip_prefix("compliance=").and_then(|p| p.parse::<f64>().ok()) {
                Some(p) if (0.0..=1.0).contains(&p) => BotKind::Compliance(p),
                _ => return Err(UnknownBot(s.to_string())),
            },
        })
    }
}

impl std::fmt::Display for BotKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BotKind::Compliant => f.write_str("compliant"),
            BotKind::NextmoveFollower => f.write_str("nextmove-follower"),
            BotKind::Ignorer => f.write_str("ignorer"),
            BotKind::Random => f.write_str("random"),
            BotKind::Compliance(p) => write!(f, "compliance={p}"),
        }
    }
}

/// A simulated participant.
#[derive(Clone, Debug)]
pub struct Bot {
    kind: BotKind,
    rng: u64,
}

/// The inputs that start a shortest walk from `from` to a pose reaching `goal`.
fn towards_all(k: &Kitchen, from: Pose, goal: Target) -> Vec<HumanInput> {
    let Some(best) = k.human_distance(from, goal) else { return Vec::new() };
    if best == 0 {
        return Vec::new();
    }
    k.human_moves(from).filter(|&(q, _)| k.human_distance(q, goal) == Some(best - 1)).map(|(_, m)| m.input()).collect()
}

impl Bot {
    /// Probability that a playing (not advice-following) bot hesitates and waits a step.
    pub const HESITATION: f64 = 0.1;

    /// A bot of `kind` with its own seed.
    pub fn new(kind: BotKind, seed: u64) -> Bot {
        Bot { kind, rng: seed ^ 0x6a09_e667_f3bc_c908 }
    }

    /// The kind.
    pub fn kind(&self) -> BotKind {
        self.kind
    }

    fn unit(&mut self) -> f64 {
        (splitmix64(&mut self.rng) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<T: Copy>(&mut self, xs: &[T]) -> Option<T> {
        if xs.is_empty() { None } else { Some(xs[(splitmix64(&mut self.rng) % xs.len() as u64) as usize]) }
    }

    /// A shortest-walk input towards `goal`, ties broken at random.
    fn towards(&mut self, k: &Kitchen, from: Pose, goal: Target) -> Option<HumanInput> {
        let all = towards_all(k, from, goal);
        self.pick(&all)
    }

    /// The input for the coming step.
    pub fn choose(&mut self, session: &Session) -> HumanInput {
        let k = session.kitchen();
        let layout = k.layout();
        let state = session.state();
        if state.human.reach.is_some() {
            return HumanInput::None; // the automatic withdrawal
        }
        let advice = session.advice();
        let obey = match self.kind {
            BotKind::Compliant | BotKind::NextmoveFollower => true,
            BotKind::Ignorer => false,
            BotKind::Random => {
                let moves: Vec<HumanMove> = k.human_moves(state.human).map(|m| m.1).collect();
                let i = (splitmix64(&mut self.rng) % moves.len() as u64) as usize;
                return moves[i].input();
            }
            BotKind::Compliance(p) => advice.is_shown() && self.unit() < p,
        };
        let tray_of = |name: &str| -> Option<Target> {
            layout.trays.iter().position(|t| t.ingredient == name).map(|i| Target::Tray(TrayId(i as u8)))
        };
        if obey {
            match &advice {
                Advice::NextMove { human_move } => return human_move.input(),
                // (A sound's warnings are the forbidden trays one key away,
                // the only ones a step can reach into.)
                Advice::LeastLimiting { forbidden, encouraged }
                | Advice::Text { forbidden, encouraged, .. }
                | Advice::Light { forbidden, encouraged }
                | Advice::Sound { warn: forbidden, call: encouraged } => {
                    let wanted = encouraged.first().and_then(|e| tray_of(e));
                    let plan = match wanted {
                        Some(t) => self.towards(k, state.human, t),
                        None => self.play(k, state.human, state.human_inventory),
                    };
                    let input = plan.unwrap_or(HumanInput::Wait);
                    // Never make a forbidden reach: wait instead.
                    if let Some((pose, _)) = layout.human_step(state.human, input)
                        && let Some(Target::Tray(t)) = pose.reach
                        && forbidden.contains(&layout.trays[t.0 as usize].ingredient)
                    {
                        return HumanInput::Wait;
                    }
                    return input;
                }
                Advice::None => {}
            }
        }
        self.play(k, state.human, state.human_inventory).unwrap_or(HumanInput::Wait)
    }

    /// Play for the own burger, hesitating now and then.
    fn play(&mut self, k: &Kitchen, from: Pose, inv: Inventory) -> Option<HumanInput> {
        if self.unit() < Bot::HESITATION {
            return Some(HumanInput::Wait);
        }
        self.own_burger(k, from, inv)
    }

    /// Towards the nearest missing ingredient (ties at random), or the plate when complete.
    fn own_burger(&mut self, k: &Kitchen, from: Pose, inv: Inventory) -> Option<HumanInput> {
        let layout = k.layout();
        if inv == layout.full_inventory() {
            return self.towards(k, from, Target::Plate);
        }
        let missing: Vec<(u32, Target)> = (0..layout.trays.len())
            .filter(|&i| !inv.has(TrayId(i as u8)))
            .filter_map(|i| {
                let goal = Target::Tray(TrayId(i as u8));
                k.human_distance(from, goal).map(|d| (d, goal))
            })
            .collect();
        let best = missing.iter().map(|m| m.0).min()?;
        let nearest: Vec<Target> = missing.iter().filter(|m| m.0 == best).map(|m| m.1).collect();
        let goal = self.pick(&nearest)?;
        self.towards(k, from, goal)
    }
}
