//! `radioray view --script FILE`: camera poses for scripted runs (tests, benchmarks),
//! each held for a number of frames, in order:
//!
//! ```toml
//! [[poses]]
//! frames = 4                 # frames 0-3
//! eye = [0.0, 1.0, 3.5]
//! target = [0.0, 1.0, 0.0]
//! [[poses]]
//! frames = 2                 # frames 4-5; a new pose restarts the accumulation
//! eye = [1.0, 1.2, 3.0]
//! target = [0.0, 1.0, 0.0]
//! width = 96                 # optional: resize the window to this size
//! height = 64
//! ```
//!
//! `up` and `fov_y_deg` are optional (the scene camera's). `method`, `indirect` and
//! `form_factor` switch what the M, I and F keys switch, from that pose on.

use std::path::Path;

use glam::Vec3;
use serde::Deserialize;

use clap::ValueEnum;

use crate::error::{Error, Result};
use crate::radiosity::IndirectMode;
use crate::render::frame::Method;
use crate::scene::FormFactorEstimator;

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub frames: u32,
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub up: Option<[f32; 3]>,
    pub fov_y_deg: Option<f32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// From this pose on (as the M, I and F keys): `radioray` or `path`, an indirect mode,
    /// a form-factor estimator.
    pub method: Option<String>,
    pub indirect: Option<String>,
    pub form_factor: Option<FormFactorEstimator>,
}

impl Pose {
    pub fn method(&self) -> Option<Method> {
        self.method.as_deref().and_then(|m| Method::from_str(m, true).ok())
    }

    pub fn indirect(&self) -> Option<IndirectMode> {
        self.indirect.as_deref().and_then(|m| IndirectMode::from_str(m, true).ok())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScript {
    poses: Vec<Pose>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    pub poses: Vec<Pose>,
}

impl Script {
    pub fn load(path: &Path) -> Result<Script> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file(&file, format!("cannot read the view script: {e}")))?;
        Self::parse(&file, &text)
    }

    pub fn parse(file: &str, text: &str) -> Result<Script> {
        let raw: RawScript = toml::from_str(text).map_err(|e| Error::file(file, e))?;
        if raw.poses.is_empty() {
            return Err(Error::file(file, "the view script has no [[poses]]"));
        }
        for (i, p) in raw.poses.iter().enumerate() {
            let bad = |why: String| Error::file(file, format!("[[poses]] #{}: {why}", i + 1));
            if p.frames == 0 {
                return Err(bad("frames = 0: a pose holds for at least one frame".into()));
            }
            let eye = Vec3::from(p.eye);
            let target = Vec3::from(p.target);
            if !eye.is_finite() || !target.is_finite() || (target - eye).length() < 1e-6 {
                return Err(bad("eye and target must be finite and apart".into()));
            }
            if let Some(up) = p.up {
                let up = Vec3::from(up);
                if !up.is_finite() || up.cross(target - eye).length() < 1e-6 * up.length() * (target - eye).length() {
                    return Err(bad("up must be finite and not along the view direction".into()));
                }
            }
            if p.fov_y_deg.is_some_and(|f| !(f > 0.0 && f < 180.0)) {
                return Err(bad("fov_y_deg must be in (0, 180)".into()));
            }
            if p.method.is_some() && p.method().is_none() {
                return Err(bad(format!("method {:?}: give radioray or path", p.method.as_deref().unwrap_or(""))));
            }
            if p.indirect.is_some() && p.indirect().is_none() {
                return Err(bad(format!(
                    "indirect {:?}: give face, paper, vertex, gather or none",
                    p.indirect.as_deref().unwrap_or("")
                )));
            }
            match (p.width, p.height) {
                (Some(w), Some(h)) if w > 0 && h > 0 && w <= 8192 && h <= 8192 => {}
                (None, None) => {}
                _ => return Err(bad("give width and height together, 1 to 8192 pixels".into())),
            }
        }
        Ok(Script { poses: raw.poses })
    }

    /// Frames the script spans.
    pub fn frames(&self) -> u32 {
        self.poses.iter().map(|p| p.frames).sum()
    }

    /// The pose of frame `frame` (the last one holds past the end).
    pub fn pose(&self, frame: u32) -> &Pose {
        let mut end = 0;
        for p in &self.poses {
            end += p.frames;
            if frame < end {
                return p;
            }
        }
        self.poses.last().expect("a script has poses")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_by_frame() {
        let s = Script::parse(
            "t.toml",
            "[[poses]]\nframes = 2\neye = [0,0,1]\ntarget = [0,0,0]\n[[poses]]\nframes = 3\neye = [1,0,1]\ntarget = [0,0,0]\nwidth = 8\nheight = 4\n",
        )
        .unwrap();
        assert_eq!(s.frames(), 5);
        assert_eq!(s.pose(1).eye, [0.0, 0.0, 1.0]);
        assert_eq!(s.pose(2).eye, [1.0, 0.0, 1.0]);
        assert_eq!(s.pose(99).width, Some(8));
    }

    #[test]
    fn bad_scripts_name_the_pose() {
        for (text, why) in [
            ("", "missing field"),
            ("[[poses]]\nframes = 0\neye = [0,0,1]\ntarget = [0,0,0]\n", "#1: frames = 0"),
            ("[[poses]]\nframes = 1\neye = [0,0,0]\ntarget = [0,0,0]\n", "apart"),
            ("[[poses]]\nframes = 1\neye = [0,0,1]\ntarget = [0,0,0]\nwidth = 4\n", "together"),
            ("[[poses]]\nframes = 1\neye = [0,0,1]\ntarget = [0,0,0]\nzoom = 4\n", "unknown field"),
            ("[[poses]]\nframes = 1\neye = [0,0,1]\ntarget = [0,0,0]\nmethod = \"whitted\"\n", "radioray or path"),
            ("[[poses]]\nframes = 1\neye = [0,0,1]\ntarget = [0,0,0]\nindirect = \"x\"\n", "gather"),
        ] {
            let e = Script::parse("s.toml", text).expect_err(text).to_string();
            assert!(e.contains("s.toml") && e.contains(why), "{text}: {e}");
        }
    }
}
