//! The viewer's input: keys (the switches, save, reset, movement) and the mouse (orbit, pan,
//! zoom), turned into changes of the camera and of the frame's settings.

use std::path::PathBuf;
use std::time::Instant;

use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta};
use winit::keyboard::{KeyCode, PhysicalKey};

use super::{Viewer, TRAVEL_PER_SECOND};
use crate::error::Result;
use crate::radiosity::IndirectMode;
use crate::render::frame::Method;
use crate::scene::FormFactorEstimator;

/// What a key event asks of the event loop.
pub(super) enum Key {
    Handled,
    Quit,
}

impl Viewer {
    pub(super) fn keyboard(&mut self, event: &KeyEvent) -> Result<Key> {
        let PhysicalKey::Code(code) = event.physical_key else {
            return Ok(Key::Handled);
        };
        if event.state == ElementState::Pressed {
            if code == KeyCode::Escape {
                return Ok(Key::Quit);
            }
            if !event.repeat {
                self.held.insert(code);
                self.key_pressed(code)?;
            }
        } else {
            self.held.remove(&code);
        }
        Ok(Key::Handled)
    }

    pub(super) fn mouse_button(&mut self, state: ElementState, button: MouseButton) {
        match state {
            ElementState::Pressed => self.buttons.insert(button),
            ElementState::Released => self.buttons.remove(&button),
        };
    }

    /// Left drag orbits (or turns, flying), right or middle drag pans.
    pub(super) fn cursor_moved(&mut self, x: f64, y: f64) {
        if let Some((x0, y0)) = self.cursor {
            let (dx, dy) = ((x - x0) as f32, (y - y0) as f32);
            if self.buttons.contains(&MouseButton::Left) {
                self.controller.drag(dx, dy);
            } else if self.buttons.contains(&MouseButton::Right) || self.buttons.contains(&MouseButton::Middle) {
                self.controller.pan(dx, dy);
            }
        }
        self.cursor = Some((x, y));
    }

    pub(super) fn mouse_wheel(&mut self, delta: MouseScrollDelta) {
        let steps = match delta {
            MouseScrollDelta::LineDelta(_, y) => y,
            MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
        };
        self.controller.zoom(steps);
    }

    /// Moves the camera by the held WASDQE keys, by the time since the last tick.
    pub(super) fn tick(&mut self) {
        let now = Instant::now();
        let dt = (now - self.last_tick).as_secs_f32().min(0.25) * TRAVEL_PER_SECOND;
        self.last_tick = now;
        let axis = |plus: KeyCode, minus: KeyCode| {
            (self.held.contains(&plus) as i32 - self.held.contains(&minus) as i32) as f32
        };
        let (r, u, f) = (
            axis(KeyCode::KeyD, KeyCode::KeyA),
            axis(KeyCode::KeyE, KeyCode::KeyQ),
            axis(KeyCode::KeyW, KeyCode::KeyS),
        );
        if r != 0.0 || u != 0.0 || f != 0.0 {
            self.controller.travel(r * dt, u * dt, f * dt);
        }
    }

    /// A key pressed once (not a repeat): the switches, save, reset, fly/orbit.
    fn key_pressed(&mut self, code: KeyCode) -> Result<()> {
        match code {
            KeyCode::Tab => self.controller.toggle_mode(),
            KeyCode::KeyR => self.controller.reset(),
            KeyCode::KeyM => {
                self.options.method = match self.options.method {
                    Method::Radioray => Method::Path,
                    Method::Path => Method::Radioray,
                }
            }
            KeyCode::KeyI => {
                use IndirectMode::*;
                let r = &mut self.options.radiosity;
                r.indirect = match r.indirect {
                    Face => Patch,
                    Patch => Adaptive,
                    Adaptive => Vertex,
                    Vertex => Gather,
                    Gather => Paper,
                    Paper => None,
                    None => Face,
                };
            }
            KeyCode::KeyF => {
                use FormFactorEstimator::*;
                let s = &mut self.settings;
                s.form_factor = match s.form_factor {
                    Area => Disc,
                    Disc => Analytic,
                    Analytic => Area,
                };
            }
            KeyCode::KeyP => {
                self.saves += 1;
                let stem = format!("radioray-view-{}", self.saves);
                for ext in ["exr", "png"] {
                    let path = PathBuf::from(format!("{stem}.{ext}"));
                    self.save(&path)?;
                    println!("radioray view: saved {}", path.display());
                }
            }
            _ => {}
        }
        Ok(())
    }
}
