//! The `redis::Client` of a `--store` URL: plain `redis://`, or `rediss://` (TLS,
//! rustls) verified against the public roots built in or the CA of `--redis-ca`; a
//! password or an ACL user and password in the URL is sent with `AUTH` on every
//! (re)connection by the `redis` crate itself.

use std::path::Path;

use super::super::StoreError;

/// The client for `url`, trusting `ca` (PEM, one or more certificates) instead of
/// the public roots built in (`webpki-roots`) when given. A CA with a URL that is
/// not `rediss://`, or a CA file that cannot be read or holds no certificate, is
/// refused: a setting that would be ignored silently is a mistake to report at
/// start-up.
pub(crate) fn client(url: &str, ca: Option<&Path>) -> Result<::redis::Client, StoreError> {
    // rustls needs one crypto provider per process; ring is the one the workspace
    // builds anyway (aws-lc-rs, with post-quantum key exchange, needs a C toolchain
    // and cmake). Installing it again (a second store, a test) changes nothing.
    #[allow(deprecated)]
    let _ = rustls::crypto::ring::default_provider().install_default();
    let invalid =
        |e: &dyn std::fmt::Display| StoreError::Backend(format!("invalid Redis URL: {e}"));
    let Some(ca) = ca else {
        return ::redis::Client::open(url).map_err(|e| invalid(&e));
    };
    if !url.starts_with("rediss://") {
        return Err(StoreError::Backend(format!(
            "--redis-ca {} is given, but the store URL is not rediss:// (TLS)",
            ca.display()
        )));
    }
    let pem = std::fs::read(ca).map_err(|e| {
        StoreError::Backend(format!("cannot read the Redis CA {}: {e}", ca.display()))
    })?;
    use rustls::pki_types::{pem::PemObject, CertificateDer};
    if CertificateDer::pem_slice_iter(&pem).next().is_none() {
        return Err(StoreError::Backend(format!(
            "the Redis CA {} holds no PEM certificate",
            ca.display()
        )));
    }
    let certificates = ::redis::TlsCertificates {
        client_tls: None,
        root_cert: Some(pem),
    };
    ::redis::Client::build_with_tls(url, certificates)
        .map_err(|e| StoreError::Backend(format!("cannot use the Redis CA {}: {e}", ca.display())))
}
