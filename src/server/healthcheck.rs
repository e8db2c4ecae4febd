//! `coax healthcheck`: the container's HEALTHCHECK, with no curl in the image.

use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Where to reach a server bound to `bind`: an unspecified address (`0.0.0.0`,
/// `[::]`) is reached on loopback.
pub fn target(bind: SocketAddr) -> SocketAddr {
    let ip = match bind.ip() {
        IpAddr::V4(ip) if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(ip) if ip.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
        ip => ip,
    };
    SocketAddr::new(ip, bind.port())
}

/// Why the probe failed: the message `coax healthcheck` prints.
#[derive(Debug, thiserror::Error)]
pub enum HealthcheckError {
    /// No TCP connection to the server.
    #[error("cannot connect to {addr}: {source}")]
    Connect {
        /// Where the probe connected.
        addr: SocketAddr,
        /// What the connect returned.
        source: io::Error,
    },
    /// The request could not be written.
    #[error("cannot send: {0}")]
    Send(#[source] io::Error),
    /// The answer could not be read.
    #[error("cannot read: {0}")]
    Read(#[source] io::Error),
    /// The server answered, with a status other than 200.
    #[error("unhealthy: {status_line:?}")]
    Unhealthy {
        /// The answer's status line (empty when there was none).
        status_line: String,
    },
    /// No answer within the timeout.
    #[error("no answer from {addr} within {} ms", timeout.as_millis())]
    Timeout {
        /// Where the probe connected.
        addr: SocketAddr,
        /// The probe's timeout.
        timeout: Duration,
    },
}

/// `GET /healthz` at `addr` over plain HTTP/1.1; `Ok` if the answer is 200 within
/// `timeout` (connect, send and read together).
pub async fn probe(addr: SocketAddr, timeout: Duration) -> Result<(), HealthcheckError> {
    let exchange = async {
        let mut stream = tokio::net::TcpStream::connect(addr)
            .await
            .map_err(|source| HealthcheckError::Connect { addr, source })?;
        let request = format!("GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
        stream
            .write_all(request.as_bytes())
            .await
            .map_err(HealthcheckError::Send)?;
        let mut head = Vec::with_capacity(256);
        let mut buf = [0u8; 256];
        while !head.windows(2).any(|w| w == b"\r\n") && head.len() < 4096 {
            let n = stream
                .read(&mut buf)
                .await
                .map_err(HealthcheckError::Read)?;
            if n == 0 {
                break;
            }
            head.extend_from_slice(&buf[..n]);
        }
        let line = String::from_utf8_lossy(&head);
        let status_line = line.lines().next().unwrap_or_default().to_string();
        match status_line.split_whitespace().nth(1) {
            Some("200") => Ok(()),
            _ => Err(HealthcheckError::Unhealthy { status_line }),
        }
    };
    tokio::time::timeout(timeout, exchange)
        .await
        .map_err(|_| HealthcheckError::Timeout { addr, timeout })?
}
