//! Random keys and tokens, their hashes, and the clock every stored time is read from.

use sha2::{Digest, Sha256};

/// `bytes` random bytes as hex digits (16 bytes: 128 bits as 32 digits).
pub fn random_hex(bytes: usize) -> String {
    let mut buf = vec![0u8; bytes];
    getrandom::fill(&mut buf).expect("the operating system's random source");
    buf.iter().map(|b| format!("{b:02x}")).collect()
}

/// A fresh completion code (ten upper-case hex digits), as finishing gives
/// one per session.
pub fn fresh_code() -> String {
    random_hex(5).to_uppercase()
}

/// 64 random bits.
pub fn random_u64() -> u64 {
    let mut buf = [0u8; 8];
    getrandom::fill(&mut buf).expect("the operating system's random source");
    u64::from_le_bytes(buf)
}

/// SHA-256 of a token (surrounding white space ignored), hex.
pub fn token_hash(token: &str) -> String {
    Sha256::digest(token.trim().as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// Whether `key` has the form of a session key the server makes
/// ([`random_hex`] of 16 bytes: 32 lower-case hex digits); anything else is
/// no session.
pub fn is_session_key(key: &str) -> bool {
    key.len() == 32 && key.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_millis() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_hex_of_the_asked_length_and_differ() {
        let (a, b) = (random_hex(16), random_hex(16));
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
        assert!(is_session_key(&a));
        for bad in ["", "ABCDEF0123456789abcdef0123456789", "0123456789abcdef0123456789abcdeg", &a[..31]] {
            assert!(!is_session_key(bad), "{bad}");
        }
    }

    #[test]
    fn a_token_hash_ignores_the_newline_a_token_file_ends_with() {
        assert_eq!(token_hash("abc\n"), token_hash("abc"));
        assert_eq!(token_hash("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
}
