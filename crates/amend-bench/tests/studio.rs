//! `amend-bench studio`: a short load run on the built binary reports every field, no error
//! and nothing lost. (Its timings are a benchmark's, in docs/PERFORMANCE.md, not asserted here.)

use std::process::Command;

use serde_json::Value;

fn bench_studio(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_amend-bench"))
        .arg("studio")
        .args(args)
        .output()
        .expect("amend runs")
}

#[test]
fn three_sessions_for_three_seconds_lose_nothing() {
    let out = bench_studio(&["--sessions", "3", "--seconds", "3", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "amend-bench studio failed: {stderr}");
    let report: Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");

    assert_eq!(report["benchmark"], "studio");
    assert_eq!(report["sessions"], 3);
    assert_eq!(report["seconds"], 3.0);
    for field in ["cpu", "cores", "os", "release_build"] {
        assert!(
            !report["machine"][field].is_null(),
            "machine.{field} missing"
        );
    }
    assert_eq!(report["errors"], 0, "errors: {}", report["error_messages"]);
    assert_eq!(report["error_messages"].as_array().map(Vec::len), Some(0));
    assert_eq!(report["lost"], 0, "lost: {}", report["lost_by_kind"]);

    let latency_fields = ["count", "p50_ms", "p99_ms", "max_ms"];
    let requests = &report["requests"];
    for kind in [
        "list", "create", "drag", "correct", "answer", "reload", "timings",
    ] {
        for field in latency_fields {
            assert!(
                requests[kind].get(field).is_some(),
                "requests.{kind}.{field} missing"
            );
        }
    }
    for split in ["drag_during_other_correct", "drag_otherwise"] {
        for field in latency_fields {
            assert!(
                report[split].get(field).is_some(),
                "{split}.{field} missing"
            );
        }
    }
    for field in latency_fields {
        assert!(report["server_ms"]["drag"].get(field).is_some());
        assert!(report["server_ms"]["plan"].get(field).is_some());
    }
    let count = |v: &Value| v.as_u64().expect("a count");

    // Every participant made a session, dragged, and committed at least one correction
    // (a gesture lasts 1 to 3 s); the drags split into the two groups exactly.
    assert_eq!(count(&requests["create"]["count"]), 3);
    let drags = count(&requests["drag"]["count"]);
    assert!(drags > 0, "no drag answered");
    assert!(
        count(&requests["correct"]["count"]) >= 1,
        "no correction answered"
    );
    assert_eq!(
        count(&report["drag_during_other_correct"]["count"])
            + count(&report["drag_otherwise"]["count"]),
        drags
    );
    assert!(requests["drag"]["p50_ms"].as_f64().is_some());

    // What was acknowledged is what the answers counted, and all of it was found.
    let acknowledged = &report["acknowledged"];
    assert_eq!(count(&acknowledged["sessions"]), 3);
    assert_eq!(count(&acknowledged["previews"]), drags);
    assert_eq!(
        count(&acknowledged["corrections"]),
        count(&requests["correct"]["count"])
    );
    assert_eq!(
        count(&acknowledged["answers"]),
        count(&requests["answer"]["count"])
    );
    assert_eq!(
        count(&acknowledged["timings"]),
        count(&requests["timings"]["count"])
    );
    for kind in ["sessions", "previews", "corrections", "answers", "timings"] {
        assert_eq!(report["lost_by_kind"][kind], 0, "{kind} lost");
    }
    assert!(report["goal"]["met"].is_boolean());
}

#[test]
fn bad_arguments_are_refused_before_any_load() {
    for (args, expected) in [
        (
            &["--seconds", "0"][..],
            "expected a positive number of seconds",
        ),
        (
            &["--seconds", "nan"][..],
            "expected a positive number of seconds",
        ),
        (
            &["--seconds", "-2"][..],
            "expected a positive number of seconds",
        ),
        (&["--sessions", "0"][..], "--sessions"),
    ] {
        let out = bench_studio(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran");
        assert!(out.stdout.is_empty(), "{args:?} printed");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
