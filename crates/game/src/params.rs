//! URL parameters of the game page: parsed strictly, with an error that
//! names the parameter and its allowed values (never a silent fallback).

use kitchen::Condition;

/// What the page was opened with.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The condition (`condition=`).
    pub condition: Condition,
    /// Participant id (`pid=` or `PROLIFIC_PID=`); a random 6-digit id if absent.
    pub participant_id: Option<String>,
    /// Prolific study id (`STUDY_ID=`).
    pub study_id: Option<String>,
    /// Prolific session id (`SESSION_ID=`).
    pub session_id: Option<String>,
    /// Seed (`seed=`); random if absent.
    pub seed: Option<u64>,
    /// Session length in seconds (`duration=`, 10..=3600; default 120).
    pub duration_s: u32,
    /// Scenario id (`scenario=`; default `burger-study`, or `burger-duo`
    /// with `humans=2`), used to find `tables/<id>.json`.
    pub scenario: String,
    /// Players on one screen (`humans=`, 1 to 8; default 1). Must match the
    /// scenario's humans (checked once its tables are loaded).
    pub humans: u32,
    /// With several players: the split order per step (`priority=fixed`,
    /// `fixed:N`, `alternate` or `nearest`; default `nearest`).
    pub priority: kitchen::crowd::Priority,
    /// With several players: who is asked to help (`duty=every` or `nearest`; default `every`).
    pub duty: kitchen::crowd::Duty,
    /// The language of the `text` condition's sentences (`lang=`, `en` or
    /// `de`; default `en`). A study page gives its session's.
    pub language: kitchen::words::Language,
}

/// A parameter with a bad or missing value.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter.
    pub param: String,
    /// What was given (`None` if missing).
    pub value: Option<String>,
    /// What is allowed.
    pub allowed: String,
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.value {
            Some(v) => write!(f, "The URL parameter `{}` has the value \"{v}\", which is not allowed.", self.param)?,
            None => write!(f, "The URL parameter `{}` is missing.", self.param)?,
        }
        write!(f, " Allowed: {}.", self.allowed)
    }
}

fn decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < bytes.len() => {
                match u8::from_str_radix(std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("zz"), 16) {
                    Ok(b) => {
                        out.push(b);
                        i += 2;
                    }
                    Err(_) => out.push(b'%'),
                }
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The `key=value` pairs of a query string (with or without the leading `?`), in order.
pub fn query_pairs(query: &str) -> Vec<(String, String)> {
    query
        .trim_start_matches('?')
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, v)) => (decode(k), decode(v)),
            None => (decode(p), String::new()),
        })
        .collect()
}

fn id_ok(s: &str) -> bool {
    !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Parse the page's query string. `default_condition` is used when the
/// server assigned one and the URL gives none.
pub fn parse(query: &str, default_condition: Option<Condition>) -> Result<Params, ParamError> {
    let pairs = query_pairs(query);
    let get = |k: &str| pairs.iter().rev().find(|(key, _)| key == k).map(|(_, v)| v.clone());
    let err = |param: &str, value: Option<String>, allowed: &str| ParamError {
        param: param.to_string(),
        value,
        allowed: allowed.to_string(),
    };
    let condition = match get("condition") {
        Some(v) => v.parse::<Condition>().map_err(|_| err("condition", Some(v), Condition::NAMES))?,
        None => default_condition.ok_or_else(|| err("condition", None, Condition::NAMES))?,
    };
    let ident = |k: &str| -> Result<Option<String>, ParamError> {
        match get(k) {
            None => Ok(None),
            Some(v) if id_ok(&v) => Ok(Some(v)),
            Some(v) => Err(err(k, Some(v), "1 to 64 letters, digits, '-' or '_'")),
        }
    };
    let participant_id = match ident("pid")? {
        Some(p) => Some(p),
        None => ident("PROLIFIC_PID")?,
    };
    let seed = match get("seed") {
        None => None,
        Some(v) => {
            Some(v.parse::<u64>().map_err(|_| err("seed", Some(v), "a whole number from 0 to 18446744073709551615"))?)
        }
    };
    let duration_s = match get("duration") {
        None => 120,
        Some(v) => match v.parse::<u32>() {
            Ok(d) if (10..=3600).contains(&d) => d,
            _ => return Err(err("duration", Some(v), "whole seconds from 10 to 3600")),
        },
    };
    let humans = match get("humans") {
        None => 1,
        Some(v) => match v.parse::<u32>() {
            Ok(k) if (1..=8).contains(&k) => k,
            _ => return Err(err("humans", Some(v), "a whole number from 1 to 8")),
        },
    };
    let default_scenario = if humans == 2 { "burger-duo" } else { "burger-study" };
    let scenario = ident("scenario")?.unwrap_or_else(|| default_scenario.to_string());
    let priority = match get("priority") {
        None => kitchen::crowd::Priority::Nearest,
        Some(v) => v.parse().map_err(|()| err("priority", Some(v), "fixed, fixed:N, alternate or nearest"))?,
    };
    let duty = match get("duty") {
        None => kitchen::crowd::Duty::Every,
        Some(v) => v.parse().map_err(|()| err("duty", Some(v), "every or nearest"))?,
    };
    let language = match get("lang") {
        None => kitchen::words::Language::English,
        Some(v) => v.parse().map_err(|_| err("lang", Some(v), "en or de"))?,
    };
    Ok(Params {
        language,
        condition,
        participant_id,
        study_id: ident("STUDY_ID")?,
        session_id: ident("SESSION_ID")?,
        seed,
        duration_s,
        scenario,
        humans,
        priority,
        duty,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_and_defaults() {
        let p = parse("?condition=next-move", None).unwrap();
        assert_eq!(p.condition, Condition::NextMove);
        assert_eq!((p.duration_s, p.scenario.as_str(), p.seed), (120, "burger-study", None));
        let p =
            parse("condition=no-advice&PROLIFIC_PID=abc123&STUDY_ID=s1&SESSION_ID=x&seed=7&duration=60", None).unwrap();
        assert_eq!(p.participant_id.as_deref(), Some("abc123"));
        assert_eq!((p.seed, p.duration_s), (Some(7), 60));
        assert_eq!(parse("", Some(Condition::LeastLimiting)).unwrap().condition, Condition::LeastLimiting);
    }

    #[test]
    fn bad_values_name_the_parameter_and_the_allowed_values() {
        let e = parse("?condition=LeastLimiting", None).unwrap_err();
        assert_eq!(e.param, "condition");
        assert!(e.to_string().contains("least-limiting, next-move, no-advice, text"), "{e}");
        assert_eq!(parse("?condition=text", None).unwrap().condition, Condition::Text);
        assert_eq!(parse("", None).unwrap_err().value, None);
        assert_eq!(parse("condition=no-advice&seed=-1", None).unwrap_err().param, "seed");
        assert_eq!(parse("condition=no-advice&duration=5", None).unwrap_err().param, "duration");
        assert_eq!(parse("condition=no-advice&pid=a%20b", None).unwrap_err().param, "pid");
        assert_eq!(parse("condition=no-advice&scenario=../x", None).unwrap_err().param, "scenario");
        assert_eq!(parse("condition=text&lang=sv", None).unwrap_err().param, "lang");
        assert_eq!(parse("condition=text&lang=de", None).unwrap().language, kitchen::words::Language::German);
    }

    #[test]
    fn several_players_choose_their_kitchen_and_rules() {
        let p = parse("?condition=least-limiting&humans=2", None).unwrap();
        assert_eq!((p.humans, p.scenario.as_str()), (2, "burger-duo"));
        assert_eq!(p.priority, kitchen::crowd::Priority::Nearest);
        let p = parse("?condition=text&humans=2&priority=fixed:1&duty=nearest", None).unwrap();
        assert_eq!(p.priority, kitchen::crowd::Priority::Fixed { order: 1 });
        assert_eq!(p.duty, kitchen::crowd::Duty::Nearest);
        for bad in ["humans=0", "humans=9", "humans=two", "humans=2&priority=first", "humans=2&duty=all"] {
            let e = parse(&format!("condition=text&{bad}"), None).unwrap_err();
            assert!(bad.starts_with(&e.param) || bad.contains(&format!("&{}=", e.param)), "{bad}: {e}");
        }
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(
            query_pairs("?a=x%2Dy&b=1+2&c"),
            [("a".into(), "x-y".into()), ("b".into(), "1 2".into()), ("c".into(), String::new())]
        );
        assert_eq!(query_pairs("a=%zz%4"), [("a".into(), "%zz%4".into())]);
    }
}
