//! Scene description: the validated model, the native TOML format and the built-in Cornell box.

pub mod cornell;
mod keys;
pub mod model;
pub mod recentre;
pub mod native;
pub mod validate;

pub use cornell::cornell_box;
pub use model::*;
pub use native::{load_scene, parse_scene};
pub use validate::validate;
