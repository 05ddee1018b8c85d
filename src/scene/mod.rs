//! Scene description: the validated model, the native TOML format and the built-in Cornell box.

pub mod model;

pub use model::*;
