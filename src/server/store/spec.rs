//! [`StoreSpec`]: which store holds the sessions (`--store`), one variant per backend.

use std::fmt;
use std::str::FromStr;

/// Which [`SessionStore`](super::SessionStore) to use.
#[derive(Clone, PartialEq, Eq)]
pub enum StoreSpec {
    /// [`MemoryStore`](super::MemoryStore).
    Memory,
    /// [`RedisStore`](super::RedisStore) at this URL.
    Redis(String),
}

/// Why a `--store` value names no store.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StoreSpecError {
    /// Neither `memory` nor a Redis URL (`redis://`, `rediss://`, `redis+unix://`,
    /// `unix://`).
    #[error(
        "expected `memory` or a URL redis://[[USER]:PASSWORD@]HOST:PORT/DB (rediss:// for TLS)"
    )]
    Unknown,
    /// A Redis URL the Redis client cannot parse; the message is the client's.
    #[error("not a Redis URL: {0}")]
    BadRedisUrl(String),
    /// A URL ending in `#insecure` (certificate verification off): refused, since
    /// `--redis-ca` verifies a private CA instead.
    #[error(
        "a rediss:// URL cannot turn certificate verification off (#insecure); \
         give the server's CA with --redis-ca instead"
    )]
    Insecure,
}

impl FromStr for StoreSpec {
    type Err = StoreSpecError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "memory" {
            return Ok(Self::Memory);
        }
        let is_redis = ["redis://", "rediss://", "redis+unix://", "unix://"]
            .iter()
            .any(|scheme| s.starts_with(scheme));
        if !is_redis {
            return Err(StoreSpecError::Unknown);
        }
        if s.ends_with("#insecure") {
            return Err(StoreSpecError::Insecure);
        }
        ::redis::Client::open(s).map_err(|e| StoreSpecError::BadRedisUrl(e.to_string()))?;
        Ok(Self::Redis(s.to_string()))
    }
}

impl fmt::Debug for StoreSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// The spec with any password left out, for logs.
impl fmt::Display for StoreSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Memory => f.write_str("memory"),
            // The last `@`: an unencoded `@` in a password must not leak the rest.
            Self::Redis(url) => match url.rsplit_once('@') {
                Some((scheme_and_auth, host)) => {
                    let scheme = scheme_and_auth.split("://").next().unwrap_or("redis");
                    write!(f, "{scheme}://***@{host}")
                }
                None => f.write_str(url),
            },
        }
    }
}
