//! `gaitd optimum` end to end: the six-legged optimum and its witness, JSON output, damaged legs,
//! the bounded answer, and clear errors for bad input.

use std::path::Path;
use std::process::{Command, Output};

/// `gaitd` on the paper's model, whose optima docs/optimum.md quotes.
fn gaitd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gaitd"))
        .args(args)
        .args(["--model", "paper"])
        .output()
        .expect("gaitd runs")
}

fn stdout(output: &Output) -> String {
    assert!(
        output.status.success(),
        "gaitd failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&stdout(&gaitd(args))).expect("valid JSON")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn six_legged_optimum_is_the_tripod_and_its_witness_evaluates_to_it() {
    let text = stdout(&gaitd(&["optimum", "--legs", "6"]));
    assert!(text.starts_with("optimum 9.500000 u per move"), "{text}");
    assert!(text.contains("witness gait (tripod; 9.500000 over 100 moves)"));
    assert!(text.contains("46656 states (729 solved"));

    let report = json(&["optimum", "--legs", "6", "--json", "--threads", "1"]);
    assert_eq!(report["exact"], true);
    assert_eq!(report["optimum"]["fitness"], 9.5);
    assert_eq!(report["witness_class"], "tripod");
    assert_eq!(report["bound"]["fitness"], 9.5);
    // The witness, fed back to `gaitd evaluate`, scores the optimum.
    let dir = tempfile::tempdir().unwrap();
    let witness = write(dir.path(), "witness.json", &report["witness"].to_string());
    let evaluated: serde_json::Value =
        serde_json::from_str(&stdout(&gaitd(&["evaluate", &witness, "--json"]))).unwrap();
    assert_eq!(evaluated["fitness"], 9.5);
    assert_eq!(evaluated["class"], "tripod");
}

#[test]
fn a_disabled_leg_lowers_the_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let caps = write(
        dir.path(),
        "caps.toml",
        "legs = 6\n[leg.4]\nmax_down = 10.0\n",
    );
    let report = json(&["optimum", "--legs", "6", "--capabilities", &caps, "--json"]);
    assert_eq!(report["exact"], true);
    assert_eq!(report["collapsed_legs"], 1 << 4);
    let fitness = report["optimum"]["fitness"].as_f64().unwrap();
    assert!(fitness < 9.5, "{fitness}");
    assert!(report["bound"]["fitness"].as_f64().unwrap() >= fitness);
}

#[test]
fn eight_legs_beyond_the_limit_get_a_certified_bound() {
    let report = json(&[
        "optimum",
        "--legs",
        "8",
        "--max-pass-moves",
        "1000",
        "--json",
    ]);
    assert_eq!(report["exact"], false);
    assert_eq!(report["best_known_source"], "quadripod");
    assert_eq!(report["best_known"]["fitness"], 10.0);
    assert_eq!(report["bound"]["fitness"], 10.0);
    assert_eq!(report["certified"], true);
    let text = stdout(&gaitd(&[
        "optimum",
        "--legs",
        "8",
        "--max-pass-moves",
        "1000",
    ]));
    assert!(text.contains("no exact solution: an improvement pass would examine"));
    assert!(text.contains("certified optimal"));
}

#[test]
fn bad_input_gets_clear_errors() {
    let output = gaitd(&["optimum", "--legs", "7"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("unsupported leg count 7"));

    let dir = tempfile::tempdir().unwrap();
    let caps = write(dir.path(), "caps.toml", "legs = 8\n");
    let output = gaitd(&["optimum", "--legs", "6", "--capabilities", &caps]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("is for 8 legs"));

    let caps = write(
        dir.path(),
        "bad.toml",
        "legs = 6\n[leg.1]\nmax_back = -3.0\n",
    );
    let output = gaitd(&["optimum", "--legs", "6", "--capabilities", &caps]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("leg 1 max_back is -3"), "{stderr}");

    let output = gaitd(&["optimum", "--legs", "6", "--threads", "0"]);
    assert!(!output.status.success());
}
