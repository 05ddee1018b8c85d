//! The validation check of the GPU tests can fail: a deliberate validation error (a
//! pipeline barrier with no stages) made while a test holds the renderer fails that test
//! when it lets go, and a clean test after it is not blamed for it (the counter is the
//! renderer's own, compared with its value when the test took the renderer).

mod common;

use std::panic::AssertUnwindSafe;

use radioray::gpu::layout::GpuProbeQuery;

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
    for v in
        ["RADIORAY_SKIP_GPU_TESTS", "RADIORAY_SKIP_MITSUBA_TESTS", "RADIORAY_SKIP_RAYQUERY_TESTS", "RADIORAY_BLESS"]
    {
        // Under `timeout`, which ends the whole process group: were the refusal broken,
        // ci/test.sh would go on to run this suite again, this test in it.
        let out = std::process::Command::new("timeout")
            .args(["60", "bash"])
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

const SYNCHRONIZATION: &str = "VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT";
const GPU_ASSISTED: &str = "VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_EXT";

/// The validation messages `defect` makes on the shared renderer (taken as deliberate).
fn messages_of(defect: impl FnOnce(&mut radioray::resident::Renderer)) -> usize {
    let mut renderer = common::renderer().expect("renderer");
    assert!(renderer.ctx.validation, "the canaries run with RADIORAY_VALIDATION=1 (ci/test.sh sets it)");
    let before = renderer.ctx.validation_messages();
    defect(&mut renderer);
    let reported = renderer.ctx.validation_messages() - before;
    common::accept_deliberate_messages();
    reported
}

/// A probe of `queries` in `mode`, one shadow ray, seed 0.
fn probe_request(mode: u32, queries: &[GpuProbeQuery]) -> radioray::render::probe::ProbeRequest<'_> {
    radioray::render::probe::ProbeRequest {
        mode,
        source: 0,
        seed: 0,
        shadow_rays: 1,
        form_factor: radioray::scene::FormFactorEstimator::Area,
        adaptive_shadow_rays: false,
        queries,
    }
}

/// ci/test.sh runs this under synchronization validation: a write-after-write hazard in one
/// command buffer must be reported, or the layer feature the run relies on is not on.
#[test]
#[ignore = "run by ci/test.sh under VK_LAYER_ENABLES=...SYNCHRONIZATION_VALIDATION_EXT"]
fn canary_synchronization_validation_reports_a_hazard() {
    assert!(common::layer_feature(SYNCHRONIZATION), "run this with VK_LAYER_ENABLES={SYNCHRONIZATION}");
    if common::gpu_tests_skipped() {
        return;
    }
    let reported = messages_of(|r| radioray::gpu::buffer::write_after_write_hazard(&r.ctx).expect("submit"));
    assert!(reported > 0, "synchronization validation did not report a write-after-write hazard: it is not on");
}

/// ci/test.sh runs this under GPU-assisted validation: a shader reading and writing past the
/// end of its buffers must be reported, or the layer feature the run relies on is not on.
#[test]
#[ignore = "run by ci/test.sh under VK_LAYER_ENABLES=...GPU_ASSISTED_EXT"]
fn canary_gpu_assisted_validation_reports_an_out_of_bounds_access() {
    assert!(common::layer_feature(GPU_ASSISTED), "run this with VK_LAYER_ENABLES={GPU_ASSISTED}");
    if common::gpu_tests_skipped() {
        return;
    }
    let scene = radioray::scene::cornell_box();
    let arrays = radioray::resident::arrays::scene_arrays(&scene);
    let queries = vec![GpuProbeQuery::default(); 64];
    let request = probe_request(radioray::gpu::layout::probe_mode::ANY_HIT, &queries);
    let reported = messages_of(|r| {
        radioray::render::probe::run_probe_past_the_end(r, &arrays, &request, 64).expect("probe");
    });
    assert!(reported > 0, "GPU-assisted validation did not report reads and writes past a buffer's end: it is not on");
}

/// One tiny render through the CLI with this traversal, method and indirect mode (the
/// render fails on any validation message under RADIORAY_VALIDATION=1).
/// `accel` "addressed": the compute traversal's device-address kernels (`_da`, which a scene
/// past maxStorageBufferRange uses), forced on this small scene.
fn render_tiny(accel: &str, method: &str, indirect: &str) {
    if common::gpu_tests_skipped() {
        return;
    }
    let (accel, addresses) = if accel == "addressed" { ("bvh", "1") } else { (accel, "") };
    let out = common::temp(&format!("tiny-{accel}-{method}-{indirect}.exr"));
    let _ = std::fs::remove_file(&out);
    let args = [
        "render",
        "-q",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
        "--spp",
        "1",
        "--shadow-rays",
        "1",
        "--photons",
        "1024",
        "--no-cache",
        "--gather-rays",
        "2",
        "--accel",
        accel,
        "--method",
        method,
        "--indirect",
        indirect,
    ];
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(args)
        .env("RADIORAY_SCENE_ADDRESSES", addresses)
        .output()
        .expect("run radioray");
    assert!(run.status.success(), "{args:?}: {}", String::from_utf8_lossy(&run.stderr));
    assert!(out.exists(), "{args:?} wrote no image: {}", String::from_utf8_lossy(&run.stdout));
}

/// The rays bench's kernel with both traversals (it casts its rays with each the device has).
fn bench_tiny() {
    if common::gpu_tests_skipped() {
        return;
    }
    let bench = common::temp("bench");
    common::ok(&[
        "bench",
        "--part",
        "rays",
        "--rays",
        "256",
        "--scene",
        "builtin",
        "--no-mitsuba",
        "--quiet",
        "--out",
        bench.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(bench.join("rays.csv")).expect("rays.csv");
    assert!(csv.lines().count() >= 5, "the rays bench cast closest-hit and any-hit rays with both traversals: {csv}");
}

// Every kernel once, tiny, one test per traversal and pass-2 variant so the test threads
// run them side by side: pass 1's vertex radiosity and photons, the reduction, the vertex
// gather (`vertex`), pass 2 with each indirect mode, the path tracer, the rays bench, each
// with both traversals, pass 1, pass 2 and the path tracer reading the scene through device
// addresses (the ray-query kernels do too), and the probe (below; its ray-query variant in tests/rayquery.rs).
// ci/test.sh runs them again under synchronization validation and under GPU-assisted
// validation (all but `face` and `gather`, pass-2 variants whose code the others hold:
// instrumented pipelines take 20-90 s each to compile on lavapipe), so every kernel runs
// under both (the viewer's present kernel in tests/view.rs).
macro_rules! every_kernel {
    ($($name:ident: $accel:literal, $method:literal, $indirect:literal;)*) => {$(
        #[test]
        fn $name() {
            render_tiny($accel, $method, $indirect);
        }
    )*};
}

every_kernel! {
    kernels_bvh_patch: "bvh", "radioray", "patch";
    kernels_bvh_face: "bvh", "radioray", "face";
    kernels_bvh_vertex: "bvh", "radioray", "vertex";
    kernels_bvh_gather: "bvh", "radioray", "gather";
    kernels_bvh_adaptive: "bvh", "radioray", "adaptive";
    kernels_bvh_path: "bvh", "path", "patch";
    kernels_rayquery_patch: "rayquery", "radioray", "patch";
    kernels_rayquery_face: "rayquery", "radioray", "face";
    kernels_rayquery_vertex: "rayquery", "radioray", "vertex";
    kernels_rayquery_gather: "rayquery", "radioray", "gather";
    kernels_rayquery_adaptive: "rayquery", "radioray", "adaptive";
    kernels_rayquery_path: "rayquery", "path", "patch";
    kernels_addressed_patch: "addressed", "radioray", "patch";
    kernels_addressed_path: "addressed", "path", "patch";
}

#[test]
fn kernels_bench_rays() {
    bench_tiny();
}

/// The probe kernel (the sampling tests' window on the shaders), in this process.
#[test]
fn kernels_bvh_probe() {
    let Some(mut renderer) = common::renderer() else { return };
    let arrays = radioray::resident::arrays::scene_arrays(&radioray::scene::cornell_box());
    let query = GpuProbeQuery { a: [0.0, 0.3, 0.0, 1e30], b: [0.0, 1.0, 0.0, 0.0] };
    let queries = vec![query; 64];
    let request = probe_request(radioray::gpu::layout::probe_mode::CLOSEST_HIT, &queries);
    let hits = radioray::render::probe::run_probe(&mut renderer, &arrays, &request).expect("probe");
    assert!(hits.iter().all(|h| h[0] > 0.0), "a ray up from inside the box hits the ceiling: {:?}", hits[0]);
    common::assert_no_validation_messages();
}
