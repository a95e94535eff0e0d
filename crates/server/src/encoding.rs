//! Compressed bodies: which coding a client takes (`Accept-Encoding`),
//! gzip and Brotli at a given density, and a body made per request sent as
//! the client takes it ([`negotiated`]). Used by the page, `/api/study` and
//! the tables (compressed once, at start).

use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};

/// A compressed body a client can take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Brotli (`br`).
    Brotli,
    /// gzip.
    Gzip,
    /// As it is.
    Identity,
}

/// Whether `Accept-Encoding` takes the coding `want` (with a q-value above 0, if any).
fn takes(headers: &HeaderMap, want: &str) -> bool {
    headers.get_all(header::ACCEPT_ENCODING).iter().filter_map(|v| v.to_str().ok()).flat_map(|v| v.split(',')).any(
        |e| {
            let mut parts = e.split(';');
            let name = parts.next().unwrap_or("").trim();
            let q = parts
                .filter_map(|p| p.trim().strip_prefix("q="))
                .next()
                .map_or(1.0, |q| q.trim().parse::<f32>().unwrap_or(0.0));
            (name.eq_ignore_ascii_case(want) || name == "*") && q > 0.0
        },
    )
}

/// The best encoding of ours that `Accept-Encoding` takes: Brotli, then gzip.
pub fn best_encoding(headers: &HeaderMap) -> Encoding {
    if takes(headers, "br") {
        Encoding::Brotli
    } else if takes(headers, "gzip") {
        Encoding::Gzip
    } else {
        Encoding::Identity
    }
}

/// `text` as gzip at `level` (0-9).
pub(crate) fn gzip(text: &[u8], level: u32) -> axum::body::Bytes {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(level));
    std::io::Write::write_all(&mut enc, text).expect("writing to memory");
    axum::body::Bytes::from(enc.finish().expect("writing to memory"))
}

/// `text` as Brotli at `quality` (0-11), with a 4 MB window.
pub(crate) fn brotli(text: &[u8], quality: i32) -> axum::body::Bytes {
    let mut out = Vec::new();
    let params = brotli::enc::BrotliEncoderParams { quality, lgwin: 22, ..Default::default() };
    brotli::BrotliCompress(&mut &text[..], &mut out, &params).expect("writing to memory");
    axum::body::Bytes::from(out)
}

/// How dense a body made for one request is compressed: Brotli's quality
/// 5 and gzip's level 6 take well under a millisecond for a study's page
/// and its `/api/study` (tens of KB), within a tenth of the densest size.
const PER_REQUEST_BROTLI: i32 = 5;
const PER_REQUEST_GZIP: u32 = 6;

/// A body made for this request (`content_type`), compressed as the
/// client takes it (Brotli, then gzip), never cached.
pub(crate) fn negotiated(headers: &HeaderMap, content_type: &'static str, body: String) -> Response {
    let head =
        [(header::CONTENT_TYPE, content_type), (header::CACHE_CONTROL, "no-store"), (header::VARY, "accept-encoding")];
    match best_encoding(headers) {
        Encoding::Brotli => {
            (head, [(header::CONTENT_ENCODING, "br")], brotli(body.as_bytes(), PER_REQUEST_BROTLI)).into_response()
        }
        Encoding::Gzip => {
            (head, [(header::CONTENT_ENCODING, "gzip")], gzip(body.as_bytes(), PER_REQUEST_GZIP)).into_response()
        }
        Encoding::Identity => (head, body).into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use axum::http::HeaderValue;

    fn takes_gzip(h: &HeaderMap) -> bool {
        takes(h, "gzip")
    }

    fn with(value: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT_ENCODING, HeaderValue::from_str(value).unwrap());
        h
    }

    #[test]
    fn gzip_is_sent_only_to_clients_that_take_it() {
        assert!(takes_gzip(&with("gzip, deflate, br, zstd")));
        assert!(takes_gzip(&with("br;q=1.0, gzip;q=0.5")));
        assert!(takes_gzip(&with("*")));
        assert!(!takes_gzip(&with("gzip;q=0")));
        assert!(!takes_gzip(&with("br, identity")));
        assert!(!takes_gzip(&HeaderMap::new()));
    }

    #[test]
    fn brotli_is_preferred_where_it_is_taken() {
        assert_eq!(best_encoding(&with("gzip, deflate, br, zstd")), Encoding::Brotli);
        assert_eq!(best_encoding(&with("br;q=0, gzip")), Encoding::Gzip);
        assert_eq!(best_encoding(&with("identity")), Encoding::Identity);
    }
}
