//! The viewer's camera: orbit (around a target) and fly (from the eye), both steered by
//! a yaw and a pitch about the scene camera's up vector, so any up axis works (Y-up glTF,
//! Z-up scenes). Pure math: the window code feeds it mouse and key motion.

use glam::Vec3;

use crate::scene::Camera;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Drag rotates the eye around the target; the wheel moves it closer or farther.
    Orbit,
    /// Drag turns the view from a fixed eye; the keys move the eye.
    Fly,
}

/// The highest pitch, short of the pole where yaw stops meaning anything.
const MAX_PITCH: f32 = 89.0_f32 * std::f32::consts::PI / 180.0;
/// Radians per pixel of mouse drag.
const TURN_PER_PIXEL: f32 = 0.005;

#[derive(Clone, Debug)]
pub struct CameraController {
    pub mode: Mode,
    /// The scene's camera, for the size and field of view and for `reset`.
    home: Camera,
    up: Vec3,
    /// Two unit axes perpendicular to `up`: yaw 0 looks along `e1`, yaw π/2 along `e2`.
    e1: Vec3,
    e2: Vec3,
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
    /// The eye exactly as given, until the camera moves: an untouched view is the scene's
    /// camera bit for bit (yaw and pitch would round it), so its frame is `radioray render`'s.
    exact_eye: Option<Vec3>,
}

impl CameraController {
    pub fn new(camera: &Camera) -> CameraController {
        let up = camera.up.normalize_or(Vec3::Y);
        let e1 = up.any_orthonormal_vector();
        let e2 = up.cross(e1);
        let mut c = CameraController {
            mode: Mode::Orbit,
            home: camera.clone(),
            up,
            e1,
            e2,
            target: camera.target,
            distance: 1.0,
            yaw: 0.0,
            pitch: 0.0,
            exact_eye: None,
        };
        c.look(camera.eye, camera.target);
        c
    }

    /// Points the camera from `eye` at `target`.
    pub fn look(&mut self, eye: Vec3, target: Vec3) {
        let d = target - eye;
        self.distance = d.length().max(1e-6);
        let f = d / self.distance;
        self.pitch = f.dot(self.up).clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = f.dot(self.e2).atan2(f.dot(self.e1));
        self.target = target;
        self.exact_eye = Some(eye);
    }

    /// Back to the scene's camera.
    pub fn reset(&mut self) {
        let home = self.home.clone();
        self.look(home.eye, home.target);
    }

    pub fn forward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        (self.e1 * cy + self.e2 * sy) * cp + self.up * sp
    }

    pub fn right(&self) -> Vec3 {
        self.forward().cross(self.up).normalize_or(self.e2)
    }

    pub fn eye(&self) -> Vec3 {
        self.exact_eye.unwrap_or_else(|| self.target - self.forward() * self.distance)
    }

    /// The camera of a `width` × `height` frame.
    pub fn camera(&self, width: u32, height: u32) -> Camera {
        Camera { eye: self.eye(), target: self.target, up: self.home.up, fov_y_deg: self.home.fov_y_deg, width, height }
    }

    /// A mouse drag of (dx, dy) pixels: orbit around the target, or turn from the eye.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        let eye = self.eye();
        self.exact_eye = None;
        self.yaw -= dx * TURN_PER_PIXEL;
        self.pitch = (self.pitch - dy * TURN_PER_PIXEL).clamp(-MAX_PITCH, MAX_PITCH);
        if self.mode == Mode::Fly {
            // The eye stays; the target turns around it.
            self.target = eye + self.forward() * self.distance;
        }
    }

    /// A drag with the other button: moves eye and target across the view.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        self.exact_eye = None;
        let scale = self.distance * 0.002;
        let up = self.right().cross(self.forward());
        self.target += (-self.right() * dx + up * dy) * scale;
    }

    /// Wheel steps: closer (positive) or farther, in orbit; forward or back, in fly.
    pub fn zoom(&mut self, steps: f32) {
        self.exact_eye = None;
        match self.mode {
            Mode::Orbit => self.distance = (self.distance * 0.9f32.powf(steps)).max(1e-4),
            Mode::Fly => self.target += self.forward() * self.distance * 0.1 * steps,
        }
    }

    /// Moves eye and target by (right, up, forward) units of the distance to the target
    /// (the keys: a second of holding W moves by `speed` times that distance).
    pub fn travel(&mut self, right: f32, up: f32, forward: f32) {
        self.exact_eye = None;
        let d = self.right() * right + self.up * up + self.forward() * forward;
        self.target += d * self.distance;
    }

    pub fn toggle_mode(&mut self) {
        self.mode = match self.mode {
            Mode::Orbit => Mode::Fly,
            Mode::Fly => Mode::Orbit,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(eye: Vec3, target: Vec3, up: Vec3) -> Camera {
        Camera { eye, target, up, fov_y_deg: 40.0, width: 64, height: 48 }
    }

    #[test]
    fn starts_at_the_scene_camera() {
        for up in [Vec3::Y, Vec3::Z, Vec3::new(0.3, 1.0, -0.2)] {
            let c = camera(Vec3::new(1.0, 2.0, 5.0), Vec3::new(0.5, 1.0, -1.0), up);
            let k = CameraController::new(&c);
            let got = k.camera(64, 48);
            // Untouched: the scene's camera exactly (its frame is the render's).
            assert_eq!((got.eye, got.target, got.up), (c.eye, c.target, c.up));
            let mut moved = k.clone();
            moved.drag(0.0, 0.0);
            let eye = moved.eye();
            assert!((eye - c.eye).length() < 1e-4, "{up}: {eye} vs {}", c.eye);
        }
    }

    #[test]
    fn orbit_keeps_the_distance_and_fly_keeps_the_eye() {
        let c = camera(Vec3::new(0.0, 1.0, 4.0), Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
        let mut k = CameraController::new(&c);
        k.drag(120.0, -40.0);
        assert!(((k.eye() - k.target).length() - 4.0).abs() < 1e-4);
        assert!((k.eye() - c.eye).length() > 0.1, "the eye moved");
        let mut f = CameraController::new(&c);
        f.toggle_mode();
        f.drag(120.0, -40.0);
        assert!((f.eye() - c.eye).length() < 1e-4, "the eye stayed: {}", f.eye());
        // Pitch stops short of the pole: the basis never degenerates.
        k.drag(0.0, -1e6);
        assert!(k.forward().is_finite() && k.right().is_finite());
    }

    #[test]
    fn travel_and_reset() {
        let c = camera(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y);
        let mut k = CameraController::new(&c);
        k.travel(0.0, 0.0, 0.5);
        assert!((k.eye() - Vec3::new(0.0, 0.0, 1.0)).length() < 1e-5, "{}", k.eye());
        k.zoom(3.0);
        k.pan(10.0, 5.0);
        k.reset();
        assert!((k.eye() - c.eye).length() < 1e-5);
    }
}
