//! `optimise` end to end: bad jobs refused with one line naming the field, a job's result
//! document and files, the JUnit report and exit status, and the cache answering a repeat.

mod common;

use common::{Scratch, bin};
use std::path::Path;
use std::process::Output;

fn optimise(dir: &Scratch, job: &Path, extra: &[&str]) -> Output {
    bin().arg("optimise").arg("--job").arg(job).arg("--db").arg(dir.path("cache.db")).args(extra).output().unwrap()
}

#[test]
fn bad_jobs_exit_2_with_one_line_naming_the_field() {
    let dir = Scratch::new("bad");
    let cases = [
        (r#"{"target":{"points":[]},"tolerance_mm":5}"#, "target.points"),
        (r#"{"target":{"points":[[0,0]]},"tolerance_mm":5}"#, "target.points"),
        (r#"{"target":{"points":[[3,4],[3,4]]},"tolerance_mm":5}"#, "target.points"),
        (r#"{"target":{"points":[[0,0],[NaN,1]]},"tolerance_mm":5}"#, "NaN"),
        (r#"{"target":{"points":[[0,0],[1e999,1]]},"tolerance_mm":5}"#, "target.points[1][0]"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":0}"#, "tolerance_mm"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":-2}"#, "tolerance_mm"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"seconds":0}}"#, "budget.seconds"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"evaluations":0}}"#, "budget.evaluations"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"seconds":1e9}}"#, "budget.seconds"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"bounds":{"theta1":[120,60]}}"#, "bounds.theta1"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"bounds":{"theta2":[0,60]}}"#, "bounds.theta2[0]"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"beta_range":[130,190]}"#, "beta_range[1]"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"beta_range":[-5,170]}"#, "beta_range[0]"),
        (r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"speed":3}"#, "speed"),
        (r#"{"target":{"points":[[0,0],[100,0]],"closed":true},"tolerance_mm":5}"#, "target.closed"),
        (r#"{"target":{"points":[[0,0],[100,0]]}}"#, "tolerance_mm"),
        ("", "empty document"),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let job = dir.file(&format!("job{i}.json"), text);
        let out = optimise(&dir, &job, &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{text}: {stderr}");
        assert!(stderr.starts_with("error: ") && stderr.contains(field), "{text}: {field} in {stderr}");
        assert!(out.stdout.is_empty());
    }
    // A bad second job stops everything before any work.
    let good = dir.file("good.json", r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5}"#);
    let out = bin()
        .arg("optimise")
        .arg("--job")
        .arg(&good)
        .arg("--job")
        .arg(dir.path("job0.json"))
        .arg("--db")
        .arg(dir.path("cache.db"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
}

#[test]
fn a_job_writes_its_document_files_and_report_and_a_repeat_is_cached() {
    let dir = Scratch::new("run");
    // The nominal search, so that this tests the files and the cache, not robustness.
    let job = dir.file("bend.json", r#"{"target":{"points":[[0,0],[120,0],[200,40]]},"tolerance_mm":4,"uncertainty":null,"budget":{"evaluations":20000,"seconds":120}}"#);
    let out = optimise(
        &dir,
        &job,
        &["--out", dir.path("out").to_str().unwrap(), "--junit", dir.path("junit.xml").to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["met"], true);
    assert_eq!(doc["cached"], false);
    assert!(doc["error"]["hausdorff_mm"].as_f64().unwrap() <= 4.0);
    let files = dir.path("out").join("bend");
    for f in ["result.json", "path.svg", "pattern.svg", "design.fold"] {
        assert!(files.join(f).is_file(), "{f}");
    }
    let fold: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(files.join("design.fold")).unwrap()).unwrap();
    assert_eq!(fold["file_spec"], 1.2);
    assert_eq!(fold["faces_vertices"].as_array().unwrap().len(), 4);
    let junit = std::fs::read_to_string(dir.path("junit.xml")).unwrap();
    // The job, its one scenario (nominal), the fine step and the sheet.
    assert!(
        junit.contains(r#"tests="4" failures="0""#)
            && junit.contains(r#"name="bend""#)
            && junit.contains(r#"name="bend / nominal""#),
        "{junit}"
    );
    // The same job again: from the cache, at once, the same answer.
    let again = optimise(&dir, &job, &[]);
    assert_eq!(again.status.code(), Some(0));
    let cached: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(cached["cached"], true);
    assert_eq!(cached["schedule"], doc["schedule"]);
    assert_eq!(cached["design"], doc["design"]);
}

#[test]
fn a_job_not_met_exits_1_and_fails_its_test_case() {
    let dir = Scratch::new("missed");
    // A hundredth of a millimetre over 100 mm, in 300 evaluations: not met.
    let job = dir.file(
        "tight.json",
        r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":0.01,"budget":{"evaluations":300}}"#,
    );
    let out = optimise(&dir, &job, &["--junit", dir.path("junit.xml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["met"], false);
    assert_eq!(doc["ending"], "evaluations");
    let junit = std::fs::read_to_string(dir.path("junit.xml")).unwrap();
    // The job and the nine scenarios as test cases; the job itself fails.
    assert!(
        junit.contains(r#"tests="12""#)
            && junit.contains(r#"<testcase classname="optimise" name="tight" time"#)
            && junit.contains("<failure"),
        "{junit}"
    );
    assert!(doc["verdict"].as_str().unwrap().starts_with("Not met"), "{}", doc["verdict"]);
    // What it would take, on stderr and in the failure message.
    let robust_at = doc["capability"]["robust_at_tolerance_mm"].as_f64().unwrap();
    let said = format!("A tolerance of {robust_at} mm is met robustly");
    assert!(junit.contains(&said) && String::from_utf8_lossy(&out.stderr).contains(&said), "{junit}");
    assert!(doc["capability"]["holds_within"].is_null(), "it misses at nominal: {}", doc["capability"]);
    // The document says the figures in the words the CLI prints (the page shows them as given).
    let summary = doc["capability"]["summary"].as_str().unwrap();
    assert!(summary.contains("holds in no box") && String::from_utf8_lossy(&out.stderr).contains(summary), "{summary}");
}

#[test]
fn a_search_with_no_answer_at_all_exits_3() {
    let dir = Scratch::new("noanswer");
    // One evaluation: the search ends before any schedule is checked.
    let job =
        dir.file("none.json", r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"evaluations":1}}"#);
    let out = optimise(&dir, &job, &[]);
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("before any schedule was checked"));
}
