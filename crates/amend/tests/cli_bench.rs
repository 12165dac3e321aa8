//! `amend bench ...` refuses a bad `--budget` before timing anything, with nothing on stdout.
//! (The benchmarks themselves are run by hand on a release build; their figures are in
//! docs/PERFORMANCE.md.)

use assert_cmd::Command;

#[test]
fn every_timing_benchmark_refuses_a_bad_budget() {
    for bench in ["extrapolate", "kinematics", "plan"] {
        for bad in ["0", "-1", "nan", "inf"] {
            let out = Command::cargo_bin("amend")
                .unwrap()
                .args(["bench", bench, &format!("--budget={bad}")])
                .output()
                .unwrap();
            let stderr = String::from_utf8(out.stderr).unwrap();
            assert!(!out.status.success(), "{bench} --budget={bad} ran");
            assert!(out.stdout.is_empty(), "{bench} --budget={bad} printed");
            assert!(
                stderr.contains("expected a positive number of seconds"),
                "{bench} --budget={bad}: {stderr}"
            );
        }
    }
}
