//! Fuzzes the native TOML scene loader: `cargo run --release --example fuzz_scene -- [EXECUTIONS] [SEED]`
//! (default 10⁶ executions, seed 1). See examples/fuzz/harness.rs.

#[path = "fuzz/harness.rs"]
mod harness;

fn main() {
    harness::main_for(harness::Target::Scene, "fuzz_scene");
}
