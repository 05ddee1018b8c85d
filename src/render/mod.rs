//! Rendering: the session (a scene resident on the device, pass 1 kept across frames), the
//! frame, which runs the passes of the method in order, and the passes that make pixels
//! (pass 2's Whitted tracing, the reference path tracer) and the probe kernel.

pub mod budget;
pub mod frame;
pub mod pass2_whitted;
pub mod path_reference;
pub mod probe;
pub mod session;
pub mod tiles;

pub use frame::{RenderOutput, RenderStats};
pub use session::Session;
