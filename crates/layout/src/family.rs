//! Generated kitchens in the shipped scenario format, for benches, tests and
//! `adviser synth --family`: `n` ingredient trays in one row between the
//! human's half and the robot's, one tray that needs the human's help, and
//! the study's task for each tray (take every ingredient, the help tray only
//! together with the human, never reach into a tray the human reaches into).

use std::fmt;

/// Why a family could not be generated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FamilyError {
    /// The name is not `kitchen:N` or `kitchen:N:K`.
    #[error("unknown family `{0}`: expected kitchen:N (N ingredients) or kitchen:N:K (and K humans)")]
    Name(String),
    /// Too few or too many ingredients.
    #[error("a kitchen family has {MIN_INGREDIENTS} to {MAX_INGREDIENTS} ingredients, not {0}")]
    Ingredients(usize),
    /// Too few or too many humans for the ingredients.
    #[error("a kitchen family with {0} ingredients has 1 to {1} humans (two top-row cells each), not {2}")]
    Humans(usize, usize, usize),
}

/// Fewest ingredients of a generated kitchen.
pub const MIN_INGREDIENTS: usize = 3;
/// Most ingredients of a generated kitchen (one map letter per tray).
pub const MAX_INGREDIENTS: usize = 24;

/// A member of the kitchen family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KitchenFamily {
    /// Ingredient trays.
    pub ingredients: usize,
    /// Humans: 1 to 8, at most half the ingredients.
    pub humans: usize,
    /// The tray that needs help (0-based, left to right).
    pub help: usize,
}

impl KitchenFamily {
    /// `n` ingredients and `k` humans, the help tray in the middle (tray `n / 2`).
    pub fn new(n: usize, k: usize) -> Result<KitchenFamily, FamilyError> {
        if !(MIN_INGREDIENTS..=MAX_INGREDIENTS).contains(&n) {
            return Err(FamilyError::Ingredients(n));
        }
        let most = (n / 2).min(crate::kitchen_map::MAX_KITCHEN_HUMANS);
        if k == 0 || k > most.max(1) {
            return Err(FamilyError::Humans(n, most.max(1), k));
        }
        Ok(KitchenFamily { ingredients: n, humans: k, help: n / 2 })
    }

    /// From `kitchen:N` or `kitchen:N:K`.
    pub fn parse(name: &str) -> Result<KitchenFamily, FamilyError> {
        let bad = || FamilyError::Name(name.to_string());
        let rest = name.strip_prefix("kitchen:").ok_or_else(bad)?;
        let mut parts = rest.split(':');
        let n: usize = parts.next().and_then(|p| p.parse().ok()).ok_or_else(bad)?;
        let k: usize = match parts.next() {
            None => 1,
            Some(p) => p.parse().map_err(|_| bad())?,
        };
        if parts.next().is_some() {
            return Err(bad());
        }
        KitchenFamily::new(n, k)
    }

    /// The scenario file (TOML), id `kitchen-N` (`kitchen-N-K` for several humans).
    pub fn scenario(&self) -> String {
        let id = if self.humans == 1 {
            format!("kitchen-{}", self.ingredients)
        } else {
            format!("kitchen-{}-{}", self.ingredients, self.humans)
        };
        let title = format!("Generated kitchen with {} ingredients, help at tray {}", self.ingredients, self.help + 1);
        if self.humans == 1 {
            row_kitchen(&id, &title, self.ingredients, self.help)
        } else {
            let title = format!("{title}, {} humans", self.humans);
            crowd_kitchen(&id, &title, self.ingredients, self.help, self.humans)
        }
    }
}

impl fmt::Display for KitchenFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.humans == 1 {
            write!(f, "kitchen:{}", self.ingredients)
        } else {
            write!(f, "kitchen:{}:{}", self.ingredients, self.humans)
        }
    }
}

/// The earlier generated kitchen with `n` ingredient trays in one row (3 to
/// 20), the help tray fourth (the last when `n == 3`), like the study's
/// ketchup: `generated_kitchen(5)` has the study's shape. Kept for
/// `adviser synth --generated N`; [`KitchenFamily`] puts the help tray in
/// the middle.
pub fn generated_kitchen(n: usize) -> String {
    assert!((3..=20).contains(&n), "3 to 20 ingredients");
    let help = if n > 3 { 3 } else { n - 1 };
    row_kitchen(&format!("generated-{n}"), &format!("Generated kitchen with {n} ingredients"), n, help)
}

/// A study-like kitchen: the human's start and plate above a row of `n`
/// trays, the robot's below, tray `help` needing help, and the study's task.
fn row_kitchen(id: &str, title: &str, n: usize, help: usize) -> String {
    let symbols: Vec<char> = ('A'..='Z').filter(|c| !"RH".contains(*c)).take(n).collect();
    let name = |i: usize| format!("ing{i}");
    let mut goals = Vec::new();
    let mut safety = Vec::new();
    for i in 0..n {
        if i == help {
            goals.push(format!("F ({0}_r && {0}_h)", name(i)));
        } else {
            goals.push(format!("F {}_r", name(i)));
            safety.push(format!("G !({0}_r && {0}_h)", name(i)));
        }
    }
    let formula = goals.into_iter().chain(safety).collect::<Vec<_>>().join(" && ");
    let pad = "#".repeat(n - 3);
    let floor = ".".repeat(n);
    let trays: Vec<String> = (0..n)
        .map(|i| {
            let help = if i == help { ", needs_help = true" } else { "" };
            format!("  {{ symbol = \"{}\", ingredient = \"{}\"{help} }},", symbols[i], name(i))
        })
        .collect();
    format!(
        "id = \"{id}\"\ntitle = \"{title}\"\nformula = \"{formula}\"\n\n[kitchen]\nmap = [\n  \"#hH{pad}\",\n  \"{floor}\",\n  \"{}\",\n  \"{floor}\",\n  \"#rR{pad}\",\n]\ntrays = [\n{}\n]\nrobot_plate_from = [[2, 0]]\nhuman_plate_from = [[2, 4]]\n",
        symbols.iter().collect::<String>(),
        trays.join("\n")
    )
}

/// [`row_kitchen`] with `k` humans side by side above the trays (human `j`'s
/// plate `a`, `b`, ... and start `1`, `2`, ... at `x = 2j, 2j + 1`), every
/// reach into a tray the robot reaches into forbidden for each human, help
/// from any human, and the last tray for one human at a time.
fn crowd_kitchen(id: &str, title: &str, n: usize, help: usize, k: usize) -> String {
    let symbols: Vec<char> = ('A'..='Z').filter(|c| !"RH".contains(*c)).take(n).collect();
    let name = |i: usize| format!("ing{i}");
    let any = |i: usize| (1..=k).map(|j| format!("{}_h{j}", name(i))).collect::<Vec<_>>().join(" || ");
    let mut goals = Vec::new();
    let mut safety = Vec::new();
    for i in 0..n {
        if i == help {
            goals.push(format!("F ({}_r && ({}))", name(i), any(i)));
        } else {
            goals.push(format!("F {}_r", name(i)));
            safety.push(format!("G !({}_r && ({}))", name(i), any(i)));
        }
    }
    let shared = n - 1;
    for a in 1..=k {
        for b in a + 1..=k {
            safety.push(format!("G !({0}_h{a} && {0}_h{b})", name(shared)));
        }
    }
    let formula = goals.into_iter().chain(safety).collect::<Vec<_>>().join(" && ");
    let plate = |j: usize| (b'a' + j as u8) as char;
    let mut top: Vec<char> = vec!['#'; n];
    for j in 0..k {
        top[2 * j] = plate(j);
        top[2 * j + 1] = char::from_digit(j as u32 + 1, 10).expect("at most 8 humans");
    }
    let floor = ".".repeat(n);
    let pad = "#".repeat(n - 3);
    let trays: Vec<String> = (0..n)
        .map(|i| {
            let help = if i == help { ", needs_help = true" } else { "" };
            format!("  {{ symbol = \"{}\", ingredient = \"{}\"{help} }},", symbols[i], name(i))
        })
        .collect();
    let humans: Vec<String> = (0..k)
        .map(|j| format!("  {{ start = \"{}\", plate = \"{}\", plate_from = [[{}, 4]] }},", j + 1, plate(j), 2 * j + 1))
        .collect();
    format!(
        "id = \"{id}\"\ntitle = \"{title}\"\nformula = \"{formula}\"\n\n[kitchen]\nmap = [\n  \"{}\",\n  \"{floor}\",\n  \"{}\",\n  \"{floor}\",\n  \"#rR{pad}\",\n]\ntrays = [\n{}\n]\nrobot_plate_from = [[2, 0]]\nhumans = [\n{}\n]\n",
        top.iter().collect::<String>(),
        symbols.iter().collect::<String>(),
        trays.join("\n"),
        humans.join("\n")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_scenario;

    #[test]
    fn every_member_parses_with_the_help_tray_in_the_middle() {
        for n in MIN_INGREDIENTS..=MAX_INGREDIENTS {
            let f = KitchenFamily::new(n, 1).unwrap();
            let s = parse_scenario(&f.scenario()).unwrap_or_else(|e| panic!("kitchen:{n}: {e:?}"));
            let trays = &s.layout().unwrap().trays;
            assert_eq!(trays.len(), n);
            assert_eq!(trays.iter().position(|t| t.needs_help), Some(n / 2));
            assert_eq!(s.human_propositions().len(), n + 1, "a tray each and the plate");
            assert_eq!(KitchenFamily::parse(&f.to_string()), Ok(f));
        }
    }

    #[test]
    fn members_with_several_humans_parse_with_numbered_propositions() {
        for (n, k) in [(4, 2), (8, 2), (12, 2), (16, 2), (6, 3), (10, 3), (16, 8)] {
            let f = KitchenFamily::parse(&format!("kitchen:{n}:{k}")).unwrap();
            let s = parse_scenario(&f.scenario()).unwrap_or_else(|e| panic!("{n} {k}: {e}\n{}", f.scenario()));
            let l = s.layout().unwrap();
            assert_eq!(l.num_humans(), k);
            assert_eq!(s.human_propositions().len(), k * (n + 1));
            assert!(s.formula.contains(&format!("ing{}_h1 && ing{}_h2", n - 1, n - 1)));
            assert_eq!(f.to_string(), format!("kitchen:{n}:{k}"));
        }
    }

    #[test]
    fn the_earlier_generated_kitchen_is_unchanged() {
        // Its scenario text pins the measurements of earlier versions.
        let s = generated_kitchen(5);
        assert!(s.starts_with("id = \"generated-5\"\n"));
        assert!(s.contains("formula = \"F ing0_r && F ing1_r && F ing2_r && F (ing3_r && ing3_h) && F ing4_r && G !(ing0_r && ing0_h) && G !(ing1_r && ing1_h) && G !(ing2_r && ing2_h) && G !(ing4_r && ing4_h)\""));
        parse_scenario(&s).unwrap();
    }

    #[test]
    fn bad_family_names_are_explained() {
        assert_eq!(KitchenFamily::parse("kitchen:12:1").unwrap().ingredients, 12);
        assert!(matches!(KitchenFamily::parse("kitchen"), Err(FamilyError::Name(_))));
        assert!(matches!(KitchenFamily::parse("arbiter:3"), Err(FamilyError::Name(_))));
        assert!(matches!(KitchenFamily::parse("kitchen:x"), Err(FamilyError::Name(_))));
        assert_eq!(KitchenFamily::parse("kitchen:2"), Err(FamilyError::Ingredients(2)));
        assert_eq!(KitchenFamily::parse("kitchen:25"), Err(FamilyError::Ingredients(25)));
        assert_eq!(KitchenFamily::parse("kitchen:8:5"), Err(FamilyError::Humans(8, 4, 5)));
        assert_eq!(KitchenFamily::parse("kitchen:8:0"), Err(FamilyError::Humans(8, 4, 0)));
        assert!(KitchenFamily::parse("kitchen:3:2").unwrap_err().to_string().contains("1 to 1 humans"));
        assert!(KitchenFamily::parse("kitchen:8:1:3").is_err());
    }
}
