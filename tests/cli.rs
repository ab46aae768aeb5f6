//! The command line end to end: documents on stdout, bad input as exit status 2 with one line
//! on stderr naming the field and the rule.

mod common;

use common::{TempFile, bin};
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output};

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(name)
}

fn temp_json(text: &str) -> TempFile {
    TempFile::with(text)
}

fn json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// Every number in the document is finite (serde_json writes NaN as null: none may appear).
fn assert_no_nulls_in_numbers(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Object(m) => {
            m.iter().for_each(|(k, x)| assert_no_nulls_in_numbers(x, &format!("{path}.{k}")))
        }
        serde_json::Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, x)| assert_no_nulls_in_numbers(x, &format!("{path}[{i}]")))
        }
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
            assert!(
                ["V", "E_A", "E_B", "E_C", "E_D", "K_BL", "K_BR", "K_TR", "K_TL"].contains(&name.as_str().unwrap())
            );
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

/// Issue 33: a FOLD file of a design, or of a result document's design, at a β of the user's.
#[test]
fn fold_writes_the_pattern_folded_at_the_beta_asked() {
    let doc =
        json(&bin().args(["fold", "--beta", "150", "--design"]).arg(example("design-iii.json")).output().unwrap());
    assert_eq!((doc["file_spec"].as_f64(), doc["origami_crawl:beta_deg"].as_f64()), (Some(1.2), Some(150.0)));
    assert_eq!(doc["file_title"], "origami crawler: the paper's Design III");
    assert_eq!(doc["frame_title"], "folded at β = 150°");
    let angles: Vec<(String, Option<f64>)> = doc["edges_assignment"]
        .as_array()
        .unwrap()
        .iter()
        .zip(doc["edges_foldAngle"].as_array().unwrap())
        .map(|(a, x)| (a.as_str().unwrap().to_string(), x.as_f64()))
        .collect();
    assert!(angles.iter().all(|(a, x)| (a == "B") == x.is_none()), "{angles:?}");
    // Folded less at 150° than at 120°: the valley's angle is 180° − β by the closed form.
    let valley = angles.iter().find(|(a, _)| a == "V").unwrap().1.unwrap();
    assert!((valley - 30.0).abs() < 1e-9, "{valley}");
    // A result document's design, written to a file.
    let result = temp_json(&format!(
        r#"{{"design":{},"schedule":{{"segments":[]}}}}"#,
        std::fs::read_to_string(example("design-i.json")).unwrap().trim()
    ));
    let dir = common::Scratch::new("fold");
    let file = dir.path("d.fold");
    let out =
        bin().args(["fold", "--beta", "120", "--design"]).arg(&result.0).arg("--out").arg(&file).output().unwrap();
    assert!(out.status.success() && out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(written["file_title"], "origami crawler: the paper's Design I");
    for beta in ["0", "181", "-5", "x", "NaN"] {
        let line = rejected(&["fold", "--beta", beta], &[("--design", DESIGN)]);
        assert!(line.starts_with("error: --beta: must be a number of degrees in (0, 180]"), "{beta}: {line}");
    }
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
        (
            r#"{"segments":[{"beta_min":150,"beta_max":160,"cycles":1},{"beta_min":157,"beta_max":163,"cycles":100001}]}"#,
            "segments[1].cycles",
        ),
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

// ---- Issue 7 §5: the command line as a new user finds it ----

/// Exit status 2 and one short line on stderr in the one form; returns the line.
fn one_error_line(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.len() < 300, "{} bytes: {}", stderr.len(), &stderr[..300.min(stderr.len())]);
    for word in ["panicked", "(code:", "os error", "Usage:", "For more information"] {
        assert!(!stderr.contains(word), "{word} in {stderr}");
    }
    assert_no_repeated_segment(stderr.trim_end());
    stderr.trim_end().to_string()
}

/// `design.theta2: theta2: …` or `--fit: --fit: …`: no part of the line repeats the one before.
fn assert_no_repeated_segment(line: &str) {
    let parts: Vec<&str> = line.trim_start_matches("error: ").split(": ").collect();
    for (i, pair) in parts.windows(2).enumerate() {
        let last = pair[0].rsplit(['.', '[']).next().unwrap_or_default().trim_end_matches(']');
        let next_is_path = !pair[1].contains(char::is_whitespace);
        let next_first = pair[1].split(['.', '[']).next().unwrap_or_default();
        assert!(!(next_is_path && next_first == last), "part {i} repeats {last:?}: {line}");
        assert!(!parts[..=i].contains(&pair[1]), "{:?} twice: {line}", pair[1]);
    }
}

fn output_with_stdin(args: &[&std::ffi::OsStr], stdin: &str) -> Output {
    use std::process::Stdio;
    let mut child =
        bin().args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    // The program may stop reading early (bad input): a closed pipe here is fine.
    let _ = child.stdin.take().unwrap().write_all(stdin.as_bytes());
    child.wait_with_output().unwrap()
}

const NO_FIGURES: &str = r#"{"observations":[{"name":"x","design":{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36},"schedule":{"segments":[{"beta_min":157,"beta_max":163,"cycles":2}]}}]}"#;
const BAD_OBSERVED_DESIGN: &str = r#"{"observations":[{"name":"x","design":{"b":90,"h":135,"theta1":140,"theta2":180,"theta3":60,"theta_v":60,"x_v":27,"y_v":36},"schedule":{"segments":[{"beta_min":157,"beta_max":163,"cycles":2}]},"step_mm":{"value":10,"sigma":1}}]}"#;

#[test]
fn every_bad_invocation_is_one_line_in_one_form() {
    let text = temp_json("this is not a database\n");
    let empty = temp_json("");
    let design = temp_json(DESIGN);
    let schedule = temp_json(SCHEDULE);
    // A valid four-design grid, so that no case can start the paper's 2.2M-design sweep.
    let grid = temp_json(
        r#"{"b":[90],"h":[135],"theta1":[140],"theta2":[100,80],"theta3":[60],"theta_v":[60,90],"x_v":[27],"y_v":[36]}"#,
    );
    let calibration = example("calibration/paper.json");
    let f = |t: &TempFile| t.0.to_str().unwrap().to_string();
    let name = |t: &TempFile| t.0.file_name().unwrap().to_str().unwrap().to_string();
    let cal = calibration.to_str().unwrap().to_string();
    let missing_dir_db = "/nonexistent-origami-dir/sweep.db".to_string();
    let missing_db = std::env::temp_dir()
        .join(format!("origami-crawl-cli-missing-{}.db", std::process::id()))
        .to_str()
        .unwrap()
        .to_string();
    let new_db = std::env::temp_dir().join(format!("origami-crawl-cli-new-{}.db", std::process::id()));
    let new_db_s = new_db.to_str().unwrap().to_string();
    // (arguments, files to write for `@k`, the place and the field or words the line must name)
    let bad_file = |text: &str| temp_json(text);
    let files = [
        bad_file(r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36,"z":1}"#),
        bad_file(r#"{"segments":[{"beta_min":157,"beta_max":163,"cycles":0}]}"#),
        bad_file(r#"{"step_deg":0}"#),
        bad_file(r#"{"b":NaN,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#),
        bad_file(NO_FIGURES),
        bad_file(BAD_OBSERVED_DESIGN),
        bad_file(r#"{"b":[90],"h":[],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#),
        bad_file(r#"{"analysis":{"beta_min_deg":190}}"#),
        bad_file("[90,135,140,100,60,60,27,36]"),
    ];
    let at = |k: usize| f(&files[k]);
    let placed = |k: usize| name(&files[k]);
    let cases: Vec<(Vec<String>, String, &str)> = vec![
        (
            vec!["simulate".into(), "--design".into(), at(0), "--schedule".into(), f(&schedule)],
            placed(0),
            "z: is not a field here",
        ),
        (
            vec!["simulate".into(), "--design".into(), f(&design), "--schedule".into(), at(1)],
            placed(1),
            "segments[0].cycles",
        ),
        (
            vec![
                "simulate".into(),
                "--design".into(),
                f(&design),
                "--schedule".into(),
                f(&schedule),
                "--options".into(),
                at(2),
            ],
            placed(2),
            "step_deg",
        ),
        (
            vec![
                "simulate".into(),
                "--design".into(),
                f(&design),
                "--schedule".into(),
                f(&schedule),
                "--points".into(),
            ],
            "--steps".into(),
            "is required",
        ),
        (vec!["simulate".into(), "--design".into(), f(&design)], "--schedule".into(), "is required"),
        (
            vec!["simulate".into(), "--design".into(), "-".into(), "--schedule".into(), "-".into()],
            "--schedule".into(),
            "standard input",
        ),
        (vec!["analyze".into(), "--design".into(), f(&empty)], name(&empty), "empty document"),
        (vec!["analyze".into(), "--design".into(), at(3)], placed(3), "NaN"),
        (
            vec!["analyze".into(), "--design".into(), f(&design), "--options".into(), at(7)],
            placed(7),
            "analysis.beta_min_deg",
        ),
        // An array where an object belongs, refused as the service refuses it.
        (vec!["analyze".into(), "--design".into(), at(8)], placed(8), "must be a JSON object, not an array"),
        (vec!["analyze".into(), "--design".into(), f(&design), "--x".into()], "--x".into(), "is not an option"),
        (vec!["analyze".into(), "--design".into()], "--design".into(), "needs a value"),
        (
            vec!["analyze".into(), "--design".into(), f(&design), "--design".into(), f(&design)],
            "--design".into(),
            "more than once",
        ),
        (
            vec!["analyze".into(), "--design".into(), "/nonexistent/design.json".into()],
            "/nonexistent/design.json".into(),
            "cannot read",
        ),
        (vec!["bench".into(), "--designs".into(), "0".into()], "--designs".into(), "1..="),
        (vec!["bench".into(), "--designs".into(), "abc".into()], "--designs".into(), "invalid value"),
        (vec!["bench".into(), "--designs".into(), "-1".into()], "--designs".into(), "invalid value"),
        (vec!["bench".into(), "inverse".into(), "--repeat".into(), "0".into()], "--repeat".into(), "1..=100"),
        (vec!["bench".into(), "inverse".into(), "--repeat".into(), "-1".into()], "--repeat".into(), "invalid value"),
        (
            vec!["bench".into(), "inverse".into(), "--frontier".into(), "--repeat".into(), "2".into()],
            "--repeat".into(),
            "seed only",
        ),
        (vec!["calibrate".into(), "--data".into(), at(4)], placed(4), "observations[0]: gives no figure"),
        (vec!["calibrate".into(), "--data".into(), at(5)], placed(5), "observations[0].design.theta2"),
        (
            vec!["calibrate".into(), "--data".into(), cal.clone(), "--fit".into(), "friction,friction".into()],
            "--fit".into(),
            "twice",
        ),
        (
            vec!["calibrate".into(), "--data".into(), cal.clone(), "--fit".into(), "bogus".into()],
            "--fit".into(),
            "unknown parameter",
        ),
        (
            vec!["calibrate".into(), "--data".into(), cal.clone(), "--restarts".into(), "0".into()],
            "--restarts".into(),
            "1..=100",
        ),
        (
            vec![
                "sweep".into(),
                "--grid".into(),
                f(&grid),
                "--threads".into(),
                "0".into(),
                "--db".into(),
                missing_db.clone(),
            ],
            "--threads".into(),
            "1..=256",
        ),
        (
            vec![
                "sweep".into(),
                "--grid".into(),
                f(&grid),
                "--threads".into(),
                "100000".into(),
                "--db".into(),
                missing_db.clone(),
            ],
            "--threads".into(),
            "1..=256",
        ),
        (
            vec![
                "sweep".into(),
                "--grid".into(),
                f(&grid),
                "--threads".into(),
                "abc".into(),
                "--db".into(),
                missing_db.clone(),
            ],
            "--threads".into(),
            "1..=256",
        ),
        (
            vec![
                "sweep".into(),
                "--grid".into(),
                f(&grid),
                "--shard".into(),
                "0/2".into(),
                "--db".into(),
                missing_db.clone(),
            ],
            "--shard".into(),
            "I/N",
        ),
        (vec!["sweep".into(), "--grid".into(), at(6), "--db".into(), missing_db.clone()], placed(6), "h"),
        // The four-design grid past a cap of three: refused before anything runs.
        (
            vec![
                "sweep".into(),
                "--grid".into(),
                f(&grid),
                "--max-designs".into(),
                "3".into(),
                "--db".into(),
                missing_db.clone(),
            ],
            "--grid".into(),
            "--max-designs lifts the cap",
        ),
        (vec!["sweep".into(), "--grid".into(), at(6), "--db".into(), f(&text)], placed(6), "h"),
        (
            vec!["sweep".into(), "--grid".into(), "-".into(), "--options".into(), "-".into()],
            "--options".into(),
            "standard input",
        ),
        (
            vec!["sweep".into(), "--grid".into(), f(&grid), "--db".into(), f(&text)],
            name(&text),
            "not an SQLite database",
        ),
        (
            vec!["sweep".into(), "--grid".into(), f(&grid), "--db".into(), missing_dir_db.clone()],
            missing_dir_db.clone(),
            "cannot open",
        ),
        (vec!["merge".into(), f(&text), "--into".into(), new_db_s.clone()], name(&text), "not an SQLite database"),
        (vec!["merge".into(), "--into".into(), new_db_s.clone()], "DB".into(), "is required"),
        (vec!["query".into(), "--db".into(), f(&text)], name(&text), "not an SQLite database"),
        (vec!["query".into(), "--db".into(), f(&empty)], name(&empty), "not an origami-crawl database"),
        (vec!["query".into(), "--db".into(), missing_db.clone()], "--db".into(), "no database"),
        (
            vec!["query".into(), "--db".into(), f(&text), "--class".into(), "flying".into()],
            "--class".into(),
            "must be one of",
        ),
        (
            vec!["query".into(), "--db".into(), f(&text), "--limit".into(), "-1".into()],
            "--limit".into(),
            "whole number",
        ),
        (vec![], "command".into(), "is required"),
        (vec!["frobnicate".into()], "frobnicate".into(), "is not a command"),
    ];
    assert!(cases.len() >= 25);
    for (args, place, field) in &cases {
        let out = output_with_stdin(&args.iter().map(std::ffi::OsStr::new).collect::<Vec<_>>(), "");
        let line = one_error_line(&out);
        assert!(
            line.starts_with(&format!("error: {place}: ")) || line.contains(&format!("{place}: ")),
            "place {place} in {line} ({args:?})"
        );
        assert!(line.contains(field), "{field} in {line} ({args:?})");
    }
    // Bad input never left a database behind, nor changed the text file it refused.
    assert!(!new_db.exists() && !std::path::Path::new(&missing_db).exists());
    assert_eq!(std::fs::read_to_string(&text.0).unwrap(), "this is not a database\n");
    // Only a syntax error at a NaN gets the NaN hint.
    let empty_line = one_error_line(&bin().args(["analyze", "--design"]).arg(&empty.0).output().unwrap());
    assert!(!empty_line.contains("NaN"), "{empty_line}");
}

#[test]
fn long_inputs_are_never_repeated_in_messages() {
    let huge = "x".repeat(50 << 20);
    let digits = format!("1{}", "0".repeat(308));
    let long_name = "n".repeat(10_000);
    let long_value = "v".repeat(100_000);
    let cases: Vec<(&str, String)> = vec![
        ("--design", format!(r#"{{"b":"{huge}"}}"#)),
        ("--schedule", format!(r#"{{"segments":[{{"beta_min":157,"beta_max":163,"cycles":"{huge}"}}]}}"#)),
        ("--options", format!(r#"{{"anchor_rule":"{huge}"}}"#)),
        ("--design", DESIGN.replacen("\"b\":90", &format!("\"b\":{digits}"), 1)),
        ("--schedule", format!(r#"{{"segments":[{{"beta_min":157,"beta_max":163,"cycles":{digits}}}]}}"#)),
        ("--options", format!(r#"{{"step_deg":{digits}}}"#)),
        ("--design", DESIGN.replacen('{', &format!("{{\"{long_name}\":1,"), 1)),
        ("--options", format!(r#"{{"analysis":{{"{long_name}":1}}}}"#)),
    ];
    for (flag, text) in cases {
        let file = temp_json(&text);
        let others: Vec<_> = [("--design", DESIGN), ("--schedule", SCHEDULE)]
            .into_iter()
            .filter(|(f, _)| *f != flag)
            .map(|(f, t)| (f, temp_json(t)))
            .collect();
        let mut cmd = bin();
        cmd.arg("simulate");
        for (f, t) in &others {
            cmd.arg(f).arg(&t.0);
        }
        let out = cmd.arg(flag).arg(&file.0).output().unwrap();
        let line = one_error_line(&out);
        assert!(line.contains(file.0.file_name().unwrap().to_str().unwrap()), "{line}");
    }
    for args in [
        vec!["query".to_string(), "--class".into(), long_value.clone()],
        vec!["query".to_string(), "--mode".into(), long_value.clone()],
        vec!["query".to_string(), "--order".into(), long_value.clone()],
        vec!["query".to_string(), "--limit".into(), digits.clone()],
        vec!["calibrate".to_string(), "--data".into(), "x.json".into(), "--fit".into(), long_value.clone()],
        vec!["analyze".to_string(), format!("--{long_name}")],
        vec![long_value.clone()],
        vec!["bench".to_string(), "--designs".into(), digits.clone()],
        vec!["analyze".to_string(), "--design".into(), format!("/nonexistent/{long_name}")],
    ] {
        let out = bin().args(&args).env("ORIGAMI_CRAWL_DB", "/nonexistent/x.db").output().unwrap();
        one_error_line(&out);
    }
}

#[test]
fn help_describes_every_flag_and_names_files_example_and_exit_codes() {
    let commands = ["simulate", "analyze", "fold", "bench", "calibrate", "sweep", "merge", "query", "optimise"];
    let top = bin().arg("--help").output().unwrap();
    assert!(top.status.success());
    let top = String::from_utf8(top.stdout).unwrap();
    for c in commands {
        assert!(top.contains(c), "{c} in\n{top}");
    }
    for c in commands {
        let out = bin().args([c, "--help"]).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{c} --help");
        let help = String::from_utf8(out.stdout).unwrap();
        // One table for every command: a miss (1) apart from work that failed (3).
        for row in [
            "Exit status (the same for every command)",
            "0  done",
            "1  optimise, replan and track: answered, but not met",
            "2  bad input",
            "3  the work itself failed",
        ] {
            assert!(help.contains(row), "{c}: {row:?} in\n{help}");
        }
        assert!(help.contains(&format!("Example:\n  origami-crawl {c} ")), "{c}:\n{help}");
        let bare = flags_without_description(&help);
        assert!(bare.is_empty(), "{c} --help: {bare:?} have no description:\n{help}");
    }
    let help = |c: &str| String::from_utf8(bin().args([c, "--help"]).output().unwrap().stdout).unwrap();
    // The file formats, each with a one-line JSON example.
    for (c, formats) in [
        ("simulate", &["design   {\"b\":90", "schedule {\"segments\":[", "options  {"][..]),
        ("analyze", &["design   {\"b\":90", "options  {"][..]),
        ("calibrate", &["measurements {\"observations\":[", "options  {"][..]),
        ("sweep", &["grid     {\"b\":[90]", "options  {"][..]),
    ] {
        let h = help(c);
        for f in formats {
            assert!(h.contains(f), "{c}: {f} in\n{h}");
        }
        assert!(h.contains("A file given as - is read from\nstandard input"), "{c}:\n{h}");
    }
    let q = help("query");
    for words in [
        "--db, else $ORIGAMI_CRAWL_DB, else ./origami-crawl.db",
        "The latest sweep in it is read unless --sweep",
        "read-only",
    ] {
        assert!(q.contains(words), "{words} in\n{q}");
    }
}

/// Lines of the Options/Arguments sections that give a flag and nothing about it.
fn flags_without_description(help: &str) -> Vec<String> {
    let lines: Vec<&str> = help.lines().collect();
    let mut in_section = false;
    let mut missing = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        if line.ends_with(':') && !line.starts_with(' ') {
            in_section = matches!(*line, "Options:" | "Arguments:");
            continue;
        }
        let item = line.trim_start();
        if !in_section || !(item.starts_with('-') || item.starts_with('<')) {
            continue;
        }
        // "  --flag <VALUE>  What it does": the description follows two spaces, or (long help)
        // sits on the next, further indented line.
        let described = item.split_once("  ").is_some_and(|(_, d)| !d.trim().is_empty())
            || lines.get(i + 1).is_some_and(|next| {
                let n = next.trim_start();
                !n.is_empty() && !n.starts_with('-') && next.len() - n.len() > line.len() - item.len()
            });
        if !described {
            missing.push(item.to_string());
        }
    }
    missing
}

#[test]
fn analyze_echoes_its_design_options_and_model_version() {
    let options = temp_json(r#"{"pouch_mass_g":0.5}"#);
    let out = bin()
        .args(["analyze", "--design"])
        .arg(example("design-ii.json"))
        .arg("--options")
        .arg(&options.0)
        .output()
        .unwrap();
    let doc = json(&out);
    let design: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(example("design-ii.json")).unwrap()).unwrap();
    for (k, v) in design.as_object().unwrap() {
        assert_eq!(doc["design"][k].as_f64(), v.as_f64(), "design.{k}");
    }
    assert_eq!(doc["options"]["pouch_mass_g"], 0.5);
    assert_eq!(
        doc["options"]["friction"],
        serde_json::to_value(origami_crawl::ModelOptions::default()).unwrap()["friction"]
    );
    assert_eq!(doc["model_version"], origami_crawl::MODEL_VERSION);
    for key in ["valid", "class", "modes", "L_mm", "kappa_T_deg"] {
        assert!(doc.get(key).is_some(), "{key} in {doc}");
    }
    assert!(doc.get("kappa_T_rad").is_none());
}

#[test]
fn a_dash_reads_standard_input_for_one_file() {
    use std::ffi::OsStr;
    let design = example("design-ii.json");
    let out = output_with_stdin(
        &[OsStr::new("analyze"), OsStr::new("--design"), OsStr::new("-")],
        &std::fs::read_to_string(&design).unwrap(),
    );
    let from_stdin = json(&out);
    let from_file = json(&bin().args(["analyze", "--design"]).arg(&design).output().unwrap());
    assert_eq!(from_stdin, from_file);
    let schedule = temp_json(SCHEDULE);
    let args =
        [OsStr::new("simulate"), OsStr::new("--design"), design.as_os_str(), OsStr::new("--schedule"), OsStr::new("-")];
    let doc = json(&output_with_stdin(&args, SCHEDULE));
    assert_eq!(doc["summary"]["cycles"], 2);
    let args = [
        OsStr::new("simulate"),
        OsStr::new("--design"),
        design.as_os_str(),
        OsStr::new("--schedule"),
        schedule.0.as_os_str(),
        OsStr::new("--options"),
        OsStr::new("-"),
    ];
    assert_eq!(json(&output_with_stdin(&args, r#"{"pouch_mass_g":1}"#))["options"]["pouch_mass_g"], 1.0);
    // Bad input from standard input is named so.
    let line = one_error_line(&output_with_stdin(
        &[OsStr::new("analyze"), OsStr::new("--design"), OsStr::new("-")],
        r#"{"b":1}"#,
    ));
    assert!(line.starts_with("error: standard input: "), "{line}");
    // Two files cannot both be standard input.
    for args in [
        vec!["analyze", "--design", "-", "--options", "-"],
        vec!["simulate", "--design", "-", "--schedule", "-"],
        vec!["simulate", "--design", "x", "--schedule", "-", "--options", "-"],
        vec!["calibrate", "--data", "-", "--options", "-"],
        vec!["sweep", "--grid", "-", "--options", "-"],
    ] {
        let line = one_error_line(&output_with_stdin(&args.iter().map(OsStr::new).collect::<Vec<_>>(), DESIGN));
        assert!(line.contains("standard input is already read by"), "{line}");
    }
}

/// Spawns the command with stdout piped, reads `keep` bytes and closes the pipe; returns the
/// exit status and what stderr got.
fn read_then_close(cmd: &mut Command, keep: usize) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut head = vec![0u8; keep];
    stdout.read_exact(&mut head).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    (out.status, String::from_utf8_lossy(&out.stderr).to_string())
}

#[test]
fn closed_pipes_end_quietly() {
    // Megabytes of steps: the writes after the reader left fail with EPIPE.
    let (status, stderr) = read_then_close(
        bin()
            .args(["simulate", "--steps", "--points", "--design"])
            .arg(example("design-iii.json"))
            .arg("--schedule")
            .arg(example("schedule-iii.json")),
        100,
    );
    assert!(status.success() && stderr.is_empty(), "{status:?}: {stderr}");
    let (status, stderr) = read_then_close(bin().args(["analyze", "--design"]).arg(example("design-ii.json")), 10);
    assert!(status.success() && stderr.is_empty(), "{status:?}: {stderr}");
    let (status, stderr) = read_then_close(bin().args(["simulate", "--help"]), 10);
    assert!(status.success() && stderr.is_empty(), "{status:?}: {stderr}");

    // `analyze … 2>&1 | head -c 10`: stdout and stderr are one pipe, closed after 10 bytes.
    use std::io::Read;
    let (mut reader, writer) = std::io::pipe().unwrap();
    let mut cmd = bin();
    cmd.args(["simulate", "--steps", "--design"])
        .arg(example("design-iii.json"))
        .arg("--schedule")
        .arg(example("schedule-iii.json"));
    let mut child = cmd.stdout(writer.try_clone().unwrap()).stderr(writer).spawn().unwrap();
    drop(cmd); // the parent's copies of the pipe's write end
    let mut head = [0u8; 10];
    reader.read_exact(&mut head).unwrap();
    drop(reader);
    assert!(child.wait().unwrap().success());
    assert_eq!(&head, br#"{"design":"#);
}

#[test]
fn a_missing_database_is_named_by_where_its_path_came_from() {
    let line = one_error_line(
        &bin()
            .args(["query", "--db", "/nonexistent/a.db"])
            .env("ORIGAMI_CRAWL_DB", "/nonexistent/b.db")
            .output()
            .unwrap(),
    );
    assert_eq!(line, "error: --db: no database at /nonexistent/a.db");
    let line = one_error_line(&bin().arg("query").env("ORIGAMI_CRAWL_DB", "/nonexistent/b.db").output().unwrap());
    assert_eq!(line, "error: $ORIGAMI_CRAWL_DB: no database at /nonexistent/b.db");
    let empty_dir = std::env::temp_dir().join(format!("origami-crawl-cli-nodb-{}", std::process::id()));
    std::fs::create_dir_all(&empty_dir).unwrap();
    let out = bin().arg("query").env_remove("ORIGAMI_CRAWL_DB").current_dir(&empty_dir).output().unwrap();
    let line = one_error_line(&out);
    assert!(line.starts_with("error: origami-crawl.db: no database here"), "{line}");
    assert!(std::fs::read_dir(&empty_dir).unwrap().next().is_none(), "a query creates no file");
    std::fs::remove_dir(&empty_dir).unwrap();
}

#[test]
fn bench_inverse_repeats_each_job_under_the_next_seeds_and_sums_each_seed_up() {
    let job = example("jobs/short-line.json");
    let out = bin().args(["bench", "inverse", "--repeat", "2", "--job"]).arg(&job).output().unwrap();
    let report = json(&out);
    let runs = report.as_array().unwrap();
    assert_eq!(runs.iter().map(|r| r["search_seed"].as_u64().unwrap()).collect::<Vec<_>>(), vec![0, 1]);
    assert!(runs.iter().all(|r| r["job"] == "short-line" && r["cold"]["tolerance_mm"] == 3.0));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let met = runs.iter().filter(|r| r["cold"]["met"] == true).count();
    for line in ["seed 0: robust-met ", "seed 1: robust-met ", &format!("all seeds: robust-met {met} of 2")] {
        assert!(stderr.contains(line), "{line} in {stderr}");
    }
}

#[test]
fn the_held_out_jobs_are_valid_jobs() {
    let dir = example("held-out");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|x| x == "json") {
            let job: origami_crawl::inverse::Job =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            job.validate().unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
            n += 1;
        }
    }
    assert_eq!(n, 6);
}
