//! What a sentence calls each human proposition: a tray's ingredient or
//! the human's plate, and lists of places (`a`, `a or b`, `a, b or c`).

/// What each human proposition is about: a tray's ingredient, or the
/// human's plate (`None`).
#[derive(Clone, Debug, Default)]
pub struct Names {
    things: Vec<(String, Option<String>)>,
}

impl Names {
    /// From `(proposition, ingredient)` pairs; `None` is the human's plate.
    pub fn new<'a>(pairs: impl IntoIterator<Item = (&'a str, Option<&'a str>)>) -> Names {
        Names { things: pairs.into_iter().map(|(p, i)| (p.to_string(), i.map(str::to_string))).collect() }
    }

    /// The names of a kitchen: each tray's human proposition is about its
    /// ingredient, the plate's about the human's plate.
    pub fn of_layout(layout: &layout::Layout) -> Names {
        let tray = |i: usize| layout::Target::Tray(layout::TrayId(i as u8));
        let mut things: Vec<(String, Option<String>)> = layout
            .trays
            .iter()
            .enumerate()
            .map(|(i, t)| (layout.human_proposition(tray(i)), Some(t.ingredient.clone())))
            .collect();
        things.push((layout.human_proposition(layout::Target::Plate), None));
        Names { things }
    }

    /// The names of human `i`'s propositions (its trays, "your plate").
    pub fn of_human(layout: &layout::Layout, i: layout::HumanId) -> Names {
        let tray = |t: usize| layout::Target::Tray(layout::TrayId(t as u8));
        let mut things: Vec<(String, Option<String>)> = layout
            .trays
            .iter()
            .enumerate()
            .map(|(t, tr)| (layout.human_proposition_of(i, tray(t)), Some(tr.ingredient.clone())))
            .collect();
        things.push((layout.human_proposition_of(i, layout::Target::Plate), None));
        Names { things }
    }

    pub(super) fn thing(&self, prop: &str) -> Option<&Option<String>> {
        self.things.iter().find(|(p, _)| p == prop).map(|(_, t)| t)
    }

    /// "the patty tray", "your plate", or the proposition itself.
    pub(super) fn place(&self, prop: &str) -> String {
        match self.thing(prop) {
            Some(Some(i)) => format!("the {i} tray"),
            Some(None) => "your plate".to_string(),
            None => format!("`{prop}`"),
        }
    }

    /// "the ketchup", "your plate", or the proposition itself.
    pub(super) fn help(&self, prop: &str) -> String {
        match self.thing(prop) {
            Some(Some(i)) => format!("the {i}"),
            Some(None) => "your plate".to_string(),
            None => format!("`{prop}`"),
        }
    }
}

/// `a`, `a or b`, `a, b or c`.
pub(super) fn list(items: &[String], word: &str) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [init @ .., last] => format!("{} {word} {last}", init.join(", ")),
    }
}
