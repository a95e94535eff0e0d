//! A kitchen as the studio's editor holds it (a grid of the scenario map's
//! characters, the trays, the humans, the robot's outcome probabilities),
//! and what it becomes: the study's task formula for it, and the scenario
//! file in the shipped format, with a comment for each part, that
//! `adviser synth` reads.
//!
//! The editor's characters are the scenario legend's: `.` floor, `#`
//! nothing, `R`/`r` the robot's start and plate, `H`/`h`, `I`/`i`, `J`/`j`
//! the humans' starts and plates, any other letter a tray.

use serde::Deserialize;

/// The humans' start and plate characters, in order.
pub const HUMAN_CELLS: [(char, char); 3] = [('H', 'h'), ('I', 'i'), ('J', 'j')];

/// One tray.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct DraftTray {
    /// Its character in the map.
    pub symbol: char,
    /// The ingredient's name (a proposition's stem: letters, digits, `_`).
    pub ingredient: String,
    /// The robot takes from it only while a human reaches in too.
    #[serde(default)]
    pub needs_help: bool,
    /// With several humans: only one of them reaches in at a time.
    #[serde(default)]
    pub one_at_a_time: bool,
}

/// The robot's outcome probabilities (absent: always succeeds).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
pub struct DraftRobot {
    /// A move goes where it was meant to (else the robot stays).
    pub move_succeeds: f64,
    /// A reach or a delivery is done (else nothing happens).
    pub interact_succeeds: f64,
}

/// A kitchen being designed.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct Draft {
    /// The scenario's id.
    pub id: String,
    /// Its title.
    pub title: String,
    /// Rows of the map, the top row first.
    pub map: Vec<String>,
    /// The trays, in the order the formula names them.
    pub trays: Vec<DraftTray>,
    /// How many humans (1 to 3): `H`/`h`, then `I`/`i`, then `J`/`j`.
    pub humans: usize,
    /// Cells `[x, y]` the robot reaches its plate from (empty: every adjacent floor cell).
    #[serde(default)]
    pub robot_plate_from: Vec<[u32; 2]>,
    /// Per human, the cells it reaches its plate from (empty: every adjacent floor cell).
    #[serde(default)]
    pub human_plate_from: Vec<Vec<[u32; 2]>>,
    /// The robot's outcome probabilities.
    #[serde(default)]
    pub robot: Option<DraftRobot>,
    /// The task as the researcher wrote it (`None`: the study's pattern for this kitchen).
    #[serde(default)]
    pub formula: Option<String>,
}

impl Draft {
    /// A human's proposition for tray `t` (`patty_h`, or `patty_h2` with several humans).
    fn human_prop(&self, ingredient: &str, j: usize) -> String {
        if self.humans <= 1 { format!("{ingredient}_h") } else { format!("{ingredient}_h{}", j + 1) }
    }

    /// `x_h` or `(x_h1 || x_h2)`: some human reaches into the tray.
    fn any_human(&self, ingredient: &str) -> String {
        let all: Vec<String> = (0..self.humans.max(1)).map(|j| self.human_prop(ingredient, j)).collect();
        if all.len() == 1 { all[0].clone() } else { format!("({})", all.join(" || ")) }
    }

    /// The study's task for this kitchen (paper Eq. 1-3): the robot takes
    /// every ingredient eventually, from a help tray only while a human
    /// reaches in too, never reaches into a tray a human reaches into, and
    /// (with several humans) a one-at-a-time tray holds one human's hand.
    /// Conjuncts, in tray order: goals first, then the safety parts.
    pub fn study_formula(&self) -> Vec<String> {
        let mut goals = Vec::new();
        let mut safety = Vec::new();
        for t in &self.trays {
            let x = &t.ingredient;
            if t.needs_help {
                goals.push(format!("F ({x}_r && {})", self.any_human(x)));
            } else {
                goals.push(format!("F {x}_r"));
                safety.push(format!("G !({x}_r && {})", self.any_human(x)));
            }
        }
        for t in self.trays.iter().filter(|t| t.one_at_a_time && self.humans > 1) {
            for a in 0..self.humans {
                for b in a + 1..self.humans {
                    safety.push(format!(
                        "G !({} && {})",
                        self.human_prop(&t.ingredient, a),
                        self.human_prop(&t.ingredient, b)
                    ));
                }
            }
        }
        goals.into_iter().chain(safety).collect()
    }

    /// The propositions the kitchen offers a formula: the robot's and each human's per tray, and the deliveries.
    pub fn propositions(&self) -> Vec<String> {
        let mut out = Vec::new();
        for t in &self.trays {
            out.push(format!("{}_r", t.ingredient));
            for j in 0..self.humans.max(1) {
                out.push(self.human_prop(&t.ingredient, j));
            }
        }
        out.push("delivery_r".into());
        for j in 0..self.humans.max(1) {
            out.push(if self.humans <= 1 { "delivery_h".into() } else { format!("delivery_h{}", j + 1) });
        }
        out
    }

    /// The scenario file: the shipped format (as `assets/scenarios` are
    /// written by hand), a comment for each part, the formula's conjuncts
    /// four to a line. With it, the byte offset where each map row's text
    /// starts (to place a mistake at its cell).
    pub fn to_toml(&self) -> (String, Vec<usize>) {
        let mut s = String::new();
        s.push_str(&format!("# {}: a kitchen designed in the adviser studio.\n", one_line(&self.title)));
        s.push_str("#\n# A scenario is a TOML file with an `id`, a `title`, the task `formula` (LTLf)\n");
        s.push_str("# and a `[kitchen]`, from which the robot MDP and the humans' grid model are\n# generated.\n");
        s.push_str(&format!("id = {}\ntitle = {}\n\n", quoted(&self.id), quoted(&self.title)));
        match &self.formula {
            Some(_) => s.push_str("# The robot's task, as the researcher wrote it.\n"),
            None => s.push_str(
                "# The robot's task (the study's pattern, paper Eq. 1-3): take every ingredient\n\
                 # once, from a help tray only while a human reaches in too, and never reach\n\
                 # into a tray a human reaches into.\n",
            ),
        }
        s.push_str("# Robot propositions: <ingredient>_r while it reaches into that tray, and\n");
        if self.humans <= 1 {
            s.push_str("# delivery_r at its plate. Human propositions: <ingredient>_h, delivery_h.\n");
        } else {
            s.push_str("# delivery_r at its plate. Human j's: <ingredient>_hj, delivery_hj.\n");
        }
        let formula = match &self.formula {
            Some(f) => f.trim().to_string(),
            None => {
                let parts = self.study_formula();
                parts.chunks(4).map(|c| c.join(" && ")).collect::<Vec<_>>().join(" &&\n")
            }
        };
        s.push_str(&format!("formula = \"\"\"\n{formula}\n\"\"\"\n\n[kitchen]\n"));
        let h = self.map.len();
        s.push_str(&format!(
            "# One string per row, the top of the screen first (that row is y = {}; the\n\
             # bottom row is y = 0). Legend:\n\
             #   .  floor (it belongs to whoever's start cell it is connected to)\n\
             #   #  nothing      R / r  robot start / plate\n",
            h.saturating_sub(1)
        ));
        for (j, (start, plate)) in HUMAN_CELLS.iter().enumerate().take(self.humans.max(1)) {
            s.push_str(&format!("#   {start} / {plate}  human {} start / plate\n", j + 1));
        }
        s.push_str("#   any other character: a tray from `trays` below\nmap = [\n");
        let mut rows_at = Vec::new();
        for (i, row) in self.map.iter().enumerate() {
            s.push_str("  \"");
            rows_at.push(s.len());
            s.push_str(row);
            s.push_str(&format!("\",  # y = {}\n", h - 1 - i));
        }
        s.push_str("]\ntrays = [\n");
        for t in &self.trays {
            let help = if t.needs_help { ", needs_help = true" } else { "" };
            s.push_str(&format!(
                "  {{ symbol = {}, ingredient = {}{help} }},\n",
                quoted(&t.symbol.to_string()),
                quoted(&t.ingredient)
            ));
        }
        s.push_str("]\n");
        if !self.robot_plate_from.is_empty() || self.human_plate_from.iter().any(|p| !p.is_empty()) {
            s.push_str("# Plates are reached only from these cells (by default: from every adjacent\n# floor cell of the owner).\n");
        }
        if !self.robot_plate_from.is_empty() {
            s.push_str(&format!("robot_plate_from = {}\n", cells(&self.robot_plate_from)));
        }
        if self.humans <= 1 {
            if let Some(p) = self.human_plate_from.first().filter(|p| !p.is_empty()) {
                s.push_str(&format!("human_plate_from = {}\n", cells(p)));
            }
        } else {
            s.push_str("humans = [\n");
            for (j, (start, plate)) in HUMAN_CELLS.iter().enumerate().take(self.humans) {
                let from = match self.human_plate_from.get(j).filter(|p| !p.is_empty()) {
                    Some(p) => format!(", plate_from = {}", cells(p)),
                    None => String::new(),
                };
                s.push_str(&format!("  {{ start = \"{start}\", plate = \"{plate}\"{from} }},\n"));
            }
            s.push_str("]\n");
        }
        match &self.robot {
            Some(r) => {
                s.push_str("\n# The outcome probabilities of the robot's actions.\n[robot]\n");
                s.push_str(&format!(
                    "move = {{ moved = {}, stayed = {} }}\n",
                    prob(r.move_succeeds),
                    prob(1.0 - r.move_succeeds)
                ));
                s.push_str(&format!(
                    "interact = {{ done = {}{} }}\n",
                    prob(r.interact_succeeds),
                    if r.interact_succeeds < 1.0 {
                        format!(", missed = {}", prob(1.0 - r.interact_succeeds))
                    } else {
                        String::new()
                    }
                ));
            }
            None => s.push_str(
                "\n# Optional outcome probabilities of the robot's actions (default: always succeed).\n\
                 # [robot]\n# move = { moved = 0.9, stayed = 0.1 }\n# interact = { done = 1.0 }\n",
            ),
        }
        (s, rows_at)
    }
}

/// A TOML basic string.
fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn one_line(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}

fn cells(cs: &[[u32; 2]]) -> String {
    format!("[{}]", cs.iter().map(|c| format!("[{}, {}]", c[0], c[1])).collect::<Vec<_>>().join(", "))
}

/// A probability as a short decimal (`0.9`, not `0.9000000000000001`).
fn prob(p: f64) -> String {
    let s = format!("{:.6}", p.clamp(0.0, 1.0));
    let s = s.trim_end_matches('0');
    if s.ends_with('.') { format!("{s}0") } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> Draft {
        let tray = |s: char, i: &str, h: bool| DraftTray {
            symbol: s,
            ingredient: i.into(),
            needs_help: h,
            one_at_a_time: false,
        };
        Draft {
            id: "burger-study".into(),
            title: "Burger kitchen of the RSS 2023 user study".into(),
            map: ["#hH##", ".....", "PBTKL", ".....", "#rR##"].map(String::from).to_vec(),
            trays: vec![
                tray('P', "patty", false),
                tray('B', "buns", false),
                tray('T', "tomato", false),
                tray('K', "ketchup", true),
                tray('L', "lettuce", false),
            ],
            humans: 1,
            robot_plate_from: vec![[2, 0]],
            human_plate_from: vec![vec![[2, 4]]],
            robot: None,
            formula: None,
        }
    }

    fn repo(path: &str) -> String {
        std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn the_study_kitchen_drawn_in_the_studio_is_the_shipped_one() {
        let (toml, rows_at) = study().to_toml();
        let drawn = layout::parse_scenario(&toml).unwrap_or_else(|e| panic!("{}", e.render("drawn.toml", &toml)));
        let shipped = layout::parse_scenario(&repo("assets/scenarios/burger-study.toml")).unwrap();
        // The same kitchen, and a formula of the same meaning: the same tables' counts and advice.
        assert_eq!(drawn.layout(), shipped.layout());
        let opts = synthesis::Options::default();
        let (a, b) = (synthesis::synthesize(&drawn, &opts).unwrap(), synthesis::synthesize(&shipped, &opts).unwrap());
        assert_eq!(a.tables.summary, b.tables.summary);
        assert_eq!((a.tables.advice.len(), a.tables.strategy.len()), (b.tables.advice.len(), b.tables.strategy.len()));
        assert_eq!(a.tables.kitchen, b.tables.kitchen, "the same grid model");
        // Each map row's text is where it says.
        assert_eq!(&toml[rows_at[2]..rows_at[2] + 5], "PBTKL");
        assert!(toml.contains("# y = 4") && toml.contains("robot_plate_from = [[2, 0]]"), "{toml}");
    }

    #[test]
    fn two_humans_get_their_cells_propositions_and_a_one_at_a_time_tray() {
        let mut d = study();
        d.humans = 2;
        d.map[0] = "#hHIi".into();
        d.trays[4].one_at_a_time = true;
        d.human_plate_from = vec![vec![], vec![[3, 4]]];
        let f = d.study_formula();
        assert!(f.contains(&"F (ketchup_r && (ketchup_h1 || ketchup_h2))".to_string()), "{f:?}");
        assert!(f.contains(&"G !(lettuce_h1 && lettuce_h2)".to_string()), "{f:?}");
        assert!(d.propositions().contains(&"delivery_h2".to_string()));
        let (toml, _) = d.to_toml();
        let s = layout::parse_scenario(&toml).unwrap_or_else(|e| panic!("{}", e.render("duo.toml", &toml)));
        let out = synthesis::synthesize(&s, &synthesis::Options::default()).unwrap();
        assert!(out.tables.humans.is_some());
        assert!(toml.contains("{ start = \"I\", plate = \"i\", plate_from = [[3, 4]] }"), "{toml}");
    }

    #[test]
    fn a_researchers_formula_and_the_robots_probabilities_are_written_as_given() {
        let mut d = study();
        d.formula = Some("F patty_r && F (ketchup_r && ketchup_h)".into());
        d.robot = Some(DraftRobot { move_succeeds: 0.9, interact_succeeds: 1.0 });
        d.title = "A \"quoted\" title".into();
        let (toml, _) = d.to_toml();
        assert!(toml.contains("move = { moved = 0.9, stayed = 0.1 }\ninteract = { done = 1.0 }"), "{toml}");
        assert!(toml.contains("title = \"A \\\"quoted\\\" title\""), "{toml}");
        let s = layout::parse_scenario(&toml).unwrap_or_else(|e| panic!("{}", e.render("f.toml", &toml)));
        assert_eq!(s.formula.trim(), "F patty_r && F (ketchup_r && ketchup_h)");
    }
}
