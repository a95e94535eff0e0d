//! Trusted reverse proxies: which peers' `Forwarded` / `X-Forwarded-For`
//! headers are believed, and the client address they give.
//!
//! A request from a peer that is not trusted is that peer's. From a trusted
//! peer, the forwarded chain (the `for=` of every `Forwarded` element, or
//! else the `X-Forwarded-For` list, in the order the proxies appended them)
//! is walked from the right: the first address that is not a trusted proxy
//! is the client. Each proxy appends the address it saw, so only the part of
//! the chain that trusted proxies wrote can be believed; anything left of
//! the first untrusted address may be the client's own invention.
//!
//! ```
//! use study::proxies::TrustedProxies;
//! let trusted = TrustedProxies::parse(["127.0.0.1", "10.0.0.0/8"]).unwrap();
//! let peer = "127.0.0.1".parse().unwrap();
//! let client = trusted.client(peer, &[], &["198.51.100.7, 203.0.113.9, 10.1.2.3"]);
//! assert_eq!(client, "203.0.113.9".parse::<std::net::IpAddr>().unwrap());
//! ```

use std::net::IpAddr;

/// An address range: an address and how many leading bits must match.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IpNet {
    addr: IpAddr,
    prefix: u8,
}

impl IpNet {
    /// Parse `ADDR` or `ADDR/PREFIX` (IPv4 or IPv6).
    pub fn parse(s: &str) -> Result<IpNet, String> {
        let (a, p) = match s.split_once('/') {
            Some((a, p)) => (a, Some(p)),
            None => (s, None),
        };
        let addr: IpAddr = a.trim().parse().map_err(|_| format!("`{s}` is not an IP address or CIDR range"))?;
        let max = if addr.is_ipv4() { 32 } else { 128 };
        let prefix = match p {
            None => max,
            Some(p) => match p.trim().parse::<u8>() {
                Ok(n) if n <= max => n,
                _ => return Err(format!("`{s}`: the prefix length must be from 0 to {max}")),
            },
        };
        let net = IpNet { addr, prefix };
        if net.masked(addr) != bits(addr) {
            return Err(format!("`{s}` has bits set past its prefix (the range starts at {})", net.start()));
        }
        Ok(net)
    }

    fn masked(&self, ip: IpAddr) -> u128 {
        let width = if ip.is_ipv4() { 32 } else { 128 };
        let keep = u32::from(self.prefix);
        if keep == 0 {
            return 0;
        }
        let mask =
            if width == 32 { (u128::from(u32::MAX) >> (32 - keep)) << (32 - keep) } else { u128::MAX << (128 - keep) };
        bits(ip) & mask
    }

    fn start(&self) -> IpAddr {
        match self.addr {
            IpAddr::V4(_) => IpAddr::V4((self.masked(self.addr) as u32).into()),
            IpAddr::V6(_) => IpAddr::V6(self.masked(self.addr).into()),
        }
    }

    /// Whether `ip` is in the range (an IPv4-mapped IPv6 address counts as its IPv4 address).
    pub fn contains(&self, ip: IpAddr) -> bool {
        let ip = ip.to_canonical();
        ip.is_ipv4() == self.addr.is_ipv4() && self.masked(ip) == bits(self.addr)
    }
}

fn bits(ip: IpAddr) -> u128 {
    match ip {
        IpAddr::V4(a) => u128::from(u32::from(a)),
        IpAddr::V6(a) => u128::from(a),
    }
}

/// The proxies whose forwarding headers are believed (none by default: the
/// headers are ignored).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TrustedProxies {
    nets: Vec<IpNet>,
}

impl TrustedProxies {
    /// Parse addresses and CIDR ranges.
    pub fn parse<'a>(entries: impl IntoIterator<Item = &'a str>) -> Result<TrustedProxies, String> {
        Ok(TrustedProxies { nets: entries.into_iter().map(IpNet::parse).collect::<Result<_, _>>()? })
    }

    /// These and `other`'s.
    pub fn with(mut self, other: &TrustedProxies) -> TrustedProxies {
        self.nets.extend(other.nets.iter().copied());
        self
    }

    /// Whether none is trusted.
    pub fn is_empty(&self) -> bool {
        self.nets.is_empty()
    }

    /// Whether `ip` is a trusted proxy.
    pub fn trusts(&self, ip: IpAddr) -> bool {
        self.nets.iter().any(|n| n.contains(ip))
    }

    /// The client of a request from `peer` with these `Forwarded` and
    /// `X-Forwarded-For` header values (each header line one entry; when
    /// any `Forwarded` line is there, `X-Forwarded-For` is not read). A hop
    /// that is not an address (`unknown`, an obfuscated name) ends the walk
    /// at the proxy that wrote it.
    pub fn client(&self, peer: IpAddr, forwarded: &[&str], x_forwarded_for: &[&str]) -> IpAddr {
        if !self.trusts(peer) {
            return peer;
        }
        let chain: Vec<Option<IpAddr>> = if forwarded.is_empty() {
            x_forwarded_for.iter().flat_map(|h| h.split(',')).map(|s| parse_hop(s.trim())).collect()
        } else {
            forwarded.iter().flat_map(|h| forwarded_for(h)).collect()
        };
        let mut client = peer;
        for hop in chain.iter().rev() {
            match hop {
                Some(ip) => {
                    client = *ip;
                    if !self.trusts(*ip) {
                        return client;
                    }
                }
                None => return client,
            }
        }
        client
    }

    /// The scheme the client used, as the nearest trusted proxy says
    /// (`Forwarded: proto=` of the last element, else the last
    /// `X-Forwarded-Proto`); `None` from an untrusted peer or without it.
    pub fn proto(&self, peer: IpAddr, forwarded: &[&str], x_forwarded_proto: &[&str]) -> Option<String> {
        if !self.trusts(peer) {
            return None;
        }
        let from_forwarded = forwarded
            .iter()
            .flat_map(|h| h.split(','))
            .next_back()
            .and_then(|el| params(el).find(|(k, _)| k.eq_ignore_ascii_case("proto")).map(|(_, v)| v.to_string()));
        let proto = from_forwarded.or_else(|| {
            x_forwarded_proto.iter().flat_map(|h| h.split(',')).next_back().map(|s| s.trim().to_string())
        })?;
        let proto = proto.to_ascii_lowercase();
        ["http", "https"].contains(&proto.as_str()).then_some(proto)
    }
}

/// The `key=value` pairs of one `Forwarded` element, values unquoted.
fn params(element: &str) -> impl Iterator<Item = (&str, &str)> {
    element.split(';').filter_map(|pair| {
        let (k, v) = pair.split_once('=')?;
        let v = v.trim();
        Some((k.trim(), v.strip_prefix('"').and_then(|v| v.strip_suffix('"')).unwrap_or(v)))
    })
}

/// The `for=` hop of every element of one `Forwarded` header line (RFC 7239).
fn forwarded_for(header: &str) -> Vec<Option<IpAddr>> {
    header
        .split(',')
        .filter_map(|el| params(el).find(|(k, _)| k.eq_ignore_ascii_case("for")).map(|(_, v)| parse_hop(v)))
        .collect()
}

/// One hop: `1.2.3.4`, `1.2.3.4:80`, `[2001:db8::1]`, `[2001:db8::1]:443`, a bare IPv6 address.
fn parse_hop(s: &str) -> Option<IpAddr> {
    if let Some(rest) = s.strip_prefix('[') {
        return rest.split_once(']').and_then(|(a, _)| a.parse().ok());
    }
    if let Ok(ip) = s.parse::<IpAddr>() {
        return Some(ip);
    }
    let (a, port) = s.rsplit_once(':')?;
    port.parse::<u16>().ok()?;
    a.parse::<std::net::Ipv4Addr>().ok().map(IpAddr::V4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn ranges_parse_and_contain() {
        let n = IpNet::parse("10.0.0.0/8").unwrap();
        assert!(n.contains(ip("10.255.1.2")) && !n.contains(ip("11.0.0.1")));
        assert!(n.contains(ip("::ffff:10.1.1.1")), "an IPv4-mapped address is its IPv4 address");
        assert!(IpNet::parse("0.0.0.0/0").unwrap().contains(ip("203.0.113.1")));
        assert!(!IpNet::parse("0.0.0.0/0").unwrap().contains(ip("2001:db8::1")), "IPv4 ranges hold no IPv6 address");
        let v6 = IpNet::parse("fd00::/8").unwrap();
        assert!(v6.contains(ip("fd12::1")) && !v6.contains(ip("fe80::1")));
        assert!(IpNet::parse("127.0.0.1").unwrap().contains(ip("127.0.0.1")));
        assert!(!IpNet::parse("127.0.0.1").unwrap().contains(ip("127.0.0.2")));
        for (bad, want) in [
            ("10.0.0.0/33", "prefix length must be from 0 to 32"),
            ("::/129", "from 0 to 128"),
            ("10.0.0.1/8", "bits set past its prefix (the range starts at 10.0.0.0)"),
            ("localhost", "not an IP address"),
            ("10.0.0.0/x", "prefix length"),
        ] {
            let e = IpNet::parse(bad).unwrap_err();
            assert!(e.contains(want), "{bad}: {e}");
        }
    }

    /// The oracle: against every bit pattern of a small range, `contains`
    /// is "the first `prefix` bits agree".
    #[test]
    fn containment_is_agreement_of_the_leading_bits() {
        for prefix in 0..=32u8 {
            let base = if prefix == 0 { 0 } else { (0xC0A8_5A00u32 >> (32 - prefix)) << (32 - prefix) };
            let net = IpNet::parse(&format!("{}/{prefix}", std::net::Ipv4Addr::from(base))).unwrap();
            for probe in [0u32, 0xC0A8_5A01, 0xC0A8_5AFF, 0xC0A8_0001, 0xFFFF_FFFF, 0x0A00_0001] {
                let agree = prefix == 0 || (probe >> (32 - prefix)) == (base >> (32 - prefix));
                assert_eq!(net.contains(IpAddr::V4(probe.into())), agree, "/{prefix} {probe:x}");
            }
        }
    }

    #[test]
    fn the_client_is_the_right_most_untrusted_hop_from_a_trusted_peer() {
        let t = TrustedProxies::parse(["127.0.0.1", "10.0.0.0/8"]).unwrap();
        let lo = ip("127.0.0.1");
        // An untrusted peer's headers are ignored.
        assert_eq!(t.client(ip("198.51.100.1"), &[], &["203.0.113.9"]), ip("198.51.100.1"));
        assert_eq!(TrustedProxies::default().client(lo, &[], &["203.0.113.9"]), lo, "nothing trusted: the peer");
        // A forged left part does not count.
        assert_eq!(t.client(lo, &[], &["6.6.6.6, 203.0.113.9"]), ip("203.0.113.9"));
        assert_eq!(t.client(lo, &[], &["6.6.6.6", "203.0.113.9, 10.0.0.5"]), ip("203.0.113.9"), "several header lines");
        // Every hop trusted: the left-most.
        assert_eq!(t.client(lo, &[], &["10.0.0.7, 10.0.0.5"]), ip("10.0.0.7"));
        // No header: the peer.
        assert_eq!(t.client(lo, &[], &[]), lo);
        // Forwarded (RFC 7239) wins over X-Forwarded-For; ports and IPv6 in brackets.
        let fwd = ["for=6.6.6.6, for=\"[2001:db8:cafe::17]:4711\";proto=https, for=10.2.3.4:8080;by=10.0.0.1"];
        assert_eq!(t.client(lo, &fwd, &["198.51.100.3"]), ip("2001:db8:cafe::17"));
        assert_eq!(t.client(lo, &["For=192.0.2.60;Proto=http"], &[]), ip("192.0.2.60"), "keys are case-insensitive");
        // A hop that is no address ends the walk at the proxy that wrote it.
        assert_eq!(t.client(lo, &["for=unknown, for=10.0.0.9"], &[]), ip("10.0.0.9"));
        assert_eq!(t.client(lo, &["for=_hidden"], &[]), lo);
        assert_eq!(t.client(lo, &[], &["garbage"]), lo);
        assert_eq!(t.client(lo, &[], &["203.0.113.9:5555"]), ip("203.0.113.9"));
    }

    #[test]
    fn the_scheme_is_the_nearest_trusted_proxys() {
        let t = TrustedProxies::parse(["127.0.0.1"]).unwrap();
        let lo = ip("127.0.0.1");
        assert_eq!(t.proto(lo, &[], &["https"]).as_deref(), Some("https"));
        assert_eq!(
            t.proto(lo, &["for=1.2.3.4;proto=http, for=5.6.7.8;proto=https"], &["http"]).as_deref(),
            Some("https")
        );
        assert_eq!(t.proto(lo, &[], &["gopher"]), None);
        assert_eq!(t.proto(ip("198.51.100.1"), &[], &["https"]), None, "an untrusted peer says nothing");
    }
}
