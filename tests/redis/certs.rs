//! Certificates made at test time with `rcgen`: a CA and a server certificate it
//! signed for 127.0.0.1, so that a TLS `redis-server` can be verified as a client
//! verifies a managed Redis — nothing checked in, nothing expiring in the tree.

use std::path::{Path, PathBuf};

use rcgen::{BasicConstraints, CertificateParams, CertifiedIssuer, IsCa, KeyPair};

/// A server certificate and its key, and the CA that signed it, as PEM files.
#[derive(Debug, Clone)]
pub struct ServerCert {
    pub cert: PathBuf,
    pub key: PathBuf,
    /// The CA's certificate: what `--redis-ca` must name.
    pub ca: PathBuf,
}

/// A fresh CA and a certificate it signed for `127.0.0.1` and `localhost`, written
/// to `dir`.
pub fn server_cert(dir: &Path) -> ServerCert {
    std::fs::create_dir_all(dir).expect("cert dir");
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).expect("ca params");
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca_params
        .distinguished_name
        .push(rcgen::DnType::CommonName, "coax test CA");
    let ca =
        CertifiedIssuer::self_signed(ca_params, KeyPair::generate().expect("ca key")).expect("ca");
    let key = KeyPair::generate().expect("server key");
    let params = CertificateParams::new(vec!["127.0.0.1".to_string(), "localhost".to_string()])
        .expect("server params");
    let cert = params.signed_by(&key, &ca).expect("server cert");
    let files = ServerCert {
        cert: dir.join("redis.crt"),
        key: dir.join("redis.key"),
        ca: dir.join("ca.crt"),
    };
    std::fs::write(&files.cert, cert.pem()).expect("write cert");
    std::fs::write(&files.key, key.serialize_pem()).expect("write key");
    std::fs::write(&files.ca, ca.pem()).expect("write ca");
    files
}
