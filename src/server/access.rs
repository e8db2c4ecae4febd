//! Who may call the API and how often (docs/security.md): API keys that name a
//! tenant, the optional key of `/metrics`, and a request rate limit per tenant.
//!
//! - With no keys file the server is open: every request belongs to the one
//!   tenant [`Tenant::open`], and start-up logs a warning.
//! - With a keys file every `/v1` request needs `Authorization: Bearer KEY`;
//!   without a valid key it is answered 401 with `WWW-Authenticate: Bearer`.
//! - Keys are stored as SHA-256 digests (the file may hold `tenant:sha256:<hex>`
//!   instead of the key itself) and compared in constant time against every
//!   configured digest; neither the key nor the header is ever logged.
//! - `/healthz`, `/readyz`, `/openapi.json`, `/docs` and `/ui` are always open; `/metrics`
//!   needs `Bearer METRICS_KEY` when `--metrics-key` is set.

use std::fmt;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use clap::Args;
use governor::clock::Clock;
use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use super::error::ApiError;
use super::retry_after::retry_after_secs;
use super::tenant::Tenant;

/// The flags of access control, each also an environment variable. Its `Debug`
/// hides the metrics key.
#[derive(Clone, Default, Args)]
pub struct AccessSettings {
    /// File of API keys, one `tenant:key` or `tenant:sha256:<hex of SHA-256(key)>`
    /// a line, `#` comments. With it every `/v1` request needs
    /// `Authorization: Bearer KEY`; without it the API is open.
    #[arg(long = "api-keys", env = "COAX_API_KEYS_FILE")]
    pub api_keys_file: Option<PathBuf>,
    /// The bearer token `/metrics` requires; unset: `/metrics` is open.
    #[arg(long, env = "COAX_METRICS_KEY", hide_env_values = true)]
    pub metrics_key: Option<String>,
    /// Most live sessions one tenant may hold; creating one more is answered 429.
    /// Unset: only the server-wide `--max-sessions` applies.
    #[arg(long, env = "COAX_MAX_SESSIONS_PER_TENANT",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_sessions_per_tenant: Option<u64>,
    /// Sustained `/v1` requests per second one tenant may make; past it (and the
    /// burst) requests are answered 429. Unset: no rate limit.
    #[arg(long, env = "COAX_RATE_LIMIT_PER_SEC",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub rate_limit_per_sec: Option<u32>,
    /// Requests one tenant may make at once above the sustained rate
    /// (default: one second's worth, `--rate-limit-per-sec`).
    #[arg(long, env = "COAX_RATE_LIMIT_BURST", requires = "rate_limit_per_sec",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub rate_limit_burst: Option<u32>,
}

impl fmt::Debug for AccessSettings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("AccessSettings")
            .field("api_keys_file", &self.api_keys_file)
            .field(
                "metrics_key",
                &self.metrics_key.as_ref().map(|_| "<hidden>"),
            )
            .field("max_sessions_per_tenant", &self.max_sessions_per_tenant)
            .field("rate_limit_per_sec", &self.rate_limit_per_sec)
            .field("rate_limit_burst", &self.rate_limit_burst)
            .finish()
    }
}

/// Why an API keys file cannot be used. The messages name the file and the line,
/// never a key.
#[derive(Debug, thiserror::Error)]
pub enum KeysFileError {
    #[error("cannot read the API keys file {}: {source}", path.display())]
    Unreadable {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {error}", path.display())]
    Invalid { path: PathBuf, error: KeysError },
}

/// What is wrong with the text of an API keys file ([`ApiKeys::parse`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeysError {
    #[error("line {line}: expected `tenant:key`")]
    NoColon { line: usize },
    #[error("line {line}: empty tenant or key")]
    Empty { line: usize },
    #[error("line {line}: `sha256:` must be followed by 64 hex digits")]
    BadDigest { line: usize },
    #[error("the API keys file has no keys")]
    NoKeys,
}

/// A SHA-256 digest of a key.
type KeyDigest = [u8; 32];

fn digest(key: &str) -> KeyDigest {
    Sha256::digest(key.as_bytes()).into()
}

/// The configured API keys, as digests with their tenants.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKeys {
    entries: Vec<(Tenant, KeyDigest)>,
}

impl fmt::Debug for ApiKeys {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ApiKeys")
            .field("keys", &self.entries.len())
            .finish_non_exhaustive()
    }
}

impl ApiKeys {
    /// Reads a keys file (see [`ApiKeys::parse`]).
    pub fn load(path: &Path) -> Result<Self, KeysFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| KeysFileError::Unreadable {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text).map_err(|error| KeysFileError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }

    /// Keys from `text`: one `tenant:key` or `tenant:sha256:<64 hex digits>` a line;
    /// blank lines and lines starting with `#` are skipped. A tenant is non-empty
    /// and has no `:`; a key is non-empty. Errors name the line, never the key.
    pub fn parse(text: &str) -> Result<Self, KeysError> {
        let mut entries = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let line_no = n + 1;
            let (tenant, key) = line
                .split_once(':')
                .ok_or(KeysError::NoColon { line: line_no })?;
            // `tenant: key` (a space after the colon) means the key `key`: a key is
            // never taken with surrounding whitespace, which no client would send.
            let (tenant, key) = (tenant.trim(), key.trim());
            if tenant.is_empty() || key.is_empty() {
                return Err(KeysError::Empty { line: line_no });
            }
            let digest = match key.strip_prefix("sha256:") {
                Some(hex) => {
                    parse_hex_digest(hex.trim()).ok_or(KeysError::BadDigest { line: line_no })?
                }
                None => digest(key),
            };
            entries.push((Tenant::new(tenant), digest));
        }
        if entries.is_empty() {
            return Err(KeysError::NoKeys);
        }
        Ok(Self { entries })
    }

    /// The tenant whose key is `key`. Every configured digest is compared, in
    /// constant time, whichever matches.
    pub fn tenant_of(&self, key: &str) -> Option<&Tenant> {
        let presented = digest(key);
        let mut found = None;
        for (tenant, expected) in &self.entries {
            if bool::from(expected.ct_eq(&presented)) {
                found = found.or(Some(tenant));
            }
        }
        found
    }

    /// How many distinct tenants have keys.
    pub fn tenants(&self) -> usize {
        let mut names: Vec<&str> = self.entries.iter().map(|(t, _)| t.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        names.len()
    }
}

fn parse_hex_digest(hex: &str) -> Option<KeyDigest> {
    if hex.len() != 64 || !hex.is_ascii() {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(out)
}

/// Access control as the middleware applies it.
pub struct Access {
    keys: Option<ApiKeys>,
    metrics_key: Option<KeyDigest>,
    limiter: Option<DefaultKeyedRateLimiter<Tenant>>,
}

impl fmt::Debug for Access {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Access")
            .field("keys", &self.keys)
            .field("metrics_key", &self.metrics_key.is_some())
            .field("rate_limited", &self.limiter.is_some())
            .finish()
    }
}

impl Access {
    /// Access control from `settings`; reads the keys file.
    pub fn from_settings(settings: &AccessSettings) -> Result<Self, KeysFileError> {
        let keys = settings
            .api_keys_file
            .as_deref()
            .map(ApiKeys::load)
            .transpose()?;
        let limiter = settings.rate_limit_per_sec.map(|rate| {
            let rate = NonZeroU32::new(rate).unwrap_or(NonZeroU32::MIN);
            let burst = settings
                .rate_limit_burst
                .and_then(NonZeroU32::new)
                .unwrap_or(rate);
            RateLimiter::keyed(Quota::per_second(rate).allow_burst(burst))
        });
        Ok(Self {
            keys,
            metrics_key: settings.metrics_key.as_deref().map(digest),
            limiter,
        })
    }

    /// How many tenants requests can belong to: 1 without keys (every client is the
    /// one open tenant), else the keys file's distinct tenants.
    pub fn tenants(&self) -> usize {
        self.keys.as_ref().map_or(1, ApiKeys::tenants)
    }

    /// Whether `/v1` needs a key.
    pub fn is_open(&self) -> bool {
        self.keys.is_none()
    }

    /// The API keys, or `None` when `/v1` is open.
    pub fn keys(&self) -> Option<&ApiKeys> {
        self.keys.as_ref()
    }

    /// The tenant of a `/v1` request with these headers, or why it is refused.
    fn authenticate(&self, headers: &axum::http::HeaderMap) -> Result<Tenant, ApiError> {
        refuse_repeated_authorization(headers)?;
        let Some(keys) = &self.keys else {
            return Ok(Tenant::open());
        };
        bearer(headers)
            .and_then(|key| keys.tenant_of(key))
            .cloned()
            .ok_or(ApiError::Unauthorized)
    }

    /// Whether a `/metrics` request with these headers may be answered (a request
    /// with two `Authorization` headers is refused before this).
    fn may_read_metrics(&self, headers: &axum::http::HeaderMap) -> bool {
        match &self.metrics_key {
            None => true,
            Some(expected) => {
                bearer(headers).is_some_and(|key| bool::from(expected.ct_eq(&digest(key))))
            }
        }
    }

    /// Takes one request from `tenant`'s allowance; refused with how long to wait.
    fn admit(&self, tenant: &Tenant) -> Result<(), ApiError> {
        let Some(limiter) = &self.limiter else {
            return Ok(());
        };
        limiter.check_key(tenant).map_err(|not_until| {
            let wait = not_until.wait_time_from(limiter.clock().now());
            ApiError::RateLimited {
                retry_after: retry_after_secs(wait),
            }
        })
    }
}

/// A request with more than one `Authorization` header is refused (400): which one
/// counts would otherwise be up to each proxy on the way.
fn refuse_repeated_authorization(headers: &axum::http::HeaderMap) -> Result<(), ApiError> {
    if headers
        .get_all(header::AUTHORIZATION)
        .iter()
        .nth(1)
        .is_some()
    {
        return Err(ApiError::BadHeader {
            name: "authorization",
            message: "a request may carry one `Authorization` header".into(),
        });
    }
    Ok(())
}

/// The token of an `Authorization: Bearer TOKEN` header.
fn bearer(headers: &axum::http::HeaderMap) -> Option<&str> {
    let value = headers.get(header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, token) = value.split_once(' ')?;
    let token = token.trim();
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

/// The middleware: authenticates and rate-limits `/v1` requests, putting the
/// [`Tenant`] in the request's extensions, and guards `/metrics`.
pub(crate) async fn guard(
    State(access): State<Arc<Access>>,
    mut req: Request,
    next: Next,
) -> Response {
    let path = req.uri().path();
    if path == "/v1" || path.starts_with("/v1/") {
        let tenant = match access.authenticate(req.headers()) {
            Ok(tenant) => tenant,
            Err(e) => return e.into_response(),
        };
        if let Err(e) = access.admit(&tenant) {
            return e.into_response();
        }
        req.extensions_mut().insert(tenant);
    } else if path == "/metrics" {
        if let Err(e) = refuse_repeated_authorization(req.headers()) {
            return e.into_response();
        }
        if !access.may_read_metrics(req.headers()) {
            return ApiError::Unauthorized.into_response();
        }
    }
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_keys_file_names_tenants_by_plain_or_hashed_keys() {
        let hashed: String = digest("s3cret-b")
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let keys = ApiKeys::parse(&format!(
            "# comment\n\ntenant-a:s3cret-a\ntenant-b:sha256:{hashed}\n"
        ))
        .expect("valid");
        assert_eq!(keys.tenant_of("s3cret-a"), Some(&Tenant::new("tenant-a")));
        assert_eq!(keys.tenant_of("s3cret-b"), Some(&Tenant::new("tenant-b")));
        assert_eq!(keys.tenant_of("s3cret-c"), None);
        assert_eq!(keys.tenant_of(&format!("sha256:{hashed}")), None);
        assert_eq!(keys.tenants(), 2);
    }

    #[test]
    fn a_space_after_the_colon_is_not_part_of_the_key() {
        let keys = ApiKeys::parse("tenant-a: s3cret-a \n").expect("valid");
        assert_eq!(keys.tenant_of("s3cret-a"), Some(&Tenant::new("tenant-a")));
        assert_eq!(keys.tenant_of(" s3cret-a "), None);
        assert!(ApiKeys::parse("tenant-a:   \n").is_err());
    }

    #[test]
    fn a_bad_keys_file_is_refused_without_echoing_the_key() {
        for text in ["", "# only\n", "no-colon-secret", ":key", "t:sha256:abc"] {
            let e = ApiKeys::parse(text).expect_err(text).to_string();
            assert!(!e.contains("secret"), "{e}");
        }
    }
}
