//! The peer: Mitsuba 3, an independent renderer that gives converged references for the
//! error axis and its own time and rays/s for the speed axis.
//!
//! - [`mitsuba`]: the exporter, validated scene → `scene.xml` + PLY meshes + EXR textures,
//! - [`ply`], [`xml`]: the two file writers it uses,
//! - [`scripts`]: running `ci/mitsuba/render_reference.py` (the reference cache and its
//!   key live there) from the bench and the tests.

pub mod mitsuba;
pub mod ply;
pub mod scripts;
pub mod xml;

pub use mitsuba::{export, export_to_dir, export_to_dir_with, export_with, ExportOptions};
pub use scripts::{Mitsuba, ReferenceAnswer};
