//! A scene's views (walkthrough frames, a render farm's array jobs): `[[cameras]]` in the
//! scene, or a camera-path file; `render --view I|NAME` picks one, and a run of `#` in the
//! output name becomes its frame number (`-o frame_####.exr`).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use super::keys;
use super::model::{Camera, Scene, View};
use crate::error::{Error, Result};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPath {
    cameras: Vec<RawView>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawView {
    name: String,
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    fov_y_deg: f32,
    width: u32,
    height: u32,
}

/// A camera-path file: TOML with `[[cameras]]` entries only, the keys of the scene
/// format's `[[cameras]]` (README), one per frame in order.
pub fn load_camera_path(path: &Path) -> Result<Vec<View>> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| Error::file(&file, format!("cannot read the camera path: {e}")))?;
    let table: Table = text.parse().map_err(|e| Error::file(&file, e))?;
    for key in table.keys() {
        if key != "cameras" {
            return Err(Error::file(&file, format!("a camera path holds only [[cameras]] entries, not '{key}'")));
        }
    }
    if let Some(Value::Array(entries)) = table.get("cameras") {
        for (i, t) in entries.iter().filter_map(Value::as_table).enumerate() {
            let name = t
                .get("name")
                .and_then(Value::as_str)
                .map_or(format!("[[cameras]] #{}", i + 1), |n| format!("view '{n}'"));
            keys::check(t, &keys::NAMED_CAMERA, &|m| Error::file(&file, format!("{name}: {m}")))?;
        }
    }
    let raw: RawPath = toml::from_str(&text).map_err(|e| Error::file(&file, e))?;
    if raw.cameras.is_empty() {
        return Err(Error::file(&file, "the camera path has no [[cameras]] entries"));
    }
    Ok(raw
        .cameras
        .into_iter()
        .map(|v| View {
            name: v.name,
            camera: Camera {
                eye: v.eye.into(),
                target: v.target.into(),
                up: v.up.into(),
                fov_y_deg: v.fov_y_deg,
                width: v.width,
                height: v.height,
            },
        })
        .collect())
}

/// The view `spec` names: its index among the scene's views (a Slurm array's task id), or
/// its name. Returns (index, view).
pub fn select(scene: &Scene, spec: &str) -> Result<(usize, View)> {
    let views = scene.all_views();
    let listed = || views.iter().enumerate().map(|(i, v)| format!("{i} '{}'", v.name)).collect::<Vec<_>>().join(", ");
    if let Ok(i) = spec.parse::<usize>() {
        return views.get(i).cloned().map(|v| (i, v)).ok_or_else(|| {
            Error::Input(format!("--view {i}: {} has {} views: {}", scene.origin, views.len(), listed()))
        });
    }
    views.iter().position(|v| v.name == spec).map(|i| (i, views[i].clone())).ok_or_else(|| {
        Error::Input(format!("--view '{spec}': {} has no view of that name; its views: {}", scene.origin, listed()))
    })
}

/// The output path for frame `frame`: the first run of `#` replaced by the number, zero
/// padded to the run's length (`frame_####.exr`, frame 7: `frame_0007.exr`).
pub fn output_name(path: &Path, frame: usize) -> PathBuf {
    let text = path.to_string_lossy();
    let Some(start) = text.find('#') else { return path.to_path_buf() };
    let len = text[start..].chars().take_while(|&c| c == '#').count();
    PathBuf::from(format!("{}{:0len$}{}", &text[..start], frame, &text[start + len..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_in_output_names() {
        assert_eq!(output_name(Path::new("out/frame_####.exr"), 7), PathBuf::from("out/frame_0007.exr"));
        assert_eq!(output_name(Path::new("f#.png"), 12), PathBuf::from("f12.png"));
        assert_eq!(output_name(Path::new("plain.exr"), 3), PathBuf::from("plain.exr"));
        assert_eq!(output_name(Path::new("a_##_b_##.exr"), 5), PathBuf::from("a_05_b_##.exr"));
    }
}
