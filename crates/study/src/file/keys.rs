//! Every key a study file takes, with its type, default and meaning: the
//! source of the book's generated study-file reference (rows of
//! `layout::keys::KeyDoc`, as the scenario file's).
//!
//! **Invariant:** the table lists exactly the keys the parser accepts, table
//! by table (a test reads the parser's own list of expected keys from its
//! unknown-key error and compares).

pub use layout::keys::KeyDoc;
use layout::keys::key as k;

/// Every key, table by table, in the order the book lists them.
pub const STUDY_KEYS: &[KeyDoc] = &[
    k(
        "",
        "id",
        "string: letters, digits, `-`, `_`",
        "required",
        "The study's id (in exports and the researcher page).",
    ),
    k("", "title", "string", "required", "The title every page shows."),
    k("", "scenario", "string: a scenario id", "required", "The kitchen: `assets/scenarios/<id>.toml`."),
    k(
        "",
        "conditions",
        "array of condition names",
        "required",
        "`least-limiting`, `next-move`, `no-advice`, `text`, `light`, `sound`: each once, at least one.",
    ),
    k("", "duration_s", "integer, 10 to 3600", "required", "The game's length in active seconds."),
    k("", "consent", "string", "required", "Markdown, inline or a `.md` file beside the study file."),
    k("", "completion_code", "string", "a fresh code per session", "One completion code for everyone."),
    k(
        "",
        "completion_url",
        "string with `{code}`",
        "none",
        "Where a finished participant is sent (`{code}` is the completion code).",
    ),
    k(
        "",
        "max_participants",
        "integer",
        "no cap",
        "Finished plus in progress (abandoned ones do not count); then `study_full`.",
    ),
    k(
        "",
        "abandon_after_s",
        "integer",
        "max(1800, 2 x duration_s)",
        "An unfinished session idle this long is abandoned.",
    ),
    k("", "allow_condition_override", "boolean", "false", "Honour an unsigned `?condition=` (off: it is ignored)."),
    k(
        "",
        "sessions_per_minute",
        "integer, 0 for no limit",
        "20",
        "New sessions per client address and minute (loopback is never limited).",
    ),
    k(
        "",
        "unstarted_expire_s",
        "integer",
        "600",
        "A session that has posted no step stops counting toward balance and the cap after this.",
    ),
    k(
        "",
        "humans",
        "integer, 2 or more",
        "1",
        "Humans per game: rooms, each participant in their own browser (the scenario's humans).",
    ),
    k("", "lobby_timeout_s", "integer", "180", "Unmatched this long: play with a simulated partner (rooms)."),
    k(
        "",
        "round_deadline_ms",
        "integer",
        "1000",
        "A round resolves this long after its first move; a seat without a move waits (rooms).",
    ),
    k(
        "",
        "reconnect_grace_s",
        "integer",
        "15",
        "A seat whose participant has left waits this long, then the bot plays it (rooms).",
    ),
    k(
        "",
        "start_timeout_s",
        "integer",
        "30",
        "A matched room's clock starts when every seat is ready, or this long after matching (rooms).",
    ),
    k(
        "",
        "simulated_partner",
        "string: a bot name",
        "`compliant`",
        "Who plays a simulated partner and an empty seat (any `adviser simulate --bot` name).",
    ),
    k(
        "",
        "next_move_planner",
        "`any` or `exact`",
        "`any`",
        "`exact`: next-move advice only from the exact policy (a kitchen past its budget is refused).",
    ),
    k("", "questionnaire", "string: a file", "the paper's", "The lab's own questionnaire file (TOML)."),
    k("", "bonus", "table", "none", "Bonuses for `bonuses.csv` (below)."),
    k(
        "",
        "trusted_proxies",
        "array of addresses or CIDR ranges",
        "none",
        "Reverse proxies whose `Forwarded` / `X-Forwarded-For` give the client's address.",
    ),
    k("", "base_path", "string: `/name`", "the root", "Serve everything under this path (`--base-path` overrides it)."),
    k("", "outcomes", "table of tables", "none", "Each other end of a session: its own code or redirect (below)."),
    k("", "time_limit_s", "integer", "no limit", "A session not finished this long after consent ends as `timed-out`."),
    k(
        "",
        "sound_check_tries",
        "integer, 0 to 10",
        "3",
        "Tries of the sound check before a `sound` session's game (0: no sound check).",
    ),
    k(
        "",
        "backup_every_s",
        "integer",
        "no backups",
        "Copy an SQLite database into `DATA/backups/` this often, online.",
    ),
    k("", "backup_keep", "integer", "48", "The newest this many backups are kept."),
    k("", "language", "string: a language code", "`en`", "The participants' language."),
    k(
        "",
        "languages",
        "array of language codes",
        "`[\"en\"]`",
        "Several languages, the first the default; `?lang=` or the browser's languages choose (not with rooms).",
    ),
    k("", "translations", "table of tables", "none", "The study's own words in each further language (below)."),
    k(
        "",
        "language_files",
        "table: language = file",
        "the shipped words",
        "The lab's own words instead of adviser's (checked against `en.toml`).",
    ),
    k("bonus", "fixed", "amount, 0 to 1000, two decimals", "0", "Every finished participant's bonus."),
    k("bonus", "per_burger", "amount", "0", "Added per burger delivered."),
    k("bonus", "per_check_answer", "amount", "0", "Added per comprehension-check question right at the first try."),
    k("bonus", "cap", "amount", "no cap", "The most a participant gets."),
    k(
        "outcomes.NAME",
        "code",
        "string",
        "a fresh code per session (with `url`)",
        "The code of this end: `declined`, `failed-check`, `partner-lost`, `timed-out`, `cannot-take-part`.",
    ),
    k("outcomes.NAME", "url", "string with `{code}`", "none", "Where a participant who ends this way is sent."),
    k("translations.LANG", "title", "string", "required", "The title in this language."),
    k("translations.LANG", "consent", "string", "required", "The consent text in this language (inline or a file)."),
    k(
        "translations.LANG",
        "questionnaire",
        "string: a file",
        "the paper's in this language",
        "The same items as `questionnaire`, in this language.",
    ),
];

/// The tables of [`STUDY_KEYS`], in order (the top level first).
pub fn tables() -> Vec<&'static str> {
    layout::keys::tables_of(STUDY_KEYS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_study;

    const MINIMAL: &str = "id = \"s\"\ntitle = \"T\"\nscenario = \"burger-study\"\n\
        conditions = [\"no-advice\"]\nduration_s = 60\nconsent = \"ok\"\n";

    /// A study file with the unknown key `zz_unknown` in `table`.
    fn probe(table: &str) -> String {
        match table {
            "" => format!("zz_unknown = 1\n{MINIMAL}"),
            "bonus" => format!("{MINIMAL}[bonus]\nzz_unknown = 1\n"),
            "outcomes.NAME" => format!("{MINIMAL}[outcomes.declined]\nzz_unknown = 1\n"),
            "translations.LANG" => {
                format!("{MINIMAL}languages = [\"en\", \"de\"]\n[translations.de]\nzz_unknown = 1\n")
            }
            other => panic!("no probe for table {other}"),
        }
    }

    #[test]
    fn the_key_table_lists_exactly_the_keys_the_parser_takes() {
        let refusal = |table: &str| {
            parse_study(&probe(table), std::path::Path::new(".")).err().map(|e| e.message).unwrap_or_default()
        };
        assert_eq!(layout::keys::disagreements(STUDY_KEYS, refusal), []);
    }

    #[test]
    fn every_key_is_listed_once() {
        let mut seen: Vec<(&str, &str)> = STUDY_KEYS.iter().map(|k| (k.table, k.key)).collect();
        seen.sort();
        let before = seen.len();
        seen.dedup();
        assert_eq!(seen.len(), before);
    }
}
