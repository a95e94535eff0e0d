//! The client's address of a request: the connection's peer, or behind a
//! trusted reverse proxy the address its forwarding headers give.

use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

use axum::extract::connect_info::MockConnectInfo;
use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::request::Parts;
use axum::http::{Extensions, HeaderMap};
use study::proxies::TrustedProxies;

use crate::app::AppState;

/// The client's address: the connection's peer, or, from a trusted reverse
/// proxy, the address its forwarding headers give
/// ([`study::proxies::TrustedProxies::client`]); `None` when the server was
/// started without connection info (`Server::serve` has it, a test may
/// layer `MockConnectInfo`).
#[derive(Clone, Copy, Debug)]
pub struct ClientAddr(pub Option<IpAddr>);

impl FromRequestParts<Arc<AppState>> for ClientAddr {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(parts: &mut Parts, state: &Arc<AppState>) -> Result<ClientAddr, Self::Rejection> {
        Ok(ClientAddr(client_of(&parts.extensions, &parts.headers, &state.proxies)))
    }
}

/// The client address of a request with these extensions (the connection's
/// peer) and headers (see [`ClientAddr`]).
pub fn client_of(extensions: &Extensions, headers: &HeaderMap, proxies: &TrustedProxies) -> Option<IpAddr> {
    let peer = match extensions.get::<ConnectInfo<SocketAddr>>() {
        Some(c) => c.0.ip(),
        None => extensions.get::<MockConnectInfo<SocketAddr>>()?.0.ip(),
    };
    if proxies.is_empty() {
        return Some(peer);
    }
    let values = |name: &str| -> Vec<&str> { headers.get_all(name).iter().filter_map(|v| v.to_str().ok()).collect() };
    Some(proxies.client(peer, &values("forwarded"), &values("x-forwarded-for")))
}
