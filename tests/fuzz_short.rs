//! A short run of the parsers' fuzzer (examples/fuzz/harness.rs) in the test suite: 10⁴
//! mutated inputs each for the TOML loader and the glTF importer, fixed seeds, no panic.
//! The long runs (10⁶ each) are `cargo run --release --example fuzz_scene` / `fuzz_gltf`.

#[path = "../examples/fuzz/harness.rs"]
mod harness;

use harness::{run, Target};

fn check(target: Target, name: &str) {
    let report = run(target, 10_000, 7, 0);
    eprintln!("{name}: {report:?}");
    assert!(report.panics.is_empty(), "{name}: inputs that panic: {:?}", report.panics);
    // A fuzzer that rejects everything tests only the first few bytes.
    assert!(
        report.accepted > 100,
        "{name}: only {} of {} inputs parsed; the mutations are too coarse",
        report.accepted,
        report.executions
    );
}

/// One test for both: the harness swaps the process's panic hook while it runs.
#[test]
fn parsers_survive_ten_thousand_mutated_inputs_each() {
    check(Target::Scene, "scene");
    check(Target::Gltf, "gltf");
}
