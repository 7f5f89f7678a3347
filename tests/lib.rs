//! Helpers for the end-to-end tests: run a session through `scripts/launch.sh` and read its
//! report. A realtime session has the machine alone ([`serial`]); lockstep sessions run on
//! virtual time, so up to one per CPU may run at once ([`lockstep`]: each launcher claims a CPU
//! of its own for its chain).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Once, RwLock, RwLockReadGuard, RwLockWriteGuard};

static MACHINE: RwLock<()> = RwLock::new(());
static BUILT: Once = Once::new();

/// Holds the machine alone: realtime sessions, whose figures are the wall clock's, and runs
/// that use every CPU themselves (`evaluate.sh --suite`).
pub fn serial() -> RwLockWriteGuard<'static, ()> {
    MACHINE.write().unwrap_or_else(|e| e.into_inner())
}

/// Shares the machine with other lockstep sessions (cargo runs one test per CPU at most):
/// virtual time, so what they report does not depend on the load beside them. A session that
/// must spin its hand-offs on two CPUs takes [`serial`].
pub fn lockstep() -> RwLockReadGuard<'static, ()> {
    MACHINE.read().unwrap_or_else(|e| e.into_inner())
}

/// Builds the release binaries once per test binary, before any test starts a session and its
/// clock: a fresh checkout's first session would otherwise build them under the tests' timeouts.
/// It runs `launch.sh --help`, so the build is launch.sh's own (same command, same
/// environment), and every later session's build is a no-op.
pub fn built() {
    BUILT.call_once(|| {
        let t0 = std::time::Instant::now();
        let o = script("launch.sh")
            .arg("--help")
            .output()
            .expect("run scripts/launch.sh --help");
        assert!(
            o.status.success(),
            "scripts/launch.sh could not build the binaries: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let took = t0.elapsed();
        if took > std::time::Duration::from_secs(5) {
            eprintln!("acts-tests: built the release binaries in {took:.0?}");
        }
    });
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Where cargo builds: CARGO_TARGET_DIR when set (relative to the workspace), else target/.
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map_or_else(|| repo().join("target"), |t| repo().join(t))
}

/// A fresh directory under target/e2e.
pub fn out_dir(name: &str) -> PathBuf {
    let d = repo().join("target/e2e").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a variant of a shipped config with `edit` applied.
pub fn config_variant(
    base: &str,
    name: &str,
    edit: impl FnOnce(&mut acts_config::Config),
) -> PathBuf {
    let mut c = acts_config::Config::load(&repo().join("config").join(base)).unwrap();
    edit(&mut c);
    c.validate().unwrap();
    let p = repo().join("target/e2e").join(format!("{name}.toml"));
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, toml::to_string(&c).unwrap()).unwrap();
    p
}

/// Starts `scripts/launch.sh` with `args` and `--out out`, as a user would, without waiting.
/// A command for one of the repo's scripts, run in the repo, in the environment a user's shell
/// has: without the variables cargo sets for this test binary (`CARGO_MANIFEST_DIR`,
/// `CARGO_PKG_*`, ...). Some build scripts track those (ring's), so a script's `cargo build`
/// under them rebuilds ring and its dependants (~2 min on 2 cores), and the user's next
/// build rebuilds them back.
pub fn script(name: &str) -> Command {
    let mut c = Command::new(repo().join("scripts").join(name));
    c.current_dir(repo());
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy();
        let set_by_cargo = k.starts_with("CARGO_PKG_")
            || k.starts_with("CARGO_BIN_")
            || [
                "CARGO_MANIFEST_DIR",
                "CARGO_MANIFEST_PATH",
                "CARGO_MANIFEST_LINKS",
                "CARGO_CRATE_NAME",
                "CARGO_PRIMARY_PACKAGE",
                "CARGO_TARGET_TMPDIR",
                "CARGO_RUSTC_CURRENT_DIR",
            ]
            .contains(&k.as_ref());
        if set_by_cargo {
            c.env_remove(k.as_ref());
        }
    }
    c
}

/// `piped`: capture stdout and stderr (for `wait_with_output`); otherwise discard them.
pub fn spawn_launch(args: &[&str], out: &Path, piped: bool) -> std::process::Child {
    built();
    let io = || {
        if piped {
            std::process::Stdio::piped()
        } else {
            std::process::Stdio::null()
        }
    };
    script("launch.sh")
        .args(args)
        .arg("--out")
        .arg(out)
        .stdout(io())
        .stderr(io())
        .spawn()
        .expect("start scripts/launch.sh")
}

/// A 600 s lockstep hover, for tests that interrupt it (`session`: its id, or the launcher's).
pub fn spawn_long_hover(session: Option<&str>, out: &Path, piped: bool) -> std::process::Child {
    let config = repo().join("config/hover.toml");
    let mut args = vec![
        "--config",
        config.to_str().expect("repo path is UTF-8"),
        "--mode",
        "lockstep",
        "--duration",
        "600",
        "--quiet",
    ];
    if let Some(s) = session {
        args.extend(["--session", s]);
    }
    spawn_launch(&args, out, piped)
}

/// Waits (up to `timeout`) for `acts-<name>` of `session` to run; its pid.
pub fn wait_for_pid(name: &str, session: &str, timeout: std::time::Duration) -> i32 {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(pid) = find_pid(name, session) {
            return pid;
        }
        assert!(
            t0.elapsed() < timeout,
            "acts-{name} of {session} did not start"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

pub fn launch(args: &[&str]) -> Output {
    built();
    script("launch.sh")
        .args(args)
        .arg("--quiet")
        .output()
        .expect("run scripts/launch.sh")
}

/// Runs a session and returns its report; panics with the launcher's output on failure.
pub fn session(config: &Path, mode: &str, duration: Option<f64>, out: &Path) -> Value {
    session_with(config, mode, duration, out, &[])
}

/// [`session`] with more launcher arguments.
pub fn session_with(
    config: &Path,
    mode: &str,
    duration: Option<f64>,
    out: &Path,
    extra: &[&str],
) -> Value {
    let d = duration.map(|d| d.to_string());
    let mut args = vec![
        "--config",
        config.to_str().unwrap(),
        "--mode",
        mode,
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(d) = &d {
        args.extend(["--duration", d.as_str()]);
    }
    args.extend(extra);
    let o = launch(&args);
    assert!(
        o.status.success(),
        "launch failed: {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    report(out)
}

pub fn report(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("valid report.json")
}

pub fn num(v: &Value, path: &str) -> f64 {
    let mut cur = v;
    for k in path.split('.') {
        cur = &cur[k];
    }
    cur.as_f64()
        .unwrap_or_else(|| panic!("report field {path} is not a number: {cur}"))
}

/// Entries of a session left under /dev/shm or /tmp/iceoryx2.
pub fn leftovers(session: &str) -> Vec<PathBuf> {
    let prefix = format!("acts_{session}_");
    let mut found = Vec::new();
    fn walk(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(prefix) {
                    found.push(e.path());
                } else if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                    walk(&e.path(), prefix, found);
                }
            }
        }
    }
    walk(Path::new("/dev/shm"), &prefix, &mut found);
    walk(Path::new("/tmp/iceoryx2"), &prefix, &mut found);
    found
}

/// Sends `signal` to `pid` (a session's process, looked up by the test).
pub fn signal(pid: i32, signal: i32) {
    // SAFETY: kill(2) takes two integers and touches no memory of ours.
    unsafe { libc::kill(pid, signal) };
}

/// Pid of the running process `acts-<name>` of `session`, from /proc.
pub fn find_pid(name: &str, session: &str) -> Option<i32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|s| String::from_utf8_lossy(s).to_string())
            .collect();
        if args
            .first()
            .is_some_and(|a| a.ends_with(&format!("acts-{name}")))
            && args
                .windows(2)
                .any(|w| w[0] == "--session" && w[1] == session)
        {
            return Some(pid);
        }
    }
    None
}
