//! The GPU-resident scene, below both passes: the device and its cached kernels
//! ([`Renderer`]), the scene flattened into GPU arrays (`arrays`), their storage buffers and
//! binding numbers (`buffers`), the kernels' specialization (`features`), and the prepared
//! scene that pass 1, pass 2 and the path tracer all read (`prepared`). Nothing here imports
//! a pass; every pass imports this.

pub mod arrays;
pub mod buffers;
pub mod clusters;
pub mod features;
pub mod prepared;
mod renderer;

pub use renderer::{KernelCache, Renderer};
