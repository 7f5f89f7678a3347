//! acts-suite: the generated scenario suite's scenes and its summary.
//!
//!   acts-suite generate --seeds N [--first K] [--family F] --out DIR
//!   acts-suite summarize DIR [--min-rate R]
//!
//! `generate` writes scenes K..K+N-1 (the families take turns, or all of family F) as
//! DIR/<family>-<seed>.toml and prints their paths. `summarize` reads DIR/<scene>/report.json
//! for every scene file in DIR and prints the pass rate per family and every failing scene
//! with its missed marks; it exits 1 when the overall rate is below R (default 0.95).

use acts_suite::{Family, family_of, scene, scene_name};
use clap::{Parser, Subcommand};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Generated scenes of the acts scenario suite, and its summary"
)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Write seeded scenes as config files and print their paths.
    Generate {
        /// How many scenes.
        #[arg(long, default_value_t = 14)]
        seeds: u64,
        /// Seed of the first scene.
        #[arg(long, default_value_t = 0)]
        first: u64,
        /// Only this family (forest, gap, window, ceiling, corridor, columns, mixed).
        #[arg(long)]
        family: Option<String>,
        /// Directory for the scene files.
        #[arg(long)]
        out: PathBuf,
    },
    /// Pass rate per family and the failing scenes of a suite run.
    Summarize {
        /// The suite's directory (scene files and one session directory per scene).
        dir: PathBuf,
        /// Exit 1 below this overall pass rate.
        #[arg(long, default_value_t = 0.95)]
        min_rate: f64,
    },
}

fn main() -> ExitCode {
    match Args::parse().cmd {
        Cmd::Generate {
            seeds,
            first,
            family,
            out,
        } => {
            let only = match family.as_deref().map(|f| (f, Family::from_name(f))) {
                Some((f, None)) => {
                    eprintln!("acts-suite: --family {f}: one of {}", names());
                    return ExitCode::from(2);
                }
                Some((_, some)) => some,
                None => None,
            };
            if let Err(e) = std::fs::create_dir_all(&out) {
                eprintln!("acts-suite: {}: {e}", out.display());
                return ExitCode::FAILURE;
            }
            for seed in first..first + seeds {
                let f = only.unwrap_or_else(|| family_of(seed));
                let c = match scene(f, seed) {
                    Ok(c) => c,
                    Err(e) => {
                        eprintln!("acts-suite: {e}");
                        return ExitCode::FAILURE;
                    }
                };
                let path = out.join(format!("{}.toml", scene_name(f, seed)));
                let text = format!(
                    "# Scene {} of the generated suite (acts-suite generate --first {seed} \
                     --seeds 1{}).\n{}",
                    c.scenario,
                    only.map(|f| format!(" --family {f}")).unwrap_or_default(),
                    toml::to_string(&c).expect("a config serializes")
                );
                if let Err(e) = std::fs::write(&path, text) {
                    eprintln!("acts-suite: {}: {e}", path.display());
                    return ExitCode::FAILURE;
                }
                println!("{}", path.display());
            }
            ExitCode::SUCCESS
        }
        Cmd::Summarize { dir, min_rate } => summarize(&dir, min_rate),
    }
}

fn names() -> String {
    Family::ALL.map(|f| f.name()).join(", ")
}

/// Each scene's verdict and missed marks, `None` when it left no report.
fn outcome(dir: &Path, name: &str) -> Option<(bool, Vec<String>)> {
    let text = std::fs::read_to_string(dir.join(name).join("report.json")).ok()?;
    let v: Value = serde_json::from_str(&text).ok()?;
    let o = &v["outcome"];
    let missed = o["marks"]
        .as_array()
        .map(|m| {
            m.iter()
                .filter(|m| m["pass"] != true)
                .map(|m| {
                    format!(
                        "{}: {} ({})",
                        m["name"].as_str().unwrap_or("?"),
                        m["value"].as_str().unwrap_or("?"),
                        m["limit"].as_str().unwrap_or("?")
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    Some((o["verdict"] == "pass", missed))
}

fn summarize(dir: &Path, min_rate: f64) -> ExitCode {
    let Ok(entries) = std::fs::read_dir(dir) else {
        eprintln!("acts-suite: no directory {}", dir.display());
        return ExitCode::from(2);
    };
    let mut scenes: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.strip_suffix(".toml").map(str::to_owned)
        })
        .collect();
    scenes.sort_by_key(|n| {
        let (f, s) = n.rsplit_once('-').unwrap_or((n, "0"));
        (f.to_owned(), s.parse::<u64>().unwrap_or(0))
    });
    if scenes.is_empty() {
        eprintln!("acts-suite: no scene files in {}", dir.display());
        return ExitCode::from(2);
    }
    let mut per: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut failures = Vec::new();
    for n in &scenes {
        let family = n.rsplit_once('-').map_or(n.as_str(), |(f, _)| f).to_owned();
        let e = per.entry(family).or_default();
        e.0 += 1;
        match outcome(dir, n) {
            Some((true, _)) => e.1 += 1,
            Some((false, missed)) => failures.push((n.clone(), missed.join("; "))),
            None => failures.push((n.clone(), "no report (the session did not complete)".into())),
        }
    }
    println!("| family | scenes | passed | pass rate |");
    println!("|--------|--------|--------|-----------|");
    let (mut total, mut passed) = (0, 0);
    for (f, (n, p)) in &per {
        println!(
            "| {f} | {n} | {p} | {:.0} % |",
            100.0 * *p as f64 / *n as f64
        );
        total += n;
        passed += p;
    }
    let rate = passed as f64 / total as f64;
    println!("| all | {total} | {passed} | {:.1} % |", 100.0 * rate);
    for (n, why) in &failures {
        println!("{n} missed {why}");
        println!(
            "  re-run: scripts/launch.sh --config {}",
            dir.join(format!("{n}.toml")).display()
        );
    }
    if rate + 1e-12 < min_rate {
        println!(
            "pass rate {:.1} % is below {:.1} %",
            100.0 * rate,
            100.0 * min_rate
        );
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
