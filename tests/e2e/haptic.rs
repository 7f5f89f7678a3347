//! End-to-end: the haptic process with its drivers, through all processes (lockstep).

use acts_tests::*;

#[test]
fn a_plugin_driver_that_returns_nan_leaves_the_payload_held() {
    let _g = lockstep();
    let build = std::process::Command::new("cargo")
        .args([
            "build",
            "--release",
            "-q",
            "-p",
            "acts-haptic-example-plugin",
        ])
        .current_dir(repo())
        .status()
        .expect("cargo build of the example plugin");
    assert!(build.success());
    let lib = target_dir().join("release/libacts_haptic_example_plugin.so");
    assert!(lib.exists(), "{}", lib.display());
    let cfg = config_variant("hover.toml", "plugin_nan", |c| {
        c.haptic.driver = acts_config::HapticDriver::Plugin;
        c.haptic.plugin_path = lib.display().to_string();
        // The device goes bad after 1 s and disconnects at 2 s.
        c.haptic.plugin_args = "nan_after=1000,disconnect_after=2000".into();
    });
    let r = session(&cfg, "lockstep", Some(3.0), &out_dir("plugin_nan"));
    assert_eq!(r["ended"], "completed");
    // Every bad cycle was caught (zero command, zero force) and counted...
    let faults = r["processes"]["haptic"]["step_errors"].as_u64().unwrap();
    assert!(faults >= 1000, "only {faults} faulty cycles counted");
    // ...and the payload stayed where it was.
    assert!(
        num(&r, "outcome.max_position_error_m") < 0.01,
        "{}",
        r["outcome"]
    );
    // The only force ever rendered is Eq. 47 on the sensor noise of the held payload before the
    // fault: k2 = 4 N per m/s times a few mm/s of velocity noise.
    assert!(
        num(&r, "outcome.max_feedback_force_n") < 0.1,
        "{}",
        r["outcome"]
    );
}
