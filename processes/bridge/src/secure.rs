//! Who may join a session: mutual TLS on the Zenoh link.
//!
//! With `--tls DIR` both sides speak QUIC, whose TLS 1.3 carries the session (endpoints
//! `quic/HOST:PORT`), and each shows a
//! certificate signed by the session's own certificate authority, `DIR/ca.pem`: the vehicle
//! `DIR/vehicle.{pem,key}`, the station `DIR/station.{pem,key}` (made by
//! `scripts/make-certs.sh`, never committed). A peer without such a certificate cannot open a
//! link, so it can neither publish into the session nor read it; the side that connects also
//! checks that the other's certificate names the host it dialled. Without `--tls`, plain TCP:
//! for a trusted network or an SSH tunnel only.
//!
//! Why QUIC and not Zenoh's TLS-over-TCP link (`tls/`): that link reads and writes one rustls
//! stream from two tasks at once, which rustls does not support (eclipse-zenoh/zenoh#2557);
//! with the session's two-way traffic it corrupted memory and aborted a station's bridge
//! after 13 s (zenoh 1.10.2). QUIC's streams are read and written apart, with the same
//! certificates and mutual authentication.

use acts_shm_types::topology::Side;
use std::path::{Path, PathBuf};

/// The files one side needs from the certificate directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    pub ca: PathBuf,
    pub certificate: PathBuf,
    pub private_key: PathBuf,
}

impl TlsFiles {
    /// `dir`'s files for `side`; every one must exist (the error names the missing one).
    pub fn of(dir: &Path, side: Side) -> Result<Self, String> {
        let role = side.as_str();
        let f = Self {
            ca: dir.join("ca.pem"),
            certificate: dir.join(format!("{role}.pem")),
            private_key: dir.join(format!("{role}.key")),
        };
        for p in [&f.ca, &f.certificate, &f.private_key] {
            if !p.is_file() {
                return Err(format!(
                    "--tls {}: {} is missing (make them with scripts/make-certs.sh)",
                    dir.display(),
                    p.display()
                ));
            }
        }
        Ok(f)
    }

    /// Zenoh config entries (key, JSON5 value): mutual TLS with this side's certificate,
    /// both when it listens and when it connects.
    pub fn zenoh_entries(&self) -> Vec<(String, String)> {
        let path = |p: &Path| serde_json::Value::from(p.display().to_string()).to_string();
        let (cert, key) = (path(&self.certificate), path(&self.private_key));
        [
            ("root_ca_certificate", path(&self.ca)),
            ("listen_certificate", cert.clone()),
            ("listen_private_key", key.clone()),
            ("connect_certificate", cert),
            ("connect_private_key", key),
            ("enable_mtls", "true".into()),
            ("verify_name_on_connect", "true".into()),
        ]
        .into_iter()
        .map(|(k, v)| (format!("transport/link/tls/{k}"), v))
        .collect()
    }
}

/// Endpoints must match the transport: `quic/` with `--tls`, `tcp/` without.
pub fn check_endpoints(endpoints: &[String], tls: bool) -> Result<(), String> {
    for e in endpoints {
        if e.starts_with("tls/") {
            return Err(format!(
                "endpoint {e}: Zenoh's tls/ link is unsound under two-way traffic \
                 (eclipse-zenoh/zenoh#2557); give quic/HOST:PORT with --tls DIR"
            ));
        }
        let ok = if tls {
            e.starts_with("quic/")
        } else {
            e.starts_with("tcp/")
        };
        if !ok {
            return Err(if tls {
                format!("endpoint {e}: with --tls, give quic/HOST:PORT")
            } else if e.starts_with("quic/") {
                format!("endpoint {e}: a quic/ endpoint needs --tls DIR (the certificates)")
            } else {
                format!("endpoint {e}: give tcp/HOST:PORT (or quic/HOST:PORT with --tls DIR)")
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_must_match_the_transport() {
        let v = |s: &str| vec![s.to_string()];
        let err = |s: &str, tls| check_endpoints(&v(s), tls).unwrap_err();
        assert!(check_endpoints(&v("tcp/127.0.0.1:7447"), false).is_ok());
        assert!(check_endpoints(&v("quic/127.0.0.1:7447"), true).is_ok());
        assert!(err("tcp/127.0.0.1:7447", true).contains("quic/"));
        assert!(err("quic/h:1", false).contains("--tls"));
        assert!(err("tls/h:1", true).contains("2557"));
        assert!(check_endpoints(&v("udp/h:1"), false).is_err());
    }

    #[test]
    fn a_missing_certificate_is_named() {
        let dir = std::env::temp_dir().join(format!("acts-tls-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ca.pem"), "x").unwrap();
        let e = TlsFiles::of(&dir, Side::Vehicle).unwrap_err();
        assert!(e.contains("vehicle.pem"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
