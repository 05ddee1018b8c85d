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
