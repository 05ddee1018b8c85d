//! The built-in scene: the measured Cornell box, embedded from `scenes/cornell.toml`
//! so the renderer has something to draw with no file at all.

use super::model::Scene;
use super::native::parse_scene;

/// The name the embedded scene goes by in messages.
pub const CORNELL_ORIGIN: &str = "<built-in Cornell box>";

/// The measured Cornell box (mm), 256×256, lit by its ceiling light.
pub fn cornell_box() -> Scene {
    // The text is compiled in and `tests::embedded_scene_parses` parses it on every
    // `cargo test`, so a failure here is a bug in this crate, not bad user input.
    parse_scene(include_str!("../../scenes/cornell.toml"), CORNELL_ORIGIN)
        .expect("the embedded scenes/cornell.toml is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_scene_parses() {
        let scene = cornell_box();
        assert_eq!(scene.origin, CORNELL_ORIGIN);
        assert_eq!(scene.objects.len(), 8);
        assert_eq!((scene.camera.width, scene.camera.height), (256, 256));
    }
}
