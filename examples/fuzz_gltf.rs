//! Fuzzes the glTF importer (.gltf and .glb): `cargo run --release --example fuzz_gltf -- [EXECUTIONS] [SEED]`
//! (default 10⁶ executions, seed 1). See examples/fuzz/harness.rs.

#[path = "fuzz/harness.rs"]
mod harness;

fn main() {
    harness::main_for(harness::Target::Gltf, "fuzz_gltf");
}
