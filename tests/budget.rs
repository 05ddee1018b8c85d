//! `--time-budget` (src/render/budget.rs): the spp it chooses fit the budget by its own
//! measures (and one more would not), and the pilot's prediction of the noise at
//! CHECK_SPP agrees with the noise two frames at CHECK_SPP show to within PREDICTION_FACTOR
//! (the pilot and the frames are the same bits every run; the chosen spp, which depends on
//! how fast this machine is today, is not in that check). One pair of frames measures the
//! noise only so well: over pairs at 1, 2, 4, 8 and 32 spp of this box, relMSE × spp read
//! 0.0107, 0.0096, 0.0095, 0.031 and 0.0095 (a few bright pixels at the light's edge), and
//! the pilot here (frames of 3 and 1 spp) predicts 0.57 of what the check's pair shows. No
//! timing is judged here (`radioray render --time-budget` prints how close it came). The
//! `patch` term: `adaptive`'s noise is heavy-tailed (rare bright paths), which a pilot of four
//! samples underestimates (measured: 0.48 of the noise at 28 spp), so its prediction is a
//! guide, not checked.

mod common;

use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::budget::{self, noise_relmse, plan};
use radioray::render::frame::{CachePolicy, FrameOptions};
use radioray::render::session::Session;
use radioray::scene;

const CHECK_SPP: u32 = 32;
/// How far the prediction may be from the measured noise, either way.
const PREDICTION_FACTOR: f64 = 3.0;

#[test]
fn the_pilot_predicts_the_noise_of_the_spp_it_chooses() {
    let Some(mut renderer) = common::renderer() else { return };
    let mut scene = scene::cornell_box();
    (scene.camera.width, scene.camera.height) = (48, 48);
    let indirect = IndirectMode::Patch;
    let options = FrameOptions {
        radiosity: RadiositySettings { indirect, ..Default::default() },
        progress: false,
        ..Default::default()
    };
    let mut session = Session::new(&mut *renderer, &scene).expect("session");
    let chosen = plan(&mut session, &scene, &options, 1500.0).expect("plan");
    eprintln!("{indirect:?}: {}", chosen.describe());
    assert!(chosen.spp >= 1 && chosen.per_spp_ms > 0.0, "{chosen:?}");
    if chosen.spp > 1 {
        assert!(chosen.expected_ms() <= chosen.budget_ms + 1e-9, "the chosen spp overrun the budget: {chosen:?}");
    }
    assert!(chosen.expected_at(chosen.spp + 1) > chosen.budget_ms, "one more spp would still have fit: {chosen:?}");
    // Two progressive frames at CHECK_SPP (new pass-2 samples, the one pass 1): the noise
    // more samples remove, which either frame holds.
    let frame = |session: &mut Session<_>, pass: u32| {
        budget::pilot_frame(session, &scene.camera, &scene.settings, &options, CHECK_SPP, pass).expect("frame").0
    };
    let (a, b) = (frame(&mut session, 2), frame(&mut session, 3));
    let measured = noise_relmse(&a, &b);
    let predicted = chosen.predicted_at(CHECK_SPP);
    let ratio = predicted / measured;
    eprintln!("{indirect:?}: at {CHECK_SPP} spp predicted noise relMSE {predicted:.3e}, measured {measured:.3e} (ratio {ratio:.2})");
    assert!(
        (1.0 / PREDICTION_FACTOR..=PREDICTION_FACTOR).contains(&ratio),
        "{indirect:?}: at {CHECK_SPP} spp the pilot predicted {predicted:.3e}, the frames show {measured:.3e}"
    );
    drop(session);
    common::assert_no_validation_messages();
}

#[test]
fn noise_of_identical_frames_is_zero_and_of_known_frames_as_computed() {
    let a = vec![[1.0f32, 0.0, 0.5]; 4];
    assert_eq!(noise_relmse(&a, &a), 0.0);
    // One channel differs by 0.2 around 1.0: σ² = 0.02 over 1.01, the others none.
    let b = vec![[1.2f32, 0.0, 0.5]; 4];
    let m: f64 = 1.1;
    let want = 0.5 * 0.2f64.powi(2) / (m * m + 0.01) / 3.0;
    assert!((noise_relmse(&a, &b) - want).abs() < 1e-7, "{} against {want}", noise_relmse(&a, &b));
    // Frames of 3 and 1 samples: (a − b)² is σ² (1/3 + 1) for the noise σ² of one sample.
    let one = budget::per_sample_noise(&a, 3, &b, 1);
    let want = 0.2f64.powi(2) / (1.0 + 1.0 / 3.0) / (m * m + 0.01) / 3.0;
    assert!((one - want).abs() < 1e-7, "{one} against {want}");
}

/// The untimed pass 1 that compiles the kernels first (few photons, one source) is neither
/// kept nor cached: the pass 1 the pilot leaves is the render's own, written to the cache
/// file, and a second plan loads it from there (running only the compile pass itself).
/// Planted: the compile pass written to the cache (the options' policy) fails the second.
#[test]
fn the_kernels_compile_pass_is_neither_kept_nor_cached() {
    let Some(mut renderer) = common::renderer() else { return };
    let mut scene = scene::cornell_box();
    (scene.camera.width, scene.camera.height) = (16, 16);
    let file = common::temp("budget-compile-pass.rrcache");
    let _ = std::fs::remove_file(&file);
    let options = FrameOptions { cache: CachePolicy::File(file.clone()), progress: false, ..Default::default() };
    let mut session = Session::new(&mut *renderer, &scene).expect("session");
    plan(&mut session, &scene, &options, 200.0).expect("plan");
    assert_eq!(session.pass1_runs(), 2, "the compile pass, then the render's pass 1");
    let photons = session.pass1().expect("a pass 1").report.photons;
    drop(session);
    let mut session = Session::new(&mut *renderer, &scene).expect("session");
    plan(&mut session, &scene, &options, 200.0).expect("plan");
    assert_eq!(session.pass1_runs(), 1, "only the compile pass runs: the render's pass 1 loads");
    assert!(
        session.stats().cache.starts_with("loaded"),
        "the cache held the render's pass 1: {}",
        session.stats().cache
    );
    assert_eq!(session.pass1().expect("a pass 1").report.photons, photons, "the pass 1 kept is the render's");
    drop(session);
    common::assert_no_validation_messages();
}
