//! Advice in German words: the same covers as the English sentences, in
//! German grammar. A tray is "das Fach mit ..." (the ingredient in the
//! dative, with its article), which every ingredient fits, so the sentence
//! needs no gender of its own for the tray; the plate is "dein Teller".
//! "Reach into" becomes a prepositional phrase per place ("ins Fach mit
//! dem Patty", "zu deinem Teller"), "keep out of" one with "von", "help
//! with" one with "mit".

use tables::NamedCube;

use super::names::{Names, list};

/// The ingredient in the dative with its article, as "mit" takes it
/// ("dem Patty", "den Brötchen"); an ingredient this table does not know
/// keeps its own name, without an article.
pub fn dative(ingredient: &str) -> String {
    match ingredient {
        "patty" => "dem Patty",
        "buns" => "den Brötchen",
        "tomato" => "den Tomaten",
        "ketchup" => "dem Ketchup",
        "lettuce" => "dem Salat",
        "cheese" => "dem Käse",
        "ham" => "dem Schinken",
        "bread" => "dem Brot",
        other => return other.to_string(),
    }
    .to_string()
}

/// The ingredient's German name, as a list on a screen shows it ("Brötchen").
pub fn name(ingredient: &str) -> String {
    match ingredient {
        "patty" => "Patty",
        "buns" => "Brötchen",
        "tomato" => "Tomaten",
        "ketchup" => "Ketchup",
        "lettuce" => "Salat",
        "cheese" => "Käse",
        "ham" => "Schinken",
        "bread" => "Brot",
        other => return other.to_string(),
    }
    .to_string()
}

/// "ins Fach mit dem Patty", "zu deinem Teller", or the proposition itself.
fn into(names: &Names, prop: &str) -> String {
    match names.thing(prop) {
        Some(Some(i)) => format!("ins Fach mit {}", dative(i)),
        Some(None) => "zu deinem Teller".to_string(),
        None => format!("`{prop}`"),
    }
}

/// German.
struct German;

impl super::grammar::Grammar for German {
    fn or(&self) -> &'static str {
        "oder"
    }
    fn place(&self, names: &Names, prop: &str) -> String {
        into(names, prop)
    }
    /// "mit dem Ketchup", "mit deinem Teller".
    fn thing(&self, names: &Names, prop: &str) -> String {
        match names.thing(prop) {
            Some(Some(i)) => format!("mit {}", dative(i)),
            Some(None) => "mit deinem Teller".to_string(),
            None => format!("mit `{prop}`"),
        }
    }
    /// "vom Fach mit dem Schinken", "von deinem Teller".
    fn keep(&self, names: &Names, prop: &str) -> String {
        match names.thing(prop) {
            Some(Some(i)) => format!("vom Fach mit {}", dative(i)),
            Some(None) => "von deinem Teller".to_string(),
            None => format!("von `{prop}`"),
        }
    }
    fn reach_all(&self, places: &[String]) -> String {
        together(places)
    }
    fn reach_one_of(&self, places: &str) -> String {
        places.to_string()
    }
    fn help_all(&self, things: &[String]) -> String {
        together(things)
    }
    /// ", ohne ins Fach mit dem Schinken zu greifen" (empty without places).
    fn without(&self, places: &[String]) -> String {
        if places.is_empty() { String::new() } else { format!(", ohne {} zu greifen", list(places, "oder")) }
    }
    fn dont(&self, clauses: &str) -> String {
        format!("Bitte greif jetzt nicht {clauses}.")
    }
    fn reach_now(&self, places: &str) -> String {
        format!("Bitte greif jetzt {places}.")
    }
    fn hopeless(&self) -> &'static str {
        "Bitte warte: Was du jetzt auch tust, ich kann meine Aufgabe nicht beenden."
    }
    fn help_me(&self, clauses: &str) -> String {
        format!("Bitte komm und hilf mir {clauses}.")
    }
    fn keep_out(&self, places: &[String]) -> String {
        format!("Bitte halte dich einen Moment {} fern.", list(places, "und"))
    }
}

/// "gleichzeitig A und B" for several, the one alone.
fn together(phrases: &[String]) -> String {
    if phrases.len() > 1 { format!("gleichzeitig {}", list(phrases, "und")) } else { list(phrases, "und") }
}

/// The German sentence for a forbidden cover.
pub fn forbidden(cubes: &[NamedCube], names: &Names) -> String {
    super::grammar::forbidden(&German, cubes, names)
}

/// The German sentence for an encouraged cover.
pub fn encouraged(cubes: &[NamedCube], names: &Names) -> String {
    super::grammar::encouraged(&German, cubes, names)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::words::tests::{cube, names};

    #[test]
    fn every_shape_of_cover_reads_as_german() {
        let n = names();
        let cases = [
            (forbidden(&[cube(&["cheese_h"], &[])], &n), "Bitte greif jetzt nicht ins Fach mit dem Käse."),
            (
                forbidden(&[cube(&["cheese_h"], &[]), cube(&["ham_h"], &[]), cube(&["bread_h"], &[])], &n),
                "Bitte greif jetzt nicht ins Fach mit dem Käse, ins Fach mit dem Schinken oder ins Fach mit dem Brot.",
            ),
            (
                forbidden(&[cube(&["cheese_h", "ham_h"], &[])], &n),
                "Bitte greif jetzt nicht gleichzeitig ins Fach mit dem Käse und ins Fach mit dem Schinken.",
            ),
            (
                forbidden(&[cube(&["cheese_h"], &["ham_h", "plate_h"])], &n),
                "Bitte greif jetzt nicht ins Fach mit dem Käse, ohne ins Fach mit dem Schinken oder zu deinem Teller zu greifen.",
            ),
            (forbidden(&[cube(&[], &["ketchup_h"])], &n), "Bitte greif jetzt ins Fach mit dem Ketchup."),
            (
                forbidden(&[cube(&[], &[])], &n),
                "Bitte warte: Was du jetzt auch tust, ich kann meine Aufgabe nicht beenden.",
            ),
            (encouraged(&[cube(&["ketchup_h"], &[])], &n), "Bitte komm und hilf mir mit dem Ketchup."),
            (
                encouraged(&[cube(&["ketchup_h"], &[]), cube(&["cheese_h"], &[])], &n),
                "Bitte komm und hilf mir mit dem Ketchup oder mit dem Käse.",
            ),
            (
                encouraged(&[cube(&["plate_h", "ketchup_h"], &["cheese_h"])], &n),
                "Bitte komm und hilf mir gleichzeitig mit deinem Teller und mit dem Ketchup, ohne ins Fach mit dem Käse zu greifen.",
            ),
            (encouraged(&[cube(&[], &["ham_h"])], &n), "Bitte halte dich einen Moment vom Fach mit dem Schinken fern."),
        ];
        for (got, want) in cases {
            assert_eq!(got, want);
        }
    }
}
