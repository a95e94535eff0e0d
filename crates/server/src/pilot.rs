//! Pilot links: `?pilot=TOKEN&condition=C`, where the token is an
//! HMAC-SHA256 of the study and the condition under a secret kept in the
//! data folder (`pilot-secret`, owner-only; a new one with `--new-token`).
//! Only the researcher can make one; a session started from one is marked
//! `pilot` and kept out of balance, counts and `max_participants`.

use hmac::{Hmac, Mac};
use kitchen::Condition;
use sha2::Sha256;

/// Hex digits of a pilot token (128 bits of the HMAC).
pub const TOKEN_HEX: usize = 32;

/// The pilot secret (hex) and what signs with it.
#[derive(Clone)]
pub struct PilotKey {
    secret: Vec<u8>,
}

impl std::fmt::Debug for PilotKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PilotKey(..)")
    }
}

impl PilotKey {
    /// A key from the secret file's text (hex, surrounding space ignored);
    /// `None` unless it is at least 32 hex digits.
    pub fn from_hex(text: &str) -> Option<PilotKey> {
        let t = text.trim();
        if t.len() < 32 || !t.len().is_multiple_of(2) || !t.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let secret = (0..t.len()).step_by(2).map(|i| u8::from_str_radix(&t[i..i + 2], 16)).collect::<Result<_, _>>();
        secret.ok().map(|secret| PilotKey { secret })
    }

    /// The pilot token of `condition` in `study`.
    pub fn token(&self, study: &str, condition: Condition) -> String {
        let mut mac = Hmac::<Sha256>::new_from_slice(&self.secret).expect("HMAC takes any key length");
        mac.update(b"adviser-pilot\0");
        mac.update(study.as_bytes());
        mac.update(b"\0");
        mac.update(condition.name().as_bytes());
        let tag = mac.finalize().into_bytes();
        tag.iter().take(TOKEN_HEX / 2).map(|b| format!("{b:02x}")).collect()
    }

    /// Whether `token` is the pilot token of `condition` in `study`
    /// (compared without an early exit).
    pub fn verify(&self, study: &str, condition: Condition, token: &str) -> bool {
        let want = self.token(study, condition);
        want.len() == token.len() && want.bytes().zip(token.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SECRET: &str = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

    #[test]
    fn tokens_are_the_hmac_of_study_and_condition() {
        let k = PilotKey::from_hex(SECRET).unwrap();
        let t = k.token("burger-study", Condition::NextMove);
        assert_eq!(t.len(), TOKEN_HEX);
        // Independent oracle: HMAC-SHA256 from its definition (RFC 2104) over sha2 alone.
        let msg = b"adviser-pilot\0burger-study\0next-move";
        let key = PilotKey::from_hex(SECRET).unwrap().secret;
        let mut k0 = [0u8; 64];
        k0[..key.len()].copy_from_slice(&key);
        use sha2::Digest;
        let inner =
            Sha256::new().chain_update(k0.iter().map(|b| b ^ 0x36).collect::<Vec<u8>>()).chain_update(msg).finalize();
        let outer =
            Sha256::new().chain_update(k0.iter().map(|b| b ^ 0x5c).collect::<Vec<u8>>()).chain_update(inner).finalize();
        let hex: String = outer.iter().take(16).map(|b| format!("{b:02x}")).collect();
        assert_eq!(t, hex);
        assert!(k.verify("burger-study", Condition::NextMove, &t));
    }

    #[test]
    fn a_token_opens_only_its_own_condition_study_and_key() {
        let k = PilotKey::from_hex(SECRET).unwrap();
        let t = k.token("burger-study", Condition::NextMove);
        assert!(!k.verify("burger-study", Condition::LeastLimiting, &t));
        assert!(!k.verify("other-study", Condition::NextMove, &t));
        assert!(!k.verify("burger-study", Condition::NextMove, &t[..TOKEN_HEX - 1]));
        assert!(!k.verify("burger-study", Condition::NextMove, &t.to_uppercase()));
        let rotated = PilotKey::from_hex(&SECRET.replace("00", "ff")).unwrap();
        assert!(!rotated.verify("burger-study", Condition::NextMove, &t));
    }

    #[test]
    fn a_short_or_garbled_secret_is_refused() {
        assert!(PilotKey::from_hex("abcd").is_none());
        assert!(PilotKey::from_hex(&SECRET.replace('0', "g")).is_none());
        assert!(PilotKey::from_hex(&format!("{SECRET}\n")).is_some());
    }
}
