//! The game's own words (start screen, HUD, end screen), per language: the
//! study page hands them over (`window.adviserStudy.text`, the `[game]`
//! section of the study's language file); without a page (pilot mode) the
//! English ones below, which a test keeps equal to `assets/languages/en.toml`.

use std::collections::HashMap;

/// The English words, the `[game]` section of `assets/languages/en.toml`.
pub const ENGLISH: [(&str, &str); 66] = [
    ("title", "Make burgers with the robot"),
    (
        "intro",
        "You and the robot share a kitchen. Collect one of each ingredient{listed} from the trays and deliver your burger to your plate. Make as many burgers as you can together.",
    ),
    (
        "keys",
        "Arrow keys move you; press down above a tray to take from it, and left next to your plate to deliver. Space waits. Every time you move, the robot moves.",
    ),
    ("rule", "Never reach into the tray the robot is reaching into: you would collide, and everything resets.{help}"),
    ("help", " The robot needs your help with the {ingredients}: reach in while it does."),
    ("help_and", " and the "),
    ("lasts", "The game lasts {seconds} seconds."),
    ("legend_least_limiting", "The robot gives advice in a speech bubble:"),
    ("row_cross", "do not reach into this tray now"),
    ("row_help", "please come and help me here"),
    ("legend_text", "The robot tells you in words, in a speech bubble, what it needs, for example:"),
    ("quote", "\"{sentence}\""),
    ("legend_next_move", "The robot shows you your next move in a speech bubble:"),
    ("row_move", "press this arrow key (down above a tray: take from it)"),
    ("row_wait", "wait (space)"),
    ("legend_light", "The robot shows its advice with light on the trays (and with the lamp on its head):"),
    ("row_glow", "steady orange glow: do not reach into this tray now"),
    ("row_pulse", "pulsing blue light: please come and help me here"),
    ("legend_sound", "The robot gives its advice with sounds. Please keep your sound on:"),
    ("row_buzz", "a low buzz, from the side of a tray: your next step could reach into a tray you must not touch now"),
    ("row_call", "two rising notes, from the side of a tray: please come and help me there"),
    ("no_sound", "Sound cannot be played in this browser: you will not hear the robot's advice."),
    ("start", "Start"),
    ("continue", "Continue"),
    ("loading", "Loading..."),
    ("paused", "Paused - click or press a key to continue"),
    ("bad_link", "This study link is not valid"),
    ("bad_link_help", "Please check the link you were given, or contact the researchers."),
    ("over", "Thank you! The game is over."),
    ("saving", "Saving your game..."),
    ("your_pid", "Your participant id:"),
    ("download", "Download log"),
    ("burgers_you_robot", "Burgers: you {you}, robot {robot}"),
    ("enter_id", "Please enter this id in the questionnaire to continue."),
    ("your_ingredients", "Your ingredients"),
    ("robot_ingredients", "Robot's ingredients"),
    ("time_left", "Time left"),
    ("burgers", "Burgers"),
    ("you_robot", "you {you} / robot {robot}"),
    ("deliver", "deliver!"),
    ("room_title", "Make burgers with the robot and your partner"),
    (
        "room_intro",
        "You are cook {seat} ({colour}). Your partner, in another browser, is the other cook; the robot shares the kitchen with you both. Collect one of each ingredient{listed} and deliver the burger to your own plate.",
    ),
    ("colour_blue", "blue"),
    ("colour_orange", "orange"),
    (
        "room_keys",
        "Move with the arrow keys; Space waits. A step happens when you and your partner have both chosen (or shortly after the first of you has); the robot moves with you.",
    ),
    (
        "room_bubble",
        "The speech bubble headed by your figure is your advice: follow it. Reaching into the robot's tray, or against your advice, resets everything.",
    ),
    ("room_cross", "in your bubble: do not reach into this tray now"),
    ("ready", "Ready"),
    ("waiting_partner", "Waiting for your partner..."),
    ("in_your_bubble", "in your bubble: "),
    ("player_prefix", "player {n}: "),
    ("next_move", "your next move (down above a tray: take from it)"),
    ("wait", "wait"),
    (
        "shared_intro",
        "Two players and the robot share a kitchen. Each player collects one of each ingredient{listed} and delivers the burger to their own plate.",
    ),
    (
        "shared_keys",
        "Player 1 (blue) uses the arrow keys, Space waits; player 2 (orange) uses W, A, S, D, E waits. A step happens when both have chosen; the robot moves with you.",
    ),
    (
        "shared_bubble",
        "Each player has their own speech bubble, headed by their figure: follow yours. Reaching into the robot's tray, or against your advice, resets everything.",
    ),
    ("player_cross", "player {n}: do not reach into this tray now"),
    ("your_session_id", "Your session id:"),
    ("burgers_players", "Burgers: {players}, robot {robot}"),
    ("player_burgers", "player {n} {burgers}"),
    ("players_robot", "{players} / robot {robot}"),
    ("player_keys", "Player {n} ({keys})"),
    ("keys_arrows", "arrow keys, Space waits"),
    ("keys_wasd", "W A S D, E waits"),
    ("you_cook", "You, cook {n} (arrow keys)"),
    ("partner_cook", "Your partner, cook {n}"),
];

/// The words the game draws, by key.
#[derive(Clone, Debug)]
pub struct Words {
    map: HashMap<String, String>,
}

impl Default for Words {
    fn default() -> Words {
        Words { map: ENGLISH.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect() }
    }
}

impl Words {
    /// The English words with those of `given` (a JSON object of strings)
    /// over them; keys the game does not know are left out.
    pub fn with(given: &serde_json::Map<String, serde_json::Value>) -> Words {
        let mut w = Words::default();
        for (k, v) in given {
            if let (Some(slot), Some(text)) = (w.map.get_mut(k), v.as_str()) {
                *slot = text.to_string();
            }
        }
        w
    }

    /// The words under `key` (the key itself for one the game does not know).
    pub fn get<'a>(&'a self, key: &'a str) -> &'a str {
        self.map.get(key).map_or(key, String::as_str)
    }

    /// [`Words::get`] with each `{name}` replaced by its value.
    pub fn fill(&self, key: &str, values: &[(&str, &str)]) -> String {
        let mut out = self.get(key).to_string();
        for (name, value) in values {
            out = out.replace(&format!("{{{name}}}"), value);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_english_words_are_the_language_files() {
        let file = study::language::english().section_json("game");
        let file = file.as_object().expect("a table");
        let compiled: serde_json::Map<String, serde_json::Value> =
            ENGLISH.iter().map(|(k, v)| (k.to_string(), serde_json::Value::from(*v))).collect();
        assert_eq!(&compiled, file, "text.rs's ENGLISH must be en.toml's [game]");
    }

    #[test]
    fn given_words_replace_the_english_ones() {
        let de = study::language::Texts::shipped(kitchen::words::Language::German).section_json("game");
        let w = Words::with(de.as_object().unwrap());
        assert_eq!(w.get("start"), "Los");
        assert_eq!(w.fill("lasts", &[("seconds", "120")]), "Das Spiel dauert 120 Sekunden.");
        let mut partial = serde_json::Map::new();
        partial.insert("start".into(), "Go".into());
        partial.insert("unknown".into(), "x".into());
        let w = Words::with(&partial);
        assert_eq!((w.get("start"), w.get("ready"), w.get("unknown")), ("Go", "Ready", "unknown"));
    }
}
