//! The validation check of the GPU tests can fail: a deliberate validation error (a
//! pipeline barrier with no stages) made while a test holds the renderer fails that test
//! when it lets go, and a clean test after it is not blamed for it (the counter is the
//! renderer's own, compared with its value when the test took the renderer).

mod common;

use std::panic::AssertUnwindSafe;

#[test]
fn a_validation_error_fails_the_test_that_made_it_and_no_other() {
    let Some(renderer) = common::renderer() else { return };
    if !renderer.ctx.validation {
        assert!(!common::in_ci(), "CI runs the GPU tests with RADIORAY_VALIDATION=1");
        eprintln!("validation is off (RADIORAY_VALIDATION=1 turns it on): the guard has nothing to count");
        return;
    }
    let before = renderer.ctx.validation_messages();
    let held = AssertUnwindSafe(renderer);
    let caught = std::panic::catch_unwind(move || {
        let held = held;
        // srcStageMask and dstStageMask 0: invalid without synchronization2, harmless to run.
        held.ctx
            .submit("deliberately invalid barrier", |device, cmd| unsafe {
                device.cmd_pipeline_barrier(
                    cmd,
                    Default::default(),
                    Default::default(),
                    Default::default(),
                    &[],
                    &[],
                    &[],
                )
            })
            .expect("submit");
        drop(held);
    });
    let message =
        caught.expect_err("the guard let a validation error pass").downcast::<String>().map(|s| *s).unwrap_or_default();
    assert!(message.contains("validation layers reported 2 messages"), "{message}");

    // The next holder starts from the renderer's count now: nothing is blamed on it.
    let renderer = common::renderer().expect("renderer");
    assert_eq!(renderer.ctx.validation_messages(), before + 2);
    common::assert_no_validation_messages();
}

/// This test binary run again on one of its ignored probe tests, with `env`.
fn run_probe(test: &str, env: &[(&str, &str)]) -> (bool, String) {
    let out = std::process::Command::new(std::env::current_exe().expect("test binary"))
        .args(["--ignored", "--exact", test, "--nocapture", "--test-threads=1"])
        .env_remove("CI")
        .envs(env.iter().copied())
        .output()
        .expect("run the test binary");
    (out.status.success(), format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
}

/// Asks the skip guard about the switch named by RADIORAY_PROBE_SKIP (run by the test below).
#[test]
#[ignore = "a probe run in a child process by skip_switches_are_refused_under_ci_and_counted_elsewhere"]
fn probe_skip_guard() {
    let variable = std::env::var("RADIORAY_PROBE_SKIP").expect("RADIORAY_PROBE_SKIP");
    let what = common::Skip::ALL.into_iter().find(|s| s.variable() == variable).expect("a skip switch");
    assert!(common::skipped(what), "{variable}=1 must skip");
}

#[test]
fn skip_switches_are_refused_under_ci_and_counted_elsewhere() {
    let log = common::temp("skip-log.txt");
    for what in common::Skip::ALL {
        let v = what.variable();
        let _ = std::fs::remove_file(&log);
        let env = [("RADIORAY_PROBE_SKIP", v), (v, "1"), ("RADIORAY_SKIP_LOG", log.to_str().unwrap())];
        let (passed, output) = run_probe("probe_skip_guard", &[&env[..], &[("CI", "true")]].concat());
        assert!(!passed && output.contains(&format!("{v}=1 under CI=true")), "{v} under CI must fail: {output}");
        assert!(!log.exists(), "{v}: a refused skip was logged as a skip");
        let (passed, output) = run_probe("probe_skip_guard", &env);
        assert!(passed && output.contains(&format!("{v}=1: SKIPPED")), "{v} without CI skips, saying so: {output}");
        let logged = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(logged.starts_with(&format!("{v} validation_guard ")), "{v}: the skip is logged: {logged:?}");
    }
}

#[test]
fn ci_test_sh_refuses_skip_switches_before_installing_or_building() {
    for v in ["RADIORAY_SKIP_GPU_TESTS", "RADIORAY_SKIP_MITSUBA_TESTS", "RADIORAY_SKIP_RAYQUERY_TESTS", "RADIORAY_BLESS"]
    {
        let out = std::process::Command::new("bash")
            .arg(common::repo_path("ci/test.sh"))
            .env("CI", "true")
            .env(v, "1")
            .output()
            .expect("run ci/test.sh");
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert_eq!(out.status.code(), Some(1), "ci/test.sh with {v}=1 under CI: {stdout}{stderr}");
        assert!(stderr.contains(&format!("{v}=1 under CI=true")), "{v}: {stderr}");
        assert!(stdout.is_empty(), "{v}: ci/test.sh went on before refusing: {stdout}");
    }
}

/// Checks for validation messages in a process that never made the test renderer.
#[test]
#[ignore = "a probe run in a child process by a_validation_check_without_a_renderer_fails"]
fn probe_check_without_renderer() {
    common::assert_no_validation_messages();
}

#[test]
fn a_validation_check_without_a_renderer_fails() {
    let (passed, output) = run_probe("probe_check_without_renderer", &[]);
    assert!(!passed && output.contains("has no test renderer"), "the check passed with nothing counted: {output}");
}
