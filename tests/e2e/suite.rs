//! End-to-end: a handful of the generated suite's scenes (one per family, seeds 7-13) through
//! `scripts/evaluate.sh --suite`, as a user runs it; every scene must meet its marks (goal,
//! clearance >= 0.3 m, tensions in [0.1, 10] N, no collision). The full suite (200 scenes,
//! 99 %, its failures explained in docs/measurements.md) is a script:
//! `scripts/evaluate.sh --suite --seeds 200`.

use acts_tests::*;

#[test]
fn one_scene_of_every_family_meets_its_marks() {
    let _g = serial();
    let out = out_dir("suite");
    built();
    let run = script("evaluate.sh")
        .args([
            "--suite", "--first", "7", "--seeds", "7", "--jobs", "1", "--out",
        ])
        .arg(&out)
        .env("CARGO_TARGET_DIR", target_dir())
        .output()
        .expect("scripts/evaluate.sh runs");
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The table names every family with its scene, each passed.
    for f in acts_suite::Family::ALL {
        assert!(
            text.contains(&format!("| {f} | 1 | 1 | 100 % |")),
            "{f}:\n{text}"
        );
    }
    assert!(text.contains("| all | 7 | 7 | 100.0 % |"), "{text}");
    // Each scene is a config file that can be re-run alone, and each session left its report.
    for k in 7..14 {
        let name = acts_suite::scene_name(acts_suite::family_of(k), k);
        assert!(out.join(format!("{name}.toml")).is_file(), "{name}.toml");
        let r = report(&out.join(&name));
        assert_eq!(r["outcome"]["verdict"], "pass", "{name}");
        // A passing scene's recording goes once it has passed (200 would fill ~34 GB).
        assert!(
            !out.join(&name).join("session.mcap").exists(),
            "{name}: the recording of a passing scene is kept"
        );
    }
}
