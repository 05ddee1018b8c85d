//! radioray: the hybrid radiosity + ray tracing method of Nigri, Dreux & Melo ("RadioRay")
//! as Vulkan compute passes. See DESIGN.md in the shared folder and the README.

pub mod bench;
pub mod bvh;
pub mod cache_dir;
pub mod error;
pub mod farm;
pub mod gpu;
pub mod image_io;
pub mod peer;
pub mod radiosity;
pub mod render;
pub mod resident;
pub mod scene;
pub mod view;

pub use error::{Error, Result};
