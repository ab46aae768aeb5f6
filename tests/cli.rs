//! The command line end to end: documents on stdout, bad input as exit status 2 with one line
//! on stderr naming the field and the rule.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(name)
}

fn temp_json(text: &str) -> tempfile_lite::TempFile {
    tempfile_lite::TempFile::with(text)
}

/// A file that removes itself; enough for these tests without another dependency.
mod tempfile_lite {
    use super::*;
    pub struct TempFile(pub PathBuf);
    impl TempFile {
        pub fn with(text: &str) -> TempFile {
            static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let path = std::env::temp_dir().join(format!("origami-crawl-cli-{}-{k}.json", std::process::id()));
            std::fs::File::create(&path).unwrap().write_all(text.as_bytes()).unwrap();
            TempFile(path)
        }
    }
    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}

fn json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// Every number in the document is finite (serde_json writes NaN as null: none may appear).
fn assert_no_nulls_in_numbers(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| assert_no_nulls_in_numbers(x, &format!("{path}.{k}"))),
        serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| assert_no_nulls_in_numbers(x, &format!("{path}[{i}]"))),
        serde_json::Value::Number(n) => assert!(n.as_f64().unwrap().is_finite(), "{path}"),
        _ => {}
    }
}

#[test]
fn simulate_prints_cycles_and_a_summary() {
    let out = bin()
        .args(["simulate", "--design"])
        .arg(example("design-iii.json"))
        .arg("--schedule")
        .arg(example("schedule-iii.json"))
        .output()
        .unwrap();
    let doc = json(&out);
    let cycles = doc["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 14 + 55);
    assert_eq!(doc["summary"]["cycles"], 69);
    assert_eq!(cycles[14]["segment"], 1);
    assert_eq!(cycles[14]["cycle"], 0);
    for c in cycles {
        assert_eq!(c["com"].as_array().unwrap().len(), 2);
        assert!(c["step_mm"].as_f64().unwrap() >= 0.0);
        for name in c["contacts"].as_array().unwrap() {
            assert!(["V", "E_A", "E_B", "E_C", "E_D", "K_BL", "K_BR", "K_TR", "K_TL"].contains(&name.as_str().unwrap()));
        }
    }
    let turns: f64 = cycles.iter().map(|c| c["turn_deg"].as_f64().unwrap()).sum();
    assert!((turns - doc["summary"]["net_turn_deg"].as_f64().unwrap()).abs() < 1e-9);
    assert!(doc["failure"].is_null());
    assert!(doc.get("steps").is_none());
    assert_no_nulls_in_numbers(&doc, "");
}

#[test]
fn simulate_with_steps_lists_every_half_degree() {
    let schedule = temp_json(r#"{"segments":[{"beta_min":170,"beta_max":175,"cycles":2}]}"#);
    let out = bin()
        .args(["simulate", "--design"])
        .arg(example("design-ii.json"))
        .arg("--schedule")
        .arg(&schedule.0)
        .arg("--steps")
        .output()
        .unwrap();
    let doc = json(&out);
    let steps = doc["steps"].as_array().unwrap();
    // 10 steps to fold to 175°, then 2 × (10 fast + 10 slow).
    assert_eq!(steps.len(), 10 + 2 * 20);
    assert_eq!(steps[9]["beta"], 175.0);
    assert_eq!(steps[19]["beta"], 170.0);
    for s in steps {
        let total: f64 = s["contacts"].as_array().unwrap().iter().map(|c| c["N_mN"].as_f64().unwrap()).sum();
        assert!(total > 0.0);
        assert!(["fold", "inflate", "deflate"].contains(&s["phase"].as_str().unwrap()));
    }
    assert_no_nulls_in_numbers(&doc, "");
}

#[test]
fn analyze_prints_the_report() {
    let out = bin().args(["analyze", "--design"]).arg(example("design-ii.json")).output().unwrap();
    let doc = json(&out);
    assert_eq!(doc["valid"], true);
    assert_eq!(doc["class"], "straight_only");
    assert!(doc["L_mm"].as_f64().unwrap() > 1.0);
    assert_eq!(doc["modes"][0]["kind"], "straight");
    assert_no_nulls_in_numbers(&doc, "");
}

/// Runs a command expected to fail on input; returns its one stderr line.
fn rejected(args: &[&str], files: &[(&str, &str)]) -> String {
    let temps: Vec<_> = files.iter().map(|(_, text)| temp_json(text)).collect();
    let mut cmd = bin();
    cmd.args(args);
    for ((flag, _), t) in files.iter().zip(&temps) {
        cmd.arg(flag).arg(&t.0);
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

const DESIGN: &str = r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#;
const SCHEDULE: &str = r#"{"segments":[{"beta_min":157,"beta_max":163,"cycles":2}]}"#;

#[test]
fn bad_designs_are_rejected_naming_the_field() {
    let cases = [
        (r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36,"z":1}"#, "z"),
        (r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27}"#, "y_v"),
        (r#"{"b":NaN,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#, "b"),
        (r#"{"b":90,"h":1e999,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#, "h"),
        (r#"{"b":90,"h":135,"theta1":"x","theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#, "theta1"),
        (r#"{"b":90,"h":135,"theta1":140,"theta2":120,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#, "theta2"),
        (r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":95,"y_v":36}"#, "x_v"),
        (r#"{"b":-90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#, "b"),
    ];
    for (design, field) in cases {
        for cmd in ["simulate", "analyze"] {
            let mut files = vec![("--design", design)];
            if cmd == "simulate" {
                files.push(("--schedule", SCHEDULE));
            }
            let line = rejected(&[cmd], &files);
            assert!(line.contains(field), "{design}: {line}");
        }
    }
}

#[test]
fn bad_schedules_are_rejected_naming_the_field() {
    let cases = [
        (r#"{"segments":[{"beta_min":157,"beta_max":190,"cycles":2}]}"#, "segments[0].beta_max"),
        (r#"{"segments":[{"beta_min":-1,"beta_max":163,"cycles":2}]}"#, "segments[0].beta_min"),
        (r#"{"segments":[{"beta_min":163,"beta_max":157,"cycles":2}]}"#, "segments[0].beta_min"),
        (r#"{"segments":[{"beta_min":157,"beta_max":163,"cycles":0}]}"#, "segments[0].cycles"),
        (r#"{"segments":[{"beta_min":150,"beta_max":160,"cycles":1},{"beta_min":157,"beta_max":163,"cycles":100001}]}"#, "segments[1].cycles"),
        (r#"{"segments":[{"beta_min":157,"beta_max":163,"cycles":-3}]}"#, "segments[0].cycles"),
        (r#"{"segments":[{"beta_min":157,"beta_max":163}]}"#, "cycles"),
        (r#"{"segments":[{"beta_min":157,"beta_max":163,"cycles":2,"speed":1}]}"#, "speed"),
        (r#"{"segments":[]}"#, "segments"),
    ];
    for (schedule, field) in cases {
        let line = rejected(&["simulate"], &[("--design", DESIGN), ("--schedule", schedule)]);
        assert!(line.contains(field), "{schedule}: {line}");
    }
}

#[test]
fn bad_options_are_rejected_naming_the_field() {
    let cases = [
        (r#"{"step_deg":0}"#, "step_deg"),
        (r#"{"friction":{"kind":"constant","mu":-1}}"#, "friction.mu"),
        (r#"{"friction":{"kind":"table","points":[[0,0.3],[0,0.4]]}}"#, "friction.points"),
        (r#"{"anchor_rule":"sideways"}"#, "anchor_rule"),
        (r#"{"analysis":{"beta_min_deg":190}}"#, "analysis.beta_min_deg"),
        (r#"{"pouch_mass":1}"#, "pouch_mass"),
    ];
    for (options, field) in cases {
        let line = rejected(&["analyze"], &[("--design", DESIGN), ("--options", options)]);
        assert!(line.contains(field), "{options}: {line}");
    }
}

#[test]
fn options_change_the_model_and_are_echoed() {
    let options = temp_json(r#"{"anchor_rule":"max_friction","pouch_mass_g":0.5}"#);
    let out = bin()
        .args(["simulate", "--design"])
        .arg(example("design-i.json"))
        .arg("--schedule")
        .arg(example("schedule-i.json"))
        .arg("--options")
        .arg(&options.0)
        .output()
        .unwrap();
    let doc = json(&out);
    assert_eq!(doc["options"]["anchor_rule"], "max_friction");
    assert_eq!(doc["options"]["pouch_mass_g"], 0.5);
    // Fields not given keep their defaults.
    let defaults = serde_json::to_value(origami_crawl::ModelOptions::default()).unwrap();
    assert_eq!(doc["options"]["friction"], defaults["friction"]);
    assert_eq!(doc["options"]["analysis"], defaults["analysis"]);
}

#[test]
fn missing_file_is_an_input_error() {
    let out = bin().args(["analyze", "--design", "/nonexistent/design.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}
