//! Every key a scenario file takes, with its type, default and meaning (the
//! book's generated scenario-file reference), and [`KeyDoc`], the row type
//! the study file's key table shares.
//!
//! **Invariant:** [`SCENARIO_KEYS`] lists exactly the keys the parser
//! accepts, table by table (a test reads the parser's own list of expected
//! keys from its unknown-key error and compares).

/// One key of a TOML file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KeyDoc {
    /// The table it is in (`""` for the top level; `kitchen.trays[]` for an
    /// entry of an array of tables).
    pub table: &'static str,
    /// The key.
    pub key: &'static str,
    /// Its TOML type and range.
    pub kind: &'static str,
    /// Its default (`required` when it has none).
    pub default: &'static str,
    /// What it does.
    pub meaning: &'static str,
}

/// A row of a key table.
pub const fn key(
    table: &'static str,
    key: &'static str,
    kind: &'static str,
    default: &'static str,
    meaning: &'static str,
) -> KeyDoc {
    KeyDoc { table, key, kind, default, meaning }
}

/// The tables of `keys`, in order of first appearance.
pub fn tables_of(keys: &[KeyDoc]) -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for k in keys {
        if !out.contains(&k.table) {
            out.push(k.table);
        }
    }
    out
}

/// The tables where `keys` and a parser disagree, each with the keys
/// documented and the keys the parser expects. `refusal(table)` is the
/// parser's error message for a file with the unknown key `zz_unknown` in
/// that table; serde's message lists the keys it expects (`unknown field
/// `zz_unknown`, expected one of `a`, `b``), which is the parser's own list.
pub fn disagreements(keys: &[KeyDoc], refusal: impl Fn(&str) -> String) -> Vec<(String, Vec<String>, Vec<String>)> {
    let mut out = Vec::new();
    for table in tables_of(keys) {
        let mut documented: Vec<String> = keys.iter().filter(|k| k.table == table).map(|k| k.key.to_string()).collect();
        documented.sort();
        let message = refusal(table);
        let expected = match message.split_once("zz_unknown").and_then(|(_, rest)| rest.split_once("expected")) {
            Some((_, list)) => {
                let mut v: Vec<String> = list.split('`').skip(1).step_by(2).map(String::from).collect();
                v.sort();
                v
            }
            None => vec![format!("(no list of keys in: {message})")],
        };
        if documented != expected {
            out.push((table.to_string(), documented, expected));
        }
    }
    out
}

/// Every key of a scenario file, table by table.
pub const SCENARIO_KEYS: &[KeyDoc] = &[
    key("", "id", "string: letters, digits, `-`, `_`", "required", "The scenario's id (a study's `scenario`)."),
    key("", "title", "string", "the id", "A title for people."),
    key(
        "",
        "formula",
        "string: LTLf",
        "required",
        "The robot's task over `<ingredient>_r`, `delivery_r`, `<ingredient>_h`, `delivery_h` (kitchens).",
    ),
    key("", "kitchen", "table", "either this or `mdp`", "A kitchen map: the robot's MDP and the human's rules follow."),
    key("", "robot", "table", "always succeed", "Outcome probabilities of the robot's actions in a kitchen."),
    key("", "mdp", "table", "either this or `kitchen`", "An explicit robot MDP."),
    key(
        "kitchen",
        "map",
        "array of strings, top row first",
        "required",
        "`.` floor, `#` nothing, `R`/`H` robot/human start, `r`/`h` their plates, other letters trays.",
    ),
    key("kitchen", "trays", "array of tables", "required", "The trays, one per letter of the map (below)."),
    key(
        "kitchen",
        "robot_plate_from",
        "array of `[x, y]`",
        "every floor cell next to the plate",
        "The cells the robot reaches its plate from (`y = 0` is the bottom row).",
    ),
    key(
        "kitchen",
        "human_plate_from",
        "array of `[x, y]`",
        "every floor cell next to the plate",
        "The cells the human reaches its plate from (one human).",
    ),
    key("kitchen", "humans", "array of tables", "one human, `H` and `h`", "Several humans (below)."),
    key("kitchen.trays[]", "symbol", "string: one letter", "required", "The tray's letter on the map."),
    key(
        "kitchen.trays[]",
        "ingredient",
        "string",
        "required",
        "Its ingredient: the propositions are `<ingredient>_r` and `_h`.",
    ),
    key("kitchen.trays[]", "needs_help", "boolean", "false", "The robot takes it only while a human reaches in too."),
    key("kitchen.humans[]", "start", "string: one letter", "required", "The human's start on the map."),
    key("kitchen.humans[]", "plate", "string: one letter", "required", "The human's plate on the map."),
    key(
        "kitchen.humans[]",
        "plate_from",
        "array of `[x, y]`",
        "every floor cell next to the plate",
        "The cells this human reaches its plate from.",
    ),
    key(
        "robot",
        "move",
        "table: outcome = probability",
        "`{ moved = 1.0 }`",
        "A move's outcomes: `moved`, `stayed`; they sum to 1.",
    ),
    key(
        "robot",
        "interact",
        "table: outcome = probability",
        "`{ done = 1.0 }`",
        "A reach's outcomes: `done`, `missed`; they sum to 1.",
    ),
    key("mdp", "initial", "string: a state's name", "required", "The robot's first state."),
    key(
        "mdp",
        "robot_propositions",
        "array of strings",
        "the states' labels, sorted",
        "The robot's propositions, in bit order.",
    ),
    key(
        "mdp",
        "human_propositions",
        "array of strings",
        "required",
        "The human's propositions (`_h`, or `_h1`, `_h2`, ...).",
    ),
    key("mdp", "states", "array of tables", "required", "The states (below)."),
    key("mdp.states[]", "name", "string", "required", "The state's name."),
    key("mdp.states[]", "labels", "array of strings", "none", "The robot propositions true in it."),
    key("mdp.states[]", "actions", "array of tables", "required", "Its actions (below)."),
    key("mdp.states[].actions[]", "name", "string", "required", "The action's name."),
    key(
        "mdp.states[].actions[]",
        "outcomes",
        "table: state = probability",
        "required",
        "Where it leads, with what probability; they sum to 1.",
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    const KITCHEN: &str =
        "id = \"k\"\nformula = \"F bread_r\"\n[kitchen]\nmap = [\"hH\", \"..\", \"B#\", \"..\", \"rR\"]\n";
    const MDP: &str = "id = \"m\"\nformula = \"F a_r\"\n[mdp]\ninitial = \"s\"\nhuman_propositions = [\"b_h\"]\n";

    /// A scenario with `zz_unknown = 1` in `table`.
    fn probe(table: &str) -> String {
        let tray = "{ symbol = \"B\", ingredient = \"bread\" }";
        match table {
            "" => format!("zz_unknown = 1\n{KITCHEN}trays = [{tray}]\n"),
            "kitchen" => format!("{KITCHEN}zz_unknown = 1\ntrays = [{tray}]\n"),
            "kitchen.trays[]" => {
                format!("{KITCHEN}trays = [{{ symbol = \"B\", ingredient = \"bread\", zz_unknown = 1 }}]\n")
            }
            "kitchen.humans[]" => {
                format!("{KITCHEN}trays = [{tray}]\nhumans = [{{ start = \"H\", plate = \"h\", zz_unknown = 1 }}]\n")
            }
            "robot" => format!("{KITCHEN}trays = [{tray}]\n[robot]\nzz_unknown = 1\n"),
            "mdp" => format!("{MDP}zz_unknown = 1\n"),
            "mdp.states[]" => format!("{MDP}[[mdp.states]]\nname = \"s\"\nzz_unknown = 1\n"),
            "mdp.states[].actions[]" => {
                format!("{MDP}[[mdp.states]]\nname = \"s\"\nactions = [{{ name = \"a\", zz_unknown = 1 }}]\n")
            }
            other => panic!("no probe for table {other}"),
        }
    }

    #[test]
    fn the_key_table_lists_exactly_the_keys_the_parser_takes() {
        let refusal = |table: &str| crate::parse_scenario(&probe(table)).err().map(|e| e.message).unwrap_or_default();
        assert_eq!(disagreements(SCENARIO_KEYS, refusal), []);
    }

    #[test]
    fn a_key_the_table_misses_or_invents_is_a_disagreement() {
        let refusal = |_: &str| "unknown field `zz_unknown`, expected one of `a`, `b`".to_string();
        let missing = [key("", "a", "", "", "")];
        assert_eq!(disagreements(&missing, refusal), [("".into(), vec!["a".into()], vec!["a".into(), "b".into()])]);
        let exact = [key("", "b", "", "", ""), key("", "a", "", "", "")];
        assert!(disagreements(&exact, refusal).is_empty());
        assert_eq!(disagreements(&exact, |_| "a syntax error".into()).len(), 1, "no list is no agreement");
    }

    #[test]
    fn tables_keep_their_first_order() {
        let keys = [key("", "a", "", "", ""), key("t", "b", "", "", ""), key("", "c", "", "", "")];
        assert_eq!(tables_of(&keys), ["", "t"]);
    }
}
