//! A small HTTP/1.1 client over one kept-alive connection (hyper), for the
//! load generator and the tests. Loopback addresses only.

use std::net::SocketAddr;

use bytes::Bytes;
use http_body_util::{BodyExt, Full};
use hyper::client::conn::http1::SendRequest;

/// A client failure.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Connecting or talking failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// HTTP-level failure.
    #[error("{0}")]
    Http(#[from] hyper::Error),
    /// A bad request was built.
    #[error("{0}")]
    Build(#[from] hyper::http::Error),
    /// Not a loopback address, or not an http:// URL.
    #[error("{0}")]
    Address(String),
}

/// A response.
#[derive(Clone, Debug)]
pub struct Reply {
    /// Status code.
    pub status: u16,
    /// Response headers.
    pub headers: hyper::HeaderMap,
    /// Body.
    pub body: Bytes,
}

impl Reply {
    /// A header's value as text (`""` when absent).
    pub fn header(&self, name: &str) -> &str {
        self.headers.get(name).and_then(|v| v.to_str().ok()).unwrap_or("")
    }
}

impl Reply {
    /// The body as JSON (`Null` if it is not JSON).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or(serde_json::Value::Null)
    }
}

/// Parse `http://HOST:PORT[/]` into a loopback socket address.
pub fn loopback_addr(url: &str) -> Result<SocketAddr, ClientError> {
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| ClientError::Address(format!("`{url}`: only http:// URLs on this machine")))?;
    let hostport = rest.split('/').next().unwrap_or("");
    let hostport = if hostport.starts_with("localhost:") {
        hostport.replacen("localhost", "127.0.0.1", 1)
    } else {
        hostport.to_string()
    };
    let addr: SocketAddr = hostport.parse().map_err(|_| {
        ClientError::Address(format!("`{url}`: expected http://127.0.0.1:PORT (an IP address and a port)"))
    })?;
    if !addr.ip().is_loopback() {
        return Err(ClientError::Address(format!(
            "`{url}`: {} is not a loopback address; load goes to this machine only",
            addr.ip()
        )));
    }
    Ok(addr)
}

/// One connection (to one of several instances of a server).
pub struct Client {
    addrs: Vec<SocketAddr>,
    current: usize,
    sender: Option<SendRequest<Full<Bytes>>>,
    /// Extra header sent with every request (e.g. the researcher token).
    pub authorization: Option<String>,
}

impl Client {
    /// A client for `addr` (connects on first use).
    pub fn new(addr: SocketAddr) -> Client {
        Client { addrs: vec![addr], current: 0, sender: None, authorization: None }
    }

    /// A client for instances of one server on one database: it talks to
    /// `addrs[first % len]` and, when a connection or request fails, moves
    /// on to the next (the failed request is the caller's to send again).
    pub fn failover(addrs: Vec<SocketAddr>, first: usize) -> Client {
        assert!(!addrs.is_empty(), "at least one address");
        let current = first % addrs.len();
        Client { addrs, current, sender: None, authorization: None }
    }

    /// The address requests go to now.
    pub fn addr(&self) -> SocketAddr {
        self.addrs[self.current]
    }

    fn next(&mut self) {
        self.sender = None;
        self.current = (self.current + 1) % self.addrs.len();
    }

    async fn connect(&mut self) -> Result<&mut SendRequest<Full<Bytes>>, ClientError> {
        if self.sender.as_ref().is_none_or(|s| s.is_closed()) {
            let stream = match tokio::net::TcpStream::connect(self.addr()).await {
                Ok(s) => s,
                Err(e) => {
                    self.next();
                    return Err(e.into());
                }
            };
            stream.set_nodelay(true)?;
            let (sender, conn) = hyper::client::conn::http1::handshake(hyper_util::rt::TokioIo::new(stream)).await?;
            tokio::spawn(async move {
                let _ = conn.await;
            });
            self.sender = Some(sender);
        }
        Ok(self.sender.as_mut().expect("connected"))
    }

    /// Send a request; `body` is JSON if given.
    pub async fn request(&mut self, method: &str, path: &str, body: Option<Vec<u8>>) -> Result<Reply, ClientError> {
        self.request_with(method, path, body, &[]).await
    }

    /// [`Client::request`] with extra request headers.
    pub async fn request_with(
        &mut self,
        method: &str,
        path: &str,
        body: Option<Vec<u8>>,
        headers: &[(&str, &str)],
    ) -> Result<Reply, ClientError> {
        let host = self.addr().to_string();
        let mut b = hyper::Request::builder().method(method).uri(path).header("host", host);
        for (k, v) in headers {
            b = b.header(*k, *v);
        }
        if body.is_some() {
            b = b.header("content-type", "application/json");
        }
        if let Some(a) = &self.authorization {
            b = b.header("authorization", a.as_str());
        }
        let req = b.body(Full::new(Bytes::from(body.unwrap_or_default())))?;
        let sender = self.connect().await?;
        if let Err(e) = sender.ready().await {
            self.next();
            return Err(e.into());
        }
        let resp = match sender.send_request(req).await {
            Ok(r) => r,
            Err(e) => {
                self.next();
                return Err(e.into());
            }
        };
        let status = resp.status().as_u16();
        let headers = resp.headers().clone();
        let body = match resp.into_body().collect().await {
            Ok(b) => b.to_bytes(),
            Err(e) => {
                self.next();
                return Err(e.into());
            }
        };
        Ok(Reply { status, headers, body })
    }

    /// GET.
    pub async fn get(&mut self, path: &str) -> Result<Reply, ClientError> {
        self.request("GET", path, None).await
    }

    /// POST JSON.
    pub async fn post(&mut self, path: &str, body: &serde_json::Value) -> Result<Reply, ClientError> {
        self.request("POST", path, Some(serde_json::to_vec(body).expect("JSON"))).await
    }
}
