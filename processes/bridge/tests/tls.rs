//! Who may join a session: with `--tls` (mutual TLS inside QUIC), only a peer whose
//! certificate the session's own authority signed. Three peers try to publish into a listening vehicle's Zenoh session
//! built by the bridge's own config: the station (its certificate), a stranger that trusts
//! the session's authority but shows a certificate from another, and a plain-TCP peer. Only
//! the station is heard.

use acts_bridge::run::zenoh_config;
use acts_bridge::secure::TlsFiles;
use acts_shm_types::topology::Side;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use zenoh::Wait;

fn make_certs(dir: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/make-certs.sh");
    let o = Command::new(script)
        .arg("--out")
        .arg(dir)
        .output()
        .expect("run make-certs.sh");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// Publishes `payload` from a peer built with `connect` and `tls` until `heard` reports it
/// or `patience` runs out; whether it was heard.
fn heard_from(
    connect: &str,
    tls: Option<&TlsFiles>,
    payload: &str,
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    patience: Duration,
) -> bool {
    let cfg = zenoh_config(&[], &[connect.to_string()], tls).expect("peer config");
    let peer = zenoh::open(cfg).wait().expect("open peer");
    let start = Instant::now();
    let mut heard = false;
    while !heard && start.elapsed() < patience {
        peer.put("acts/test/command", payload).wait().expect("put");
        while let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(50)) {
            heard |= s.payload().try_to_string().is_ok_and(|p| p == payload);
        }
    }
    let _ = peer.close().wait();
    heard
}

#[test]
fn only_a_peer_with_the_sessions_certificate_can_publish_into_it() {
    let root = std::env::temp_dir().join(format!("acts-tls-test-{}", std::process::id()));
    let (ours, theirs): (PathBuf, PathBuf) = (root.join("session"), root.join("stranger"));
    make_certs(&ours);
    make_certs(&theirs);
    let port = free_port();
    let listen = format!("quic/127.0.0.1:{port}");
    let vehicle_tls = TlsFiles::of(&ours, Side::Vehicle).unwrap();
    let vehicle =
        zenoh::open(zenoh_config(std::slice::from_ref(&listen), &[], Some(&vehicle_tls)).unwrap())
            .wait()
            .expect("open vehicle");
    let sub = vehicle
        .declare_subscriber("acts/test/command")
        .wait()
        .expect("subscriber");

    // The session's authority certificate is no secret: a stranger may trust it, and shows
    // a certificate of its own authority. The vehicle must refuse it (mutual TLS).
    let stranger = TlsFiles {
        ca: ours.join("ca.pem"),
        ..TlsFiles::of(&theirs, Side::Station).unwrap()
    };
    assert!(
        !heard_from(
            &listen,
            Some(&stranger),
            "stranger",
            &sub,
            Duration::from_secs(3)
        ),
        "a certificate from another authority got in"
    );
    assert!(
        !heard_from(
            &format!("tcp/127.0.0.1:{port}"),
            None,
            "plain",
            &sub,
            Duration::from_secs(3)
        ),
        "a plain TCP peer got in"
    );
    let station = TlsFiles::of(&ours, Side::Station).unwrap();
    assert!(
        heard_from(
            &listen,
            Some(&station),
            "station",
            &sub,
            Duration::from_secs(20)
        ),
        "the session's own station was not heard"
    );
    let _ = vehicle.close().wait();
    let _ = std::fs::remove_dir_all(&root);
}
