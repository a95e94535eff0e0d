//! Simulated participants for sessions with several humans: one bot per
//! human, each seeing only its own advice. They play like the one-human
//! bots (with one human, the same inputs from the same seed), walk around
//! the other humans, and step aside now and then when blocked, so that two
//! humans meeting in a corridor do not wait for each other forever.

use layout::{HumanId, HumanInput, HumanMove, Inventory, Pose, Target, TrayId};

use super::index::{Crowd, CrowdOptions};
use super::log::{CrowdLog, CrowdResult};
use super::record::CrowdRecord;
use super::session::{CrowdError, CrowdOutcome, CrowdSession};
use crate::advice::Advice;
use crate::bots::{Bot, BotKind};
use crate::condition::Condition;
use crate::events::LogEnd;
use crate::rng::splitmix64;

/// A simulated participant for one human of a session with several.
#[derive(Clone, Debug)]
pub struct CrowdBot {
    kind: BotKind,
    rng: u64,
    human: usize,
    blocked_seen: u32,
}

impl CrowdBot {
    /// A bot of `kind` playing human `human` with its own seed.
    pub fn new(kind: BotKind, human: usize, seed: u64) -> CrowdBot {
        // The one-human bot's seeding, so one human plays as it would.
        CrowdBot { kind, rng: seed ^ 0x6a09_e667_f3bc_c908, human, blocked_seen: 0 }
    }

    fn unit(&mut self) -> f64 {
        (splitmix64(&mut self.rng) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<T: Copy>(&mut self, xs: &[T]) -> Option<T> {
        if xs.is_empty() { None } else { Some(xs[(splitmix64(&mut self.rng) % xs.len() as u64) as usize]) }
    }

    /// The own steps from `from` (next pose, move) that walk onto no cell another human stands on.
    fn free_moves(&self, session: &CrowdSession, from: Pose) -> Vec<(Pose, HumanMove)> {
        let c = session.crowd();
        let idx = &c.humans[self.human];
        let others: Vec<Pose> =
            session.state().humans.iter().enumerate().filter(|&(j, _)| j != self.human).map(|(_, &p)| p).collect();
        let Some(i) = idx.pose_index(from) else { return Vec::new() };
        idx.moves[i]
            .iter()
            .map(|&(w, m)| (idx.poses[w as usize], m))
            .filter(|(p, m)| !matches!(m, HumanMove::Move(_)) || !others.iter().any(|o| o.pos == p.pos))
            .collect()
    }

    fn towards(&mut self, session: &CrowdSession, from: Pose, goal: Target) -> Option<HumanInput> {
        let idx = &session.crowd().humans[self.human];
        let best = idx.distance(from, goal)?;
        if best == 0 {
            return None;
        }
        let all: Vec<HumanInput> = self
            .free_moves(session, from)
            .into_iter()
            .filter(|&(q, _)| idx.distance(q, goal) == Some(best - 1))
            .map(|(_, m)| m.input())
            .collect();
        self.pick(&all)
    }

    /// The input for the coming step, seeing the advice the session shows.
    pub fn choose(&mut self, session: &CrowdSession) -> HumanInput {
        let advice = session.advice().swap_remove(self.human);
        self.choose_with(session, advice)
    }

    /// The input for the coming step, seeing `advice`.
    pub fn choose_with(&mut self, session: &CrowdSession, advice: Advice) -> HumanInput {
        let c = session.crowd();
        let layout = c.kitchen().layout();
        let state = session.state();
        let h = self.human;
        let pose = state.humans[h];
        if pose.reach.is_some() {
            return HumanInput::None; // the automatic withdrawal
        }
        // A next move is never onto a partner's cell: a follower makes it.
        if let (Advice::NextMove { human_move }, BotKind::Compliant | BotKind::NextmoveFollower) = (&advice, self.kind)
        {
            return human_move.input();
        }
        // Blocked last step: step aside (or wait) half of the time.
        let blocked = state.counters[h].blocked;
        if blocked != self.blocked_seen {
            self.blocked_seen = blocked;
            if self.unit() < 0.5 {
                // Only walking: a reach could be one the advice forbids.
                let aside: Vec<HumanInput> = self
                    .free_moves(session, pose)
                    .into_iter()
                    .filter(|(_, m)| matches!(m, HumanMove::Move(_) | HumanMove::Wait))
                    .map(|(_, m)| m.input())
                    .collect();
                if let Some(i) = self.pick(&aside) {
                    return i;
                }
            }
        }
        let obey = match self.kind {
            BotKind::Compliant | BotKind::NextmoveFollower => true,
            BotKind::Ignorer => false,
            BotKind::Random => {
                let idx = &c.humans[h];
                let moves: Vec<HumanMove> =
                    idx.pose_index(pose).map(|i| idx.moves[i].iter().map(|m| m.1).collect()).unwrap_or_default();
                if moves.is_empty() {
                    return HumanInput::Wait;
                }
                let i = (splitmix64(&mut self.rng) % moves.len() as u64) as usize;
                return moves[i].input();
            }
            BotKind::Compliance(p) => advice.is_shown() && self.unit() < p,
        };
        let tray_of = |name: &str| -> Option<Target> {
            layout.trays.iter().position(|t| t.ingredient == name).map(|i| Target::Tray(TrayId(i as u8)))
        };
        if obey && let Advice::NextMove { human_move } = &advice {
            return human_move.input();
        }
        if obey
            && let Advice::LeastLimiting { forbidden, encouraged }
            | Advice::Text { forbidden, encouraged, .. }
            | Advice::Light { forbidden, encouraged }
            // A sound warns only of the forbidden trays one key away.
            | Advice::Sound { warn: forbidden, call: encouraged } = &advice
        {
            let wanted = encouraged.first().and_then(|e| tray_of(e));
            // With other humans around, a forbidden tray is no goal for now
            // (waiting at it could block a partner for good).
            let avoid: Vec<TrayId> = if c.num_humans() > 1 {
                forbidden
                    .iter()
                    .filter_map(|f| tray_of(f))
                    .filter_map(|t| match t {
                        Target::Tray(id) => Some(id),
                        Target::Plate => None,
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let plan = match wanted {
                Some(t) => self.towards(session, pose, t),
                None => self.play(session, pose, state.inventories[h], &avoid),
            };
            let input = plan.unwrap_or(HumanInput::Wait);
            // Never make a forbidden reach: wait instead.
            if let Some((next, _)) = layout.human_step_of(HumanId(h as u32), pose, input)
                && let Some(Target::Tray(t)) = next.reach
                && forbidden.contains(&layout.trays[t.0 as usize].ingredient)
            {
                return HumanInput::Wait;
            }
            return input;
        }
        self.play(session, pose, state.inventories[h], &[]).unwrap_or(HumanInput::Wait)
    }

    /// With several humans: a random step onto free floor half of the time
    /// (a detour around a partner, or out of its way), else `None`.
    fn wander(&mut self, session: &CrowdSession, from: Pose) -> Option<HumanInput> {
        if session.crowd().num_humans() == 1 || self.unit() >= 0.5 {
            return None;
        }
        let free: Vec<HumanInput> = self
            .free_moves(session, from)
            .into_iter()
            .filter(|(_, m)| matches!(m, HumanMove::Move(_)))
            .map(|(_, m)| m.input())
            .collect();
        self.pick(&free)
    }

    fn play(&mut self, session: &CrowdSession, from: Pose, inv: Inventory, avoid: &[TrayId]) -> Option<HumanInput> {
        if self.unit() < Bot::HESITATION {
            return Some(HumanInput::Wait);
        }
        let layout = session.crowd().kitchen().layout();
        let idx = &session.crowd().humans[self.human];
        if inv == layout.full_inventory() {
            return self.towards(session, from, Target::Plate).or_else(|| self.wander(session, from));
        }
        let missing: Vec<(u32, Target)> = (0..layout.trays.len())
            .filter(|&i| !inv.has(TrayId(i as u8)) && !avoid.contains(&TrayId(i as u8)))
            .filter_map(|i| {
                let goal = Target::Tray(TrayId(i as u8));
                idx.distance(from, goal).map(|d| (d, goal))
            })
            .collect();
        let Some(best) = missing.iter().map(|m| m.0).min() else { return self.wander(session, from) };
        let nearest: Vec<Target> = missing.iter().filter(|m| m.0 == best).map(|m| m.1).collect();
        let goal = self.pick(&nearest)?;
        self.towards(session, from, goal).or_else(|| self.wander(session, from))
    }
}

/// The joint advice's prohibitions that concern human `h` alone (cubes of
/// one positive literal of its own), as the advice a central controller
/// passes on to it.
fn own_part_of_joint(session: &CrowdSession, h: usize) -> Advice {
    let c = session.crowd();
    let k = c.kitchen();
    let state = session.state();
    let action = k.robot_action(state.robot, state.phase);
    let (crate::state::Phase::Task(q) | crate::state::Phase::Delivering(q)) = state.phase;
    let joint = k.advice[k.slot(state.robot, action, q)];
    if joint == crate::kitchen::NONE {
        return Advice::LeastLimiting { forbidden: Vec::new(), encouraged: Vec::new() };
    }
    let layout = k.layout();
    let own = &c.humans[h];
    let mut forbidden: Vec<TrayId> = Vec::new();
    for &(care, value) in &k.advice_bits[joint as usize].forbidden {
        for (t, &bit) in own.prop.iter().enumerate() {
            if bit != 0 && care == bit && value == bit && !forbidden.contains(&TrayId(t as u8)) {
                forbidden.push(TrayId(t as u8));
            }
        }
    }
    let mut encouraged: Vec<TrayId> = Vec::new();
    for &(care, value) in &k.advice_bits[joint as usize].encouraged {
        for (t, &bit) in own.prop.iter().enumerate() {
            if bit != 0 && value == bit && care & bit != 0 && !encouraged.contains(&TrayId(t as u8)) {
                encouraged.push(TrayId(t as u8));
            }
        }
    }
    forbidden.sort();
    encouraged.sort();
    let name = |t: &TrayId| layout.trays[t.0 as usize].ingredient.clone();
    Advice::LeastLimiting {
        forbidden: forbidden.iter().map(name).collect(),
        encouraged: encouraged.iter().map(name).collect(),
    }
}

/// Who decides the inputs of a simulated session.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Each bot, from its own part of the split.
    Split,
    /// Each bot from the joint advice's part that concerns it alone, and a
    /// controller that holds one back where their moves together break the
    /// joint assumption.
    Central,
}

/// Step `session` with its bots until `steps` steps (or 16 inputs in a row
/// that do nothing); every record into `keep`, or quietly without one.
fn drive(
    session: &mut CrowdSession,
    players: &mut [CrowdBot],
    steps: u32,
    mode: Mode,
    mut keep: Option<&mut Vec<CrowdRecord>>,
) {
    let k = players.len();
    let mut idle = 0;
    while session.state().steps < steps && idle < 16 {
        let now: &CrowdSession = session;
        let mut inputs: Vec<HumanInput> = match mode {
            // One advice computation for all bots (each reads its own).
            Mode::Split => players.iter_mut().zip(now.advice()).map(|(b, a)| b.choose_with(now, a)).collect(),
            Mode::Central => {
                players.iter_mut().enumerate().map(|(h, b)| b.choose_with(now, own_part_of_joint(now, h))).collect()
            }
        };
        if mode == Mode::Central {
            // While the joint valuation breaks the joint assumption, the last
            // involved human in this step's turn order waits.
            for _ in 0..k {
                let Some(h) = now.joint_conflict(&inputs, now.state().steps as usize % k) else { break };
                inputs[h] = HumanInput::Wait;
            }
        }
        let stepped = match keep.as_deref_mut() {
            Some(out) => match session.step(&inputs) {
                CrowdOutcome::Stepped(r) => {
                    out.push(*r);
                    true
                }
                CrowdOutcome::Ignored => false,
            },
            None => session.step_quiet(&inputs),
        };
        idle = if stepped { 0 } else { idle + 1 };
    }
}

/// The simulated participants of a session with `k` humans: `bots[i]`
/// plays human `i` (the last kind plays the rest); human 1 plays with the
/// session's seed, like a one-human bot, human `h` with
/// [`crate::participant_seed`]`(seed, h)`. What every simulated session
/// (and the studio's preview and play-test) seats.
pub fn players(bots: &[BotKind], k: usize, seed: u64) -> Vec<CrowdBot> {
    (0..k)
        .map(|h| {
            let kind = bots.get(h).or(bots.last()).copied().unwrap_or(BotKind::Compliant);
            // Human 1 plays with the session's seed, like a one-human bot.
            let s = if h == 0 { seed } else { crate::rng::participant_seed(seed, h as u64) };
            CrowdBot::new(kind, h, s)
        })
        .collect()
}

/// A simulated session with a log, from its start to its end line.
#[allow(clippy::too_many_arguments)]
fn logged(
    crowd: &std::sync::Arc<Crowd>,
    condition: Condition,
    bots: &[BotKind],
    seed: u64,
    session_id: &str,
    participant_ids: &[String],
    steps: u32,
    options: CrowdOptions,
    mode: Mode,
) -> Result<CrowdLog, CrowdError> {
    let mut session = CrowdSession::new(std::sync::Arc::clone(crowd), condition, seed, options)?;
    let mut log = CrowdLog::new(&session, seed, session_id, participant_ids);
    let mut players = players(bots, crowd.num_humans(), seed);
    drive(&mut session, &mut players, steps, mode, Some(&mut log.steps));
    let n = log.steps.len() as u32;
    log.end = Some(LogEnd::new(n as f64 * options.base.step_ms as f64, n));
    Ok(log)
}

/// The baseline of the split: the joint (unsplit) assumption followed by a
/// single controller of all humans. Each human's bot is told the joint
/// advice's prohibitions that concern it alone; what involves several
/// humans at once (both in the lettuce) the controller resolves by making
/// one of them wait (in turn, by step). Runs under `no-advice`, whose
/// violation rule is the joint assumption's.
pub fn simulate_central(
    crowd: &std::sync::Arc<Crowd>,
    bots: &[BotKind],
    seed: u64,
    session_id: &str,
    participant_ids: &[String],
    steps: u32,
    options: CrowdOptions,
) -> Result<CrowdLog, CrowdError> {
    logged(crowd, Condition::NoAdvice, bots, seed, session_id, participant_ids, steps, options, Mode::Central)
}

/// Run one simulated session with one bot per human (`bots[i]` plays human
/// `i`; one kind plays them all) for up to `steps` steps; its log, with an end line.
#[allow(clippy::too_many_arguments)]
pub fn simulate_crowd(
    crowd: &std::sync::Arc<Crowd>,
    condition: Condition,
    bots: &[BotKind],
    seed: u64,
    session_id: &str,
    participant_ids: &[String],
    steps: u32,
    options: CrowdOptions,
) -> Result<CrowdLog, CrowdError> {
    logged(crowd, condition, bots, seed, session_id, participant_ids, steps, options, Mode::Split)
}

/// [`simulate_crowd`] without a log: the same session (the same inputs,
/// the same state after every step), its per-human results from the
/// session's counters. What `adviser simulate` runs when no logs are kept.
#[allow(clippy::too_many_arguments)]
pub fn simulate_crowd_results(
    crowd: &std::sync::Arc<Crowd>,
    condition: Condition,
    bots: &[BotKind],
    seed: u64,
    session_id: &str,
    participant_ids: &[String],
    steps: u32,
    options: CrowdOptions,
) -> Result<Vec<CrowdResult>, CrowdError> {
    let k = crowd.num_humans();
    let mut session = CrowdSession::new(std::sync::Arc::clone(crowd), condition, seed, options)?;
    let mut players = players(bots, k, seed);
    drive(&mut session, &mut players, steps, Mode::Split, None);
    let s = session.state();
    Ok((0..k)
        .map(|h| {
            let c = &s.counters[h];
            CrowdResult {
                session_id: session_id.to_string(),
                human: h as u32 + 1,
                participant_id: participant_ids.get(h).cloned().unwrap_or_default(),
                condition,
                steps: s.steps,
                violations: c.violations,
                collisions: c.collisions,
                burgers: c.burgers,
                robot_burgers: s.robot_burgers,
                advice_shown: c.advice_shown,
                advice_followed: c.advice_followed,
                blocked: c.blocked,
                resets: s.resets,
                bot_rounds: 0,
                defaulted_rounds: 0,
                disconnects: 0,
            }
        })
        .collect())
}

/// One simulated session's identity: its generator seed, its id and its
/// humans' participant ids.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SimulatedSession {
    /// The session's seed.
    pub seed: u64,
    /// `s` and a 6-digit number.
    pub session_id: String,
    /// Per human, a 6-digit participant id (unique over the whole run).
    pub participant_ids: Vec<String>,
}

/// The `n` sessions of `k` humans of a simulated run seeded `seed`, as
/// `adviser simulate` and the Python package number them.
pub fn simulated_sessions(seed: u64, n: u32, k: usize) -> Vec<SimulatedSession> {
    let seeds: Vec<u64> = (0..n).map(|i| crate::rng::participant_seed(seed, i as u64)).collect();
    sessions_of(&seeds, k)
}

/// [`simulated_sessions`] for given session seeds.
pub fn sessions_of(seeds: &[u64], k: usize) -> Vec<SimulatedSession> {
    let session_ids = crate::rng::participant_ids(seeds);
    let human_seeds: Vec<u64> =
        seeds.iter().flat_map(|&s| (1..=k as u64).map(move |h| crate::rng::participant_seed(s, 1000 + h))).collect();
    let human_ids = crate::rng::participant_ids(&human_seeds);
    seeds
        .iter()
        .zip(session_ids)
        .enumerate()
        .map(|(i, (&seed, sid))| SimulatedSession {
            seed,
            session_id: format!("s{sid}"),
            participant_ids: human_ids[i * k..(i + 1) * k].to_vec(),
        })
        .collect()
}
