//! One walk over a cover's cubes for every language: which cubes are single
//! places, which need several at once or exclude others, which ask for a
//! place or cannot be met; a [`Grammar`] says each part in its language.

use tables::NamedCube;

use super::names::{Names, list};

/// What a language says for each part of an advice sentence.
pub(super) trait Grammar {
    /// "or" between alternatives.
    fn or(&self) -> &'static str;
    /// A place the human may reach into ("the patty tray").
    fn place(&self, names: &Names, prop: &str) -> String;
    /// A thing the robot asks help with ("the ketchup").
    fn thing(&self, names: &Names, prop: &str) -> String;
    /// A place to keep out of.
    fn keep(&self, names: &Names, prop: &str) -> String;
    /// Reaching into several places at once (or one).
    fn reach_all(&self, places: &[String]) -> String;
    /// Reaching into one of `places` (a list already joined).
    fn reach_one_of(&self, places: &str) -> String;
    /// Helping with several things at once (or one).
    fn help_all(&self, things: &[String]) -> String;
    /// "without reaching into" these places (empty for none).
    fn without(&self, places: &[String]) -> String;
    /// The forbidden sentence around its clauses (joined).
    fn dont(&self, clauses: &str) -> String;
    /// A cube of negations only: reach into one of these (joined).
    fn reach_now(&self, places: &str) -> String;
    /// A forbidden cover with the empty cube: nothing the human does helps.
    fn hopeless(&self) -> &'static str;
    /// The encouraged sentence around its clauses (joined).
    fn help_me(&self, clauses: &str) -> String;
    /// Keep out of these places for a moment.
    fn keep_out(&self, places: &[String]) -> String;
}

/// The sentence for a forbidden cover: the human must satisfy none of the cubes now.
pub(super) fn forbidden(g: &impl Grammar, cubes: &[NamedCube], names: &Names) -> String {
    let places = |ps: &[String]| ps.iter().map(|p| g.place(names, p)).collect::<Vec<_>>();
    let mut single: Vec<String> = Vec::new(); // one positive literal each: merged into one "reach into a or b"
    let mut clauses: Vec<String> = Vec::new();
    let mut required: Vec<String> = Vec::new();
    for c in cubes {
        match (c.pos.as_slice(), c.neg.is_empty()) {
            ([p], true) => single.push(g.place(names, p)),
            // Forbidding "none of these" asks for one of them.
            ([], false) => required.push(g.reach_now(&list(&places(&c.neg), g.or()))),
            ([], true) => return g.hopeless().to_string(),
            (pos, _) => clauses.push(format!("{}{}", g.reach_all(&places(pos)), g.without(&places(&c.neg)))),
        }
    }
    if !single.is_empty() {
        clauses.insert(0, g.reach_one_of(&list(&single, g.or())));
    }
    let mut out: Vec<String> = Vec::new();
    if !clauses.is_empty() {
        out.push(g.dont(&list(&clauses, g.or())));
    }
    out.extend(required);
    out.join(" ")
}

/// The sentence for an encouraged cover: the human is asked to satisfy one of the cubes.
pub(super) fn encouraged(g: &impl Grammar, cubes: &[NamedCube], names: &Names) -> String {
    let mut single: Vec<String> = Vec::new();
    let mut clauses: Vec<String> = Vec::new();
    let mut keep_out: Vec<String> = Vec::new();
    for c in cubes {
        match (c.pos.as_slice(), c.neg.is_empty()) {
            ([p], true) => single.push(g.thing(names, p)),
            ([], false) => keep_out.extend(c.neg.iter().map(|p| g.keep(names, p))),
            ([], true) => {}
            (pos, _) => {
                let things: Vec<String> = pos.iter().map(|p| g.thing(names, p)).collect();
                let away: Vec<String> = c.neg.iter().map(|p| g.place(names, p)).collect();
                clauses.push(format!("{}{}", g.help_all(&things), g.without(&away)));
            }
        }
    }
    if !single.is_empty() {
        clauses.insert(0, list(&single, g.or()));
    }
    let mut out: Vec<String> = Vec::new();
    if !clauses.is_empty() {
        out.push(g.help_me(&list(&clauses, g.or())));
    }
    if !keep_out.is_empty() {
        out.push(g.keep_out(&keep_out));
    }
    out.join(" ")
}
