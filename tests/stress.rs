//! The stress suite: one scene per failure mode in `scenes/stress/` (each file's header
//! says what it probes and what a failure looks like; the README's "Stress suite" lists
//! what was observed). Every render is small (48 × 36, 1 spp, 4 shadow rays unless a test says
//! otherwise), must finish, must be finite, and must pass a check aimed at its failure.
//!
//! Most checks use an independent oracle: an f64 ray caster over the scene model (not the
//! renderer's f32 BVH, its offsets or its shadow margin) that finds, for a pixel, what its
//! footprint sees and whether the lamps are wholly visible or wholly hidden from it. With
//! the analytic estimator and the indirect term off, a pixel on a diffuse surface that sees
//! every lamp wholly must show ρ · Σ L_e · F_Lambert (Lambert's formula, exact), and one
//! that sees none must be exactly black: a dark speckle in the first set is acne or a false
//! shadow, light in the second is a leak.

mod common;

use std::f64::consts::PI;

use glam::{DMat3, DVec3, Vec3};
use radioray::image_io::to_srgb8;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions, Method, RenderOutput};
use radioray::render::Session;
use radioray::scene::{self, Camera, FormFactorEstimator, Material, Object, Scene, Shape};

const WIDTH: u32 = 48;
const HEIGHT: u32 = 36;

// ---------------------------------------------------------------------------------------
// Scenes and renders
// ---------------------------------------------------------------------------------------

fn load(name: &str) -> Scene {
    let path = common::repo_path(&format!("scenes/stress/{name}.toml"));
    let scene = scene::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    scene::validate(&scene).unwrap_or_else(|e| panic!("{e}"));
    scene
}

/// The suite's render size and sample counts.
fn small(mut scene: Scene) -> Scene {
    scene.camera.width = WIDTH;
    scene.camera.height = HEIGHT;
    scene.settings.spp = 1;
    scene.settings.shadow_rays = 4;
    scene
}

fn analytic(mut scene: Scene) -> Scene {
    scene.settings.form_factor = FormFactorEstimator::Analytic;
    scene
}

/// Renders, checks the validation layers and that every pixel is finite. None when
/// RADIORAY_SKIP_GPU_TESTS=1.
fn run(name: &str, scene: &Scene, indirect: IndirectMode) -> Option<RenderOutput> {
    scene::validate(scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut renderer = common::renderer()?;
    let options =
        FrameOptions { radiosity: RadiositySettings { indirect, ..Default::default() }, ..Default::default() };
    let started = std::time::Instant::now();
    let out = render(&mut renderer, scene, &options).unwrap_or_else(|e| panic!("{name}: the render failed: {e}"));
    drop(renderer);
    common::assert_no_validation_messages();
    assert!(out.pixels.iter().flatten().all(|c| c.is_finite()), "{name}: non-finite pixels");
    // RADIORAY_STRESS_PNG=DIR writes every render there, to look at.
    if let Some(dir) = std::env::var_os("RADIORAY_STRESS_PNG") {
        let file: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
        let path = std::path::Path::new(&dir).join(format!("{file}.png"));
        radioray::image_io::write_image(&path, out.width, out.height, &out.pixels, 0.0).expect("write the PNG");
    }
    eprintln!(
        "{name}: {}x{} in {:.0} ms ({} rays, max pixel {:.4})",
        out.width,
        out.height,
        started.elapsed().as_secs_f64() * 1e3,
        out.stats.rays,
        out.pixels.iter().flatten().fold(0.0f32, |m, &c| m.max(c))
    );
    Some(out)
}

fn lum(p: [f32; 3]) -> f64 {
    (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0
}

fn bits(p: &[[f32; 3]]) -> Vec<u32> {
    p.iter().flatten().map(|c| c.to_bits()).collect()
}

/// Mean and 99th-percentile FLIP between two renders of the same size (sRGB, exposure 0).
fn flip(a: &RenderOutput, b: &RenderOutput) -> (f32, f32) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mean, p99, _) = common::flip_error(&to_srgb8(&a.pixels, 0.0), &to_srgb8(&b.pixels, 0.0), a.width, a.height);
    (mean, p99)
}

/// Moves every object, the camera and the point lights by `d` (the same shape otherwise).
fn translate(scene: &mut Scene, d: Vec3) {
    scene.camera.eye += d;
    scene.camera.target += d;
    for l in &mut scene.point_lights {
        l.position += d;
    }
    for o in &mut scene.objects {
        match &mut o.shape {
            Shape::Quad { origin, .. } => *origin += d,
            Shape::Polygon { vertices } | Shape::Mesh { vertices, .. } => vertices.iter_mut().for_each(|v| *v += d),
            Shape::Sphere { center, .. } | Shape::ClippedSphere { center, .. } => *center += d,
            Shape::Cylinder { base, top, .. } => {
                *base += d;
                *top += d;
            }
            Shape::Box { min, max, .. } => {
                *min += d;
                *max += d;
            }
        }
    }
}

fn object_index(scene: &Scene, name: &str) -> usize {
    scene.objects.iter().position(|o| o.name == name).unwrap_or_else(|| panic!("no object '{name}'"))
}

fn set_ior(scene: &mut Scene, material: &str, ior: f32) {
    let m =
        scene.materials.iter_mut().find(|m| m.name == material).unwrap_or_else(|| panic!("no material '{material}'"));
    m.ior = ior;
}

// ---------------------------------------------------------------------------------------
// The f64 oracle
// ---------------------------------------------------------------------------------------

#[derive(Clone, Debug)]
enum Prim {
    /// a + s·u + t·v, s, t in [0, 1] (parallelogram) or s, t ≥ 0, s + t ≤ 1 (triangle).
    Planar {
        a: DVec3,
        u: DVec3,
        v: DVec3,
        parallelogram: bool,
    },
    Sphere {
        c: DVec3,
        r: f64,
    },
    /// The open side from base to base + axis.
    Cylinder {
        base: DVec3,
        axis: DVec3,
        r: f64,
    },
    Disc {
        c: DVec3,
        r: f64,
        n: DVec3,
    },
}

impl Prim {
    /// Every t > tmin where the ray meets the primitive (at most two).
    fn hits(&self, o: DVec3, d: DVec3, out: &mut Vec<f64>) {
        match *self {
            Prim::Planar { a, u, v, parallelogram } => {
                let n = u.cross(v);
                let denom = d.dot(n);
                if denom == 0.0 {
                    return;
                }
                let t = (a - o).dot(n) / denom;
                let p = o + t * d - a;
                // Solve p = s·u + t·v in the plane.
                let (uu, uv, vv) = (u.dot(u), u.dot(v), v.dot(v));
                let (pu, pv) = (p.dot(u), p.dot(v));
                let det = uu * vv - uv * uv;
                let s = (pu * vv - pv * uv) / det;
                let w = (pv * uu - pu * uv) / det;
                let inside = s >= 0.0 && w >= 0.0 && if parallelogram { s <= 1.0 && w <= 1.0 } else { s + w <= 1.0 };
                if inside {
                    out.push(t);
                }
            }
            Prim::Sphere { c, r } => {
                let f = o - c;
                let a = d.dot(d);
                let b = f.dot(d);
                let disc = b * b - a * (f.dot(f) - r * r);
                if disc >= 0.0 {
                    let s = disc.sqrt();
                    out.push((-b - s) / a);
                    out.push((-b + s) / a);
                }
            }
            Prim::Cylinder { base, axis, r } => {
                let hh = axis.dot(axis);
                let f = o - base;
                let dp = d - axis * (d.dot(axis) / hh);
                let fp = f - axis * (f.dot(axis) / hh);
                let a = dp.dot(dp);
                if a == 0.0 {
                    return;
                }
                let b = fp.dot(dp);
                let disc = b * b - a * (fp.dot(fp) - r * r);
                if disc >= 0.0 {
                    let s = disc.sqrt();
                    for t in [(-b - s) / a, (-b + s) / a] {
                        let h = (f + t * d).dot(axis) / hh;
                        if (0.0..=1.0).contains(&h) {
                            out.push(t);
                        }
                    }
                }
            }
            Prim::Disc { c, r, n } => {
                let denom = d.dot(n);
                if denom == 0.0 {
                    return;
                }
                let t = (c - o).dot(n) / denom;
                let p = o + t * d - c;
                if p.dot(p) <= r * r {
                    out.push(t);
                }
            }
        }
    }

    /// Unit geometric normal at a point on the primitive.
    fn normal(&self, p: DVec3) -> DVec3 {
        match *self {
            Prim::Planar { u, v, .. } => u.cross(v).normalize(),
            Prim::Sphere { c, .. } => (p - c).normalize(),
            Prim::Cylinder { base, axis, .. } => {
                let w = p - base;
                (w - axis * (w.dot(axis) / axis.dot(axis))).normalize()
            }
            Prim::Disc { n, .. } => n.normalize(),
        }
    }
}

/// A lamp: a planar source polygon (ccw from its front) and its emitted radiance.
#[derive(Clone, Debug)]
struct Lamp {
    polygon: Vec<DVec3>,
    normal: DVec3,
    radiance: DVec3,
    object: usize,
}

struct Oracle {
    prims: Vec<(Prim, usize)>,
    lamps: Vec<Lamp>,
    diffuse: Vec<DVec3>,
    /// Whether the object's material is diffuse only (no mirror, glass or emission).
    plain: Vec<bool>,
    emissive: Vec<bool>,
    camera: Camera,
}

fn dv(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

impl Oracle {
    fn new(scene: &Scene) -> Oracle {
        let mut prims = Vec::new();
        let mut lamps = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let m = &scene.materials[o.material];
            let mut planar = |a: DVec3, u: DVec3, v: DVec3, parallelogram: bool| {
                prims.push((Prim::Planar { a, u, v, parallelogram }, i));
                if m.is_emissive() && o.source != Some(false) {
                    let polygon = if parallelogram { vec![a, a + u, a + u + v, a + v] } else { vec![a, a + u, a + v] };
                    lamps.push(Lamp { polygon, normal: u.cross(v).normalize(), radiance: dv(m.emission), object: i });
                }
            };
            match &o.shape {
                Shape::Quad { origin, edge_u, edge_v } => planar(dv(*origin), dv(*edge_u), dv(*edge_v), true),
                Shape::Mesh { vertices, triangles, .. } => {
                    for t in triangles {
                        let [a, b, c] = t.map(|k| dv(vertices[k as usize]));
                        planar(a, b - a, c - a, false);
                    }
                }
                Shape::Polygon { vertices } => {
                    let v0 = dv(vertices[0]);
                    for k in 1..vertices.len() - 1 {
                        planar(v0, dv(vertices[k]) - v0, dv(vertices[k + 1]) - v0, false);
                    }
                }
                Shape::Box { min, max, rotate_y_deg } => {
                    let (min, max) = (dv(*min), dv(*max));
                    let c = (min + max) * 0.5;
                    let h = (max - min) * 0.5;
                    let r = DMat3::from_rotation_y((*rotate_y_deg as f64).to_radians());
                    let (x, y, z) = (DVec3::X * 2.0 * h.x, DVec3::Y * 2.0 * h.y, DVec3::Z * 2.0 * h.z);
                    let sides = [
                        (DVec3::new(h.x, -h.y, -h.z), y, z),
                        (DVec3::new(-h.x, -h.y, -h.z), z, y),
                        (DVec3::new(-h.x, h.y, -h.z), z, x),
                        (DVec3::new(-h.x, -h.y, -h.z), x, z),
                        (DVec3::new(-h.x, -h.y, h.z), x, y),
                        (DVec3::new(-h.x, -h.y, -h.z), y, x),
                    ];
                    for (corner, u, v) in sides {
                        planar(c + r * corner, r * u, r * v, true);
                    }
                }
                Shape::Sphere { center, radius } => prims.push((Prim::Sphere { c: dv(*center), r: *radius as f64 }, i)),
                Shape::Cylinder { base, top, radius, caps } => {
                    let (base, top, r) = (dv(*base), dv(*top), *radius as f64);
                    prims.push((Prim::Cylinder { base, axis: top - base, r }, i));
                    if *caps {
                        let n = (top - base).normalize();
                        prims.push((Prim::Disc { c: base, r, n: -n }, i));
                        prims.push((Prim::Disc { c: top, r, n }, i));
                    }
                }
                Shape::ClippedSphere { .. } => panic!("the oracle has no clipped spheres"),
            }
        }
        let plain = scene
            .objects
            .iter()
            .map(|o| {
                let m = &scene.materials[o.material];
                m.mirror == Vec3::ZERO && m.transmission == Vec3::ZERO && !m.is_emissive() && m.texture.is_none()
            })
            .collect();
        let diffuse = scene.objects.iter().map(|o| dv(scene.materials[o.material].diffuse)).collect();
        let emissive = scene.objects.iter().map(|o| scene.materials[o.material].is_emissive()).collect();
        Oracle { prims, lamps, diffuse, plain, emissive, camera: scene.camera.clone() }
    }

    /// The closest hit: (t, primitive index). Of two surfaces at the same t (within a
    /// relative 1e-9: coplanar overlapping faces), a lamp wins: what a renderer should
    /// show of a light panel flush with a ceiling.
    fn closest(&self, o: DVec3, d: DVec3) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        let mut ts = Vec::new();
        for (k, (p, object)) in self.prims.iter().enumerate() {
            ts.clear();
            p.hits(o, d, &mut ts);
            for &t in &ts {
                if !(t > 1e-9) {
                    continue;
                }
                let better = match best {
                    None => true,
                    Some((b, _)) if (t - b).abs() <= 1e-9 * b => self.emissive[*object],
                    Some((b, _)) => t < b,
                };
                if better {
                    best = Some((t, k));
                }
            }
        }
        best
    }

    /// Whether anything blocks the segment x → y strictly inside (a relative 1e-9 at
    /// either end, for the two surfaces the segment starts and ends on).
    fn blocked(&self, x: DVec3, y: DVec3) -> bool {
        let d = y - x;
        let mut ts = Vec::new();
        self.prims.iter().any(|(p, _)| {
            ts.clear();
            p.hits(x, d, &mut ts);
            ts.iter().any(|&t| t > 1e-9 && t < 1.0 - 1e-9)
        })
    }

    /// The camera ray through continuous image coordinates (px, py), pixel units from the
    /// top-left corner, as the shader makes it.
    fn camera_ray(&self, px: f64, py: f64) -> (DVec3, DVec3) {
        let c = &self.camera;
        let eye = dv(c.eye);
        let forward = (dv(c.target) - eye).normalize();
        let right = forward.cross(dv(c.up)).normalize();
        let up = right.cross(forward);
        let tan_half = ((c.fov_y_deg as f64).to_radians() * 0.5).tan();
        let aspect = c.width as f64 / c.height as f64;
        let ndc_x = px / c.width as f64 * 2.0 - 1.0;
        let ndc_y = py / c.height as f64 * 2.0 - 1.0;
        (eye, (forward + ndc_x * right * tan_half * aspect - ndc_y * up * tan_half).normalize())
    }

    /// What the ray at (px, py) sees first: (object, point, normal facing the eye).
    fn see(&self, px: f64, py: f64) -> Option<(usize, DVec3, DVec3)> {
        let (o, d) = self.camera_ray(px, py);
        let (t, k) = self.closest(o, d)?;
        let x = o + t * d;
        let n = self.prims[k].0.normal(x);
        Some((self.prims[k].1, x, if n.dot(d) < 0.0 { n } else { -n }))
    }

    /// Direct radiance ρ · Σ L_e F at x if every lamp is wholly visible or wholly hidden
    /// from x (Some((radiance, any lamp hidden, a lamp crosses x's horizon))), None in a
    /// penumbra. `grid` × `grid` points per lamp decide visibility.
    fn direct(&self, object: usize, x: DVec3, n: DVec3, grid: usize) -> Option<(f64, bool, bool)> {
        let mut total = DVec3::ZERO;
        let mut hidden = false;
        let mut horizon = false;
        for lamp in &self.lamps {
            if lamp.object == object || (x - lamp.polygon[0]).dot(lamp.normal) <= 0.0 {
                continue;
            }
            let (mut seen, mut considered) = (0, 0);
            for i in 0..grid {
                for j in 0..grid {
                    let y = lamp_point(lamp, (i as f64 + 0.5) / grid as f64, (j as f64 + 0.5) / grid as f64);
                    let w = y - x;
                    if n.dot(w) <= 0.0 || -lamp.normal.dot(w) <= 0.0 {
                        continue;
                    }
                    considered += 1;
                    if !self.blocked(x, y) {
                        seen += 1;
                    }
                }
            }
            if seen > 0 && seen < considered {
                return None;
            }
            horizon |= considered > 0 && considered < grid * grid;
            if considered > 0 && seen == 0 {
                hidden = true;
                continue;
            }
            total += lamp.radiance * lambert(x, n, &lamp.polygon);
        }
        let rho = self.diffuse[object];
        Some(((rho * total).dot(DVec3::ONE) / 3.0, hidden, horizon))
    }
}

/// A point of a lamp polygon from (s, t) in the unit square (parallelogram or triangle).
fn lamp_point(lamp: &Lamp, s: f64, t: f64) -> DVec3 {
    let p = &lamp.polygon;
    if p.len() == 4 {
        p[0] + s * (p[1] - p[0]) + t * (p[3] - p[0])
    } else {
        let su = s.sqrt();
        (1.0 - su) * p[0] + su * (1.0 - t) * p[1] + su * t * p[2]
    }
}

/// Lambert's contour formula for the unoccluded form factor from x (normal n) to the
/// polygon, clipped to x's upper hemisphere first.
fn lambert(x: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    let mut clipped = Vec::new();
    for i in 0..polygon.len() {
        let a = polygon[i] - x;
        let b = polygon[(i + 1) % polygon.len()] - x;
        let (da, db) = (a.dot(n), b.dot(n));
        if da > 0.0 {
            clipped.push(a);
        }
        if (da > 0.0) != (db > 0.0) {
            clipped.push(a + da / (da - db) * (b - a));
        }
    }
    let mut sum = 0.0;
    for i in 0..clipped.len() {
        let (r0, r1) = (clipped[i], clipped[(i + 1) % clipped.len()]);
        let c = r0.cross(r1);
        let len = c.length();
        if len > 0.0 {
            sum += len.atan2(r0.dot(r1)) * n.dot(c) / len;
        }
    }
    sum.abs() / (2.0 * PI)
}

/// One pixel the oracle could decide.
#[derive(Clone, Debug)]
struct Checked {
    col: u32,
    row: u32,
    object: usize,
    /// The footprint's points (a 3 × 3 grid over the pixel, its edges included).
    points: Vec<DVec3>,
    /// Expected direct radiance range over the footprint; (0, 0) for an umbra.
    lo: f64,
    hi: f64,
    umbra: bool,
    got: f64,
}

impl Checked {
    fn ok(&self, rel: f64, abs: f64) -> bool {
        if self.umbra {
            self.got == 0.0
        } else {
            self.got >= self.lo * (1.0 - rel) - abs && self.got <= self.hi * (1.0 + rel) + abs
        }
    }
}

/// Every pixel (col % step == 0 and row % step == 0) whose footprint lies on one plain
/// diffuse object, lit by every lamp wholly or hidden from all of them, with the GPU's
/// value. The render must be the analytic estimator with the indirect term off.
fn oracle_pixels(oracle: &Oracle, out: &RenderOutput, grid: usize, step: u32) -> Vec<Checked> {
    let mut checked = Vec::new();
    for row in (0..out.height).step_by(step as usize) {
        'pixel: for col in (0..out.width).step_by(step as usize) {
            let mut object = None;
            let mut normal: Option<DVec3> = None;
            let mut points = Vec::new();
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            let mut umbra = None;
            for i in 0..3 {
                for j in 0..3 {
                    let (px, py) = (col as f64 + i as f64 * 0.5, row as f64 + j as f64 * 0.5);
                    let Some((obj, x, n)) = oracle.see(px, py) else { continue 'pixel };
                    if object.is_some_and(|o| o != obj) || !oracle.plain[obj] {
                        continue 'pixel;
                    }
                    // Not across an edge of one object either (a box's top and side: normals
                    // apart by more than 25°): there the 3 x 3 points do not bound the light
                    // between them (measured: with new random numbers two pixels over the
                    // box's top edge came out 12 % above all of their nine points). A sphere's
                    // footprint turns by a few degrees.
                    if normal.is_some_and(|m| m.dot(n) < 0.9) {
                        continue 'pixel;
                    }
                    normal = Some(n);
                    object = Some(obj);
                    let Some((radiance, hidden, horizon)) = oracle.direct(obj, x, n, grid) else { continue 'pixel };
                    // An umbra: every lamp that could light the point is hidden from it.
                    let dark = hidden && radiance == 0.0;
                    if umbra.is_some_and(|u| u != dark) {
                        continue 'pixel;
                    }
                    umbra = Some(dark);
                    // A lamp crossing the horizon: the analytic estimator's visibility comes
                    // from the shadow rays above it, and with none there (a sliver of the
                    // lamp above) it gives 0, so only the upper bound is sure.
                    lo = if horizon { 0.0 } else { lo.min(radiance) };
                    hi = hi.max(radiance);
                    points.push(x);
                }
            }
            let got = lum(out.pixels[(row * out.width + col) as usize]);
            checked.push(Checked { col, row, object: object.unwrap(), points, lo, hi, umbra: umbra.unwrap(), got });
        }
    }
    checked
}

/// Asserts that every decided pixel matches (lit: within `rel` of Lambert, plus `abs`;
/// umbra: exactly black); returns them for the caller's counts.
fn assert_oracle(
    name: &str,
    scene: &Scene,
    out: &RenderOutput,
    grid: usize,
    step: u32,
    rel: f64,
    abs: f64,
) -> Vec<Checked> {
    let oracle = Oracle::new(scene);
    let checked = oracle_pixels(&oracle, out, grid, step);
    let bad: Vec<&Checked> = checked.iter().filter(|c| !c.ok(rel, abs)).collect();
    let lit = checked.iter().filter(|c| !c.umbra).count();
    eprintln!(
        "{name}: oracle decided {} pixels ({lit} lit, {} umbra), {} wrong",
        checked.len(),
        checked.len() - lit,
        bad.len()
    );
    for c in bad.iter().take(12) {
        eprintln!(
            "  pixel ({}, {}) on '{}' at {:.5}: got {:.6}, expected {}",
            c.col,
            c.row,
            scene.objects[c.object].name,
            c.points[0],
            c.got,
            if c.umbra { "0 (umbra)".to_string() } else { format!("{:.6} ..= {:.6}", c.lo, c.hi) }
        );
    }
    assert!(
        bad.is_empty(),
        "{name}: {} of {} pixels differ from the f64 oracle (lit: within {rel} of Lambert's formula; umbra: black)",
        bad.len(),
        checked.len()
    );
    checked
}

fn count(checked: &[Checked], f: impl Fn(&Checked) -> bool) -> usize {
    checked.iter().filter(|c| f(c)).count()
}

/// Pass 1's received radiosity (mean of r, g, b; both sides) at every sample point: (object, position, normal, B).
fn pass1_samples(scene: &Scene) -> Option<Vec<(usize, Vec3, Vec3, f32)>> {
    let mut renderer = common::renderer()?;
    let mut session = Session::new(&mut *renderer, scene).expect("prepare");
    session.solve(&scene.camera, &scene.settings, &FrameOptions::default()).expect("solve");
    common::assert_no_validation_messages();
    let arrays = session.arrays();
    let pass1 = session.pass1().expect("pass 1 ran");
    let mut out = Vec::new();
    for face in &arrays.faces {
        for k in face.first_sample..face.first_sample + face.sample_count {
            let s = &arrays.samples[k as usize];
            // Both sides together: what the point received from anywhere.
            let (f, b) = (pass1.sample_radiosity[2 * k as usize], pass1.sample_radiosity[2 * k as usize + 1]);
            let b = [f[0] + b[0], f[1] + b[1], f[2] + b[2]];
            out.push((
                face.object as usize,
                Vec3::new(s.position[0], s.position[1], s.position[2]),
                Vec3::new(s.normal[0], s.normal[1], s.normal[2]),
                (b[0] + b[1] + b[2]) / 3.0,
            ));
        }
    }
    Some(out)
}

// ---------------------------------------------------------------------------------------
// The scenes
// ---------------------------------------------------------------------------------------

#[test]
fn box_on_floor() {
    let scene = analytic(small(load("box_on_floor")));
    let (floor, bx) = (object_index(&scene, "floor"), object_index(&scene, "box"));

    // Pass 1: no floor sample under the box and no box-bottom sample receives light; the
    // lower corners of the lit faces (-x and -z) are not shadowed by the floor.
    let Some(samples) = pass1_samples(&scene) else { return };
    let (mut under, mut bottom, mut corners) = (0, 0, 0);
    for &(object, p, n, b) in &samples {
        if object == floor && p.x.abs() < 0.4 && p.z.abs() < 0.4 {
            under += 1;
            assert_eq!(b, 0.0, "floor sample {p} under the box received light");
        }
        if object == bx && n.y < -0.9 {
            bottom += 1;
            assert_eq!(b, 0.0, "box-bottom sample {p} received light through the floor");
        }
        if object == bx && p.y < 0.01 && (n.x < -0.9 || n.z < -0.9) {
            corners += 1;
            assert!(b > 0.0, "lit box face's lower corner {p} is in a false shadow");
        }
    }
    // A quad face has 9 points: its 4 corners, its centroid and 4 points half-way to it.
    assert_eq!(
        (under, bottom, corners),
        (4, 9, 4),
        "(floor samples under the box, box-bottom samples, lit lower corners)"
    );

    // Pass 2 against the oracle: the floor next to the box on the lit side and the lit
    // faces down to their lower edge.
    let Some(out) = run("box_on_floor", &scene, IndirectMode::None) else { return };
    assert_eq!((out.stats.depth_cut, out.stats.depth_cut_pixels), (0.0, 0), "no mirror or glass, nothing to cut");
    let checked = assert_oracle("box_on_floor", &scene, &out, 6, 1, 0.02, 1e-6);
    let near_lit_floor = count(&checked, |c| {
        c.object == floor
            && !c.umbra
            && c.points
                .iter()
                .all(|p| (p.x < -0.4 && p.x > -0.7 && p.z < 0.4) || (p.z < -0.4 && p.z > -0.7 && p.x < 0.4))
    });
    let low_lit_faces = count(&checked, |c| c.object == bx && !c.umbra && c.points.iter().all(|p| p.y < 0.25));
    let umbra = count(&checked, |c| c.umbra);
    eprintln!("box_on_floor: {near_lit_floor} lit floor pixels within 0.3 m of the box, {low_lit_faces} on its lit faces below 0.25 m, {umbra} in its umbra");
    assert!(
        near_lit_floor >= 10 && low_lit_faces >= 10 && umbra >= 2,
        "the oracle decided too few pixels where it matters"
    );
}

#[test]
fn leg_through_floor() {
    let scene = analytic(small(load("leg_through_floor")));
    let floor = object_index(&scene, "floor");
    let (round, square) = (object_index(&scene, "round leg"), object_index(&scene, "square leg"));

    let Some(samples) = pass1_samples(&scene) else { return };
    let (mut inside, mut below) = (0, 0);
    for &(object, p, _, b) in &samples {
        if object == floor && p.x.hypot(p.z) < 0.1 {
            inside += 1;
            assert_eq!(b, 0.0, "floor sample {p} inside the round leg received light");
        }
        if (object == round || object == square) && p.y < 0.0 {
            below += 1;
            assert_eq!(b, 0.0, "leg sample {p} under the floor received light");
        }
    }
    eprintln!(
        "leg_through_floor: {inside} floor samples inside the leg, {below} leg samples under the floor, all unlit"
    );
    assert!(inside == 4 && below >= 8, "({inside}, {below}) samples inside the leg / under the floor");

    let Some(out) = run("leg_through_floor", &scene, IndirectMode::None) else { return };
    let checked = assert_oracle("leg_through_floor", &scene, &out, 6, 1, 0.02, 1e-6);
    let low_legs = count(&checked, |c| {
        (c.object == round || c.object == square) && !c.umbra && c.points.iter().all(|p| p.y < 0.25)
    });
    let floor_near = count(&checked, |c| {
        c.object == floor && c.points.iter().all(|p| p.x.hypot(p.z) < 0.4 || (p.x - 0.675).hypot(p.z + 0.225) < 0.4)
    });
    eprintln!(
        "leg_through_floor: {low_legs} lit leg pixels below 0.25 m, {floor_near} floor pixels within 0.3 m of a leg"
    );
    assert!(low_legs >= 4 && floor_near >= 10, "the oracle decided too few pixels where it matters");
}

#[test]
fn floating_1e_4() {
    let scene = analytic(small(load("floating_1e-4")));
    let floor = object_index(&scene, "floor");
    let Some(out) = run("floating_1e-4", &scene, IndirectMode::None) else { return };
    let checked = assert_oracle("floating_1e-4", &scene, &out, 6, 1, 0.02, 1e-6);
    // The contact shadows: floor pixels within 0.3 m in front of the box or under the
    // ball's front, wholly in the umbra, are black (checked above); the open floor is lit.
    let contact = count(&checked, |c| {
        c.object == floor
            && c.umbra
            && c.points
                .iter()
                .all(|p| (p.x > 0.3 && p.x < 0.9 && p.z < -0.3 && p.z > -0.6) || (p.x + 0.6).hypot(p.z) < 0.4)
    });
    let open: Vec<f64> = checked.iter().filter(|c| c.object == floor && !c.umbra).map(|c| c.got).collect();
    let open_mean = open.iter().sum::<f64>() / open.len().max(1) as f64;
    eprintln!("floating_1e-4: {contact} floor pixels in the contact umbrae (black), {} open floor pixels (mean {open_mean:.4})", open.len());
    assert!(
        contact >= 5 && open.len() >= 100 && open_mean > 0.05,
        "the oracle decided too few pixels where it matters"
    );
}

#[test]
fn coplanar_light() {
    let scene = analytic(small(load("coplanar_light")));
    let (lamp, ceiling, floor) =
        (object_index(&scene, "lamp"), object_index(&scene, "ceiling"), object_index(&scene, "floor"));
    let Some(out) = run("coplanar_light", &scene, IndirectMode::None) else { return };
    // The floor and walls are lit through the ceiling's plane; the ceiling (coplanar with
    // the lamp) gets nothing from it, even at its edge.
    let checked = assert_oracle("coplanar_light", &scene, &out, 6, 1, 0.02, 1e-4);
    let floor_lit = count(&checked, |c| c.object == floor && !c.umbra);
    let rim = count(&checked, |c| c.object == ceiling && c.points.iter().all(|p| p.x.abs().max(p.z.abs()) < 1.0));
    eprintln!("coplanar_light: {floor_lit} floor pixels lit through the ceiling plane, {rim} ceiling pixels within 0.4 m of the lamp");
    assert!(floor_lit >= 100 && rim >= 4, "the oracle decided too few pixels where it matters");

    // The lamp in the image: every pixel whose footprint lies inside the lamp (the plane
    // y = 2.5 where both the lamp and the ceiling are) must show the lamp's radiance.
    let oracle = Oracle::new(&scene);
    let l_e = lum(scene.materials[scene.objects[lamp].material].emission.to_array());
    let (mut lamp_pixels, mut hidden) = (0, Vec::new());
    for row in 0..out.height {
        'pixel: for col in 0..out.width {
            for i in 0..3 {
                for j in 0..3 {
                    let (o, d) = oracle.camera_ray(col as f64 + i as f64 * 0.5, row as f64 + j as f64 * 0.5);
                    if d.y <= 0.0 {
                        continue 'pixel;
                    }
                    let p = o + (2.5 - o.y) / d.y * d;
                    if p.x.abs() > 0.59 || p.z.abs() > 0.59 {
                        continue 'pixel;
                    }
                }
            }
            lamp_pixels += 1;
            let got = lum(out.pixels[(row * out.width + col) as usize]);
            if (got - l_e).abs() > 1e-3 * l_e {
                hidden.push((col, row, got));
            }
        }
    }
    eprintln!(
        "coplanar_light: {} of {lamp_pixels} lamp pixels do not show the lamp: {:?}",
        hidden.len(),
        &hidden[..hidden.len().min(8)]
    );
    assert!(lamp_pixels >= 20, "only {lamp_pixels} pixels inside the lamp");
    assert!(
        hidden.is_empty(),
        "coplanar_light: {} of {lamp_pixels} pixels inside the lamp show the ceiling instead (z-fighting of coplanar surfaces)",
        hidden.len()
    );
}

#[test]
fn grazing_light() {
    let scene = analytic(small(load("grazing_light")));
    let (wall, ball) = (object_index(&scene, "back wall"), object_index(&scene, "ball"));
    let Some(out) = run("grazing_light", &scene, IndirectMode::None) else { return };
    let checked = assert_oracle("grazing_light", &scene, &out, 6, 1, 0.02, 1e-5);
    let wall_under_lamp = count(&checked, |c| {
        c.object == wall && !c.umbra && c.points.iter().all(|p| p.x.abs() < 0.5 && p.y < 2.0 && p.y > 0.8)
    });
    let ball_lit = count(&checked, |c| c.object == ball && !c.umbra && c.lo > 0.0);
    eprintln!("grazing_light: {wall_under_lamp} wall pixels under the lamp, {ball_lit} lit ball pixels");
    assert!(wall_under_lamp >= 30 && ball_lit >= 3, "the oracle decided too few pixels where it matters");
}

#[test]
fn near_small_source_with_each_estimator() {
    let base = small(load("near_small_source"));
    let wall = object_index(&base, "back wall");
    let mut renders = Vec::new();
    for estimator in [FormFactorEstimator::Area, FormFactorEstimator::Disc, FormFactorEstimator::Analytic] {
        let mut s = base.clone();
        s.settings.form_factor = estimator;
        let name = format!("near_small_source ({estimator:?})");
        let Some(out) = run(&name, &s, IndirectMode::None) else { return };
        renders.push(out);
    }
    let (area, disc, exact) = (&renders[0], &renders[1], &renders[2]);

    // Analytic: Lambert's formula, exact (unoccluded), however near the source.
    let s = analytic(base.clone());
    let checked = assert_oracle("near_small_source (Analytic)", &s, exact, 6, 1, 0.02, 1e-6);
    let oracle = Oracle::new(&s);
    // Wall pixels within 2 cm under the lamp, where r ~ 1e-3 .. 2e-2.
    let near: Vec<usize> = (0..(WIDTH * HEIGHT) as usize)
        .filter(|&i| {
            let (col, row) = (i as u32 % WIDTH, i as u32 / WIDTH);
            matches!(oracle.see(col as f64 + 0.5, row as f64 + 0.5), Some((o, p, _)) if o == wall && p.x.abs() < 0.05 && p.y < 0.5 && p.y > 0.48)
        })
        .collect();
    let near_checked = count(&checked, |c| c.object == wall && c.points.iter().all(|p| p.y > 0.47 && p.x.abs() < 0.05));
    assert!(near.len() >= 4 && near_checked >= 2, "{} wall pixels near the lamp, {near_checked} decided", near.len());

    // The disc estimator is the area estimator's terms each divided by a larger number
    // (π r² + A/N instead of π r²) on the same shadow rays: never brighter, pixel by pixel.
    for i in 0..(WIDTH * HEIGHT) as usize {
        let (a, d) = (lum(area.pixels[i]), lum(disc.pixels[i]));
        assert!(d <= a * (1.0 + 1e-5) + 1e-7, "pixel {i}: disc {d} brighter than area {a}");
    }
    // Near the source: the disc estimator stays bounded (no fireflies: at most 1.5 × the
    // exact form factor's largest value on the wall there); the area estimator is
    // unbiased, its mean over those pixels within a factor 3 of the exact one.
    let mean = |r: &RenderOutput| near.iter().map(|&i| lum(r.pixels[i])).sum::<f64>() / near.len() as f64;
    let max = |r: &RenderOutput| near.iter().map(|&i| lum(r.pixels[i])).fold(0.0, f64::max);
    eprintln!(
        "near_small_source: {} wall pixels within 2 cm of the lamp: mean area {:.4} disc {:.4} analytic {:.4}; max area {:.4} disc {:.4} analytic {:.4}",
        near.len(),
        mean(area),
        mean(disc),
        mean(exact),
        max(area),
        max(disc),
        max(exact)
    );
    assert!(max(disc) <= 1.5 * max(exact), "the disc estimator has fireflies near the source");
    // The area estimator is unbiased even here, but heavy-tailed (r ~ 1e-3 m): one render's
    // mean over these pixels is anywhere from 0.5 to 2 times the exact one (measured), so
    // its mean over independent renders is tested against the exact one, by their own
    // spread: within 4.5 standard errors (Student's t, 31 degrees of freedom: a false alarm
    // once in 10^4 runs). Measured over 64 renders: 1.034 of the exact mean, spread 0.35.
    let renders = 32u32;
    let ratios: Vec<f64> = (0..renders)
        .map(|k| {
            let mut s = base.clone();
            s.settings.form_factor = FormFactorEstimator::Area;
            // Seeds as measured (every seed is its own stream since seed_stream).
            s.settings.seed = (k + 1) << 20;
            let out = run(&format!("near_small_source (Area, seed {k})"), &s, IndirectMode::None);
            out.map_or(f64::NAN, |o| mean(&o) / mean(exact))
        })
        .collect();
    if ratios.iter().any(|r| r.is_nan()) {
        return;
    }
    let m = ratios.iter().sum::<f64>() / renders as f64;
    let se = (ratios.iter().map(|r| (r - m).powi(2)).sum::<f64>() / (renders - 1) as f64 / renders as f64).sqrt();
    eprintln!(
        "near_small_source: area estimator over {renders} renders: {m:.3} of the exact mean (standard error {se:.3})"
    );
    assert!(
        (m - 1.0).abs() < 4.5 * se,
        "the area estimator's mean is {m:.3} of the exact one (standard error {se:.3})"
    );
}

#[test]
fn rho_098_is_finite_with_an_energy_factor_of_50() {
    let scene = small(load("rho_098"));
    let Some(out) = run("rho_098", &scene, IndirectMode::Face) else { return };
    let e = out.stats.energy.as_ref().expect("pass 1 ran");
    let paper = e.paper.expect("rho_avg < 1: the paper's R exists");
    eprintln!(
        "rho_098: rho_avg {:?}, the paper's R {:?}, tail q {:?}, imbalance {:?}, escaped {:?}, indirect landed {:?}",
        e.rho_avg,
        paper.energy_factor,
        e.tail_q,
        e.imbalance(),
        e.photons.escaped,
        e.indirect_landed
    );
    // In a closed room of uniform ρ every flight lands ρ times the one before: the
    // photons' q is ρ, and the indirect light lands Φ (ρ + ρ² + …) = Φ ρ / (1 − ρ) = 49 Φ
    // (Φ = π L_e A_lamp = π W), the tail after the last flight being exact here. Past 4
    // flights the photons go on by Russian roulette (about 50 bounces here), so the totals
    // carry its noise (measured: 49 Φ − 0.16 %, q 0.97994) and 50 bounces of f32 rounding
    // (imbalance 7e-7).
    let phi = PI;
    for c in 0..3 {
        assert!(
            (paper.energy_factor[c] - 50.0).abs() < 0.05,
            "the paper's energy factor {} (expected 50)",
            paper.energy_factor[c]
        );
        assert!(e.imbalance()[c].abs() < 1e-5, "energy imbalance {}", e.imbalance()[c]);
        // Only what slips through the f32 cracks at the walls' edges (measured 1.4e-5).
        assert!(
            e.photons.escaped[c] / e.photons.shot[c] < 1e-4,
            "photons escaped the closed room: {:?}",
            e.photons.escaped
        );
        assert!((e.tail_q[c] - 0.98).abs() < 1e-3, "tail q {} (expected rho = 0.98)", e.tail_q[c]);
        let landed = e.indirect_landed[c] / (49.0 * phi);
        assert!((landed - 1.0).abs() < 5e-3, "indirect landed {} of 49 Φ", landed);
    }
    // Every pixel at least shows its face's indirect component, none is absurdly bright.
    let (min, max) = out.pixels.iter().map(|&p| lum(p)).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let mean_indirect = 0.98 * 49.0 * phi / (16.0 + 16.0 + 4.0 * 12.0 + 1.0) / PI;
    eprintln!("rho_098: pixels in [{min:.4}, {max:.4}], the mean indirect radiance {mean_indirect:.4}");
    // Measured: pixels from 0.970 to 1.064 times the mean indirect radiance (the direct
    // light varies across the walls; the camera does not see the lamp).
    assert!(min >= 0.95 * mean_indirect, "a pixel below the indirect component: {min} (mean {mean_indirect})");
    assert!(max <= 1.1 * mean_indirect, "a pixel brighter than the indirect term allows: {max} (mean {mean_indirect})");
}

#[test]
fn a_closed_room_that_reflects_99_3_percent_keeps_its_whole_tail() {
    // rho_098 with ρ = 0.993 everywhere: the photons' q (0.993) lies between the 0.99 the
    // tail was once clamped at and the 0.995 above which a scene is refused. The tail
    // q / (1 − q) must be the exact one (141.9), or the light after the last flight is
    // lost without a word (with the clamp at 0.99: a factor 99, about 25 % of the
    // indirect light). Landed: Φ ρ / (1 − ρ), Φ = π W.
    let mut scene = small(load("rho_098"));
    let rho = 0.993f64;
    for m in &mut scene.materials {
        m.diffuse = Vec3::splat(rho as f32);
    }
    let Some(out) = run("rho_0993", &scene, IndirectMode::Face) else { return };
    let e = out.stats.energy.as_ref().expect("pass 1 ran");
    eprintln!("rho 0.993: tail q {:?}, factor {:?}, indirect landed {:?}", e.tail_q, e.tail_factor, e.indirect_landed);
    for c in 0..3 {
        assert!((e.tail_q[c] - rho).abs() < 2e-3, "tail q {} (expected rho = {rho})", e.tail_q[c]);
        let landed = e.indirect_landed[c] / (PI * rho / (1.0 - rho));
        assert!((landed - 1.0).abs() < 0.02, "indirect landed {landed} of Φ ρ / (1 − ρ)");
    }
}

#[test]
fn many_sources() {
    let scene = analytic(small(load("many_sources")));
    let Some(out) = run("many_sources", &scene, IndirectMode::None) else { return };
    assert_eq!(out.stats.sources, 100, "sources shot in pass 1 and used in pass 2");
    let e = out.stats.energy.as_ref().expect("pass 1 ran");
    assert_eq!(e.steps.len(), 100, "pass 1's steps");
    assert!(e.imbalance().iter().all(|x| x.abs() < 1e-3), "energy imbalance {:?}", e.imbalance());
    // The floor is the sum of the hundred lamps' form factors (every other pixel row and
    // column: 100 lamps make the oracle slow).
    let checked = assert_oracle("many_sources", &scene, &out, 2, 2, 0.02, 1e-6);
    assert!(count(&checked, |c| !c.umbra && c.lo > 0.0) >= 100, "too few lit floor pixels decided");
}

#[test]
fn facing_mirrors_at_max_depth_16() {
    let scene = small(load("facing_mirrors"));
    assert_eq!(scene.settings.max_depth, 16);
    let Some(deep) = run("facing_mirrors (depth 16)", &scene, IndirectMode::Face) else { return };
    let mut s15 = scene.clone();
    s15.settings.max_depth = 15;
    let Some(d15) = run("facing_mirrors (depth 15)", &s15, IndirectMode::Face) else { return };
    let mut s1 = scene.clone();
    s1.settings.max_depth = 1;
    let Some(d1) = run("facing_mirrors (depth 1)", &s1, IndirectMode::Face) else { return };

    // Each level only adds light (a node's radiance is a sum of non-negative terms), and
    // the 16th adds at most its weight 0.9^16 times the brightest thing a ray can meet
    // (the lamp, L_e = 30, or a diffuse point, far less).
    let (mut grew, mut deeper_sum, mut sum) = (0, 0.0, 0.0);
    for i in 0..deep.pixels.len() {
        let (a, b, c) = (lum(deep.pixels[i]), lum(d15.pixels[i]), lum(d1.pixels[i]));
        assert!(
            a >= b * (1.0 - 1e-5) - 1e-7 && b >= c * (1.0 - 1e-5) - 1e-7,
            "pixel {i}: depth 16 {a} < depth 15 {b} or depth 1 {c}"
        );
        assert!(a - b <= 0.9f64.powi(16) * 30.0, "pixel {i}: the 16th bounce added {}", a - b);
        if a > b {
            grew += 1;
        }
        deeper_sum += a - b;
        sum += a;
    }
    eprintln!(
        "facing_mirrors: rays {} (depth 16), {} (15), {} (1); {grew} pixels gained light at depth 16, {:.3} % of the image's light",
        deep.stats.rays,
        d15.stats.rays,
        d1.stats.rays,
        100.0 * deeper_sum / sum
    );
    assert!(grew > 0 && deep.stats.rays > d15.stats.rays, "the 16th level was never traced: the corridor stops early");
    // A bound on the work: at most 17 nodes per sample, each with 4 shadow rays.
    assert!(deep.stats.rays <= (WIDTH * HEIGHT) as u64 * 17 * 5, "more rays than a depth-16 tree of mirrors can trace");
    // What max_depth cut is said, not lost: a chain cut at depth 16 was cut at 15 with
    // one mirror's 0.9 more weight, so the cut weight falls at least as 0.9 per level.
    let cuts = [&d1, &d15, &deep].map(|o| (o.stats.depth_cut, o.stats.depth_cut_pixels));
    eprintln!("facing_mirrors: weight cut by max_depth (mean per pixel, pixels) at depths 1, 15, 16: {cuts:?}");
    assert!(cuts.iter().all(|&(w, n)| w > 0.0 && n > 0), "the corridor's cut chains are not counted: {cuts:?}");
    assert!(
        cuts[2].0 <= 0.9 * cuts[1].0 * (1.0 + 1e-4) && cuts[1].0 < cuts[0].0,
        "the cut does not fall with depth: {cuts:?}"
    );
    assert!(cuts[2].1 <= cuts[1].1 && cuts[1].1 <= cuts[0].1, "more pixels cut at a greater depth: {cuts:?}");
}

#[test]
fn glass_tir_traps_light() {
    let scene = small(load("glass_tir"));
    let ball = &scene.objects[object_index(&scene, "glass ball")];
    let Shape::Sphere { center, radius } = ball.shape else { panic!("the glass ball is a sphere") };
    let (c, r) = (dv(center), radius as f64);
    let critical = 1.0 / 1.5;
    for depth in [8, 16] {
        let mut s = scene.clone();
        s.settings.max_depth = depth;
        let name = format!("glass_tir (depth {depth})");
        let Some(out) = run(&name, &s, IndirectMode::Face) else { return };
        let oracle = Oracle::new(&s);
        let (mut trapped, mut escaping, mut leaks, mut dark) = (0, 0, Vec::new(), Vec::new());
        for row in 0..HEIGHT {
            for col in 0..WIDTH {
                // sin of the incidence at the first hit, over the footprint (the eye is inside).
                let sines: Vec<f64> = (0..9)
                    .map(|k| {
                        let (o, d) =
                            oracle.camera_ray(col as f64 + (k % 3) as f64 * 0.5, row as f64 + (k / 3) as f64 * 0.5);
                        (o - c).cross(d).length() / r
                    })
                    .collect();
                let got = lum(out.pixels[(row * WIDTH + col) as usize]);
                if sines.iter().all(|&s| s > critical + 1e-3) {
                    trapped += 1;
                    if got != 0.0 {
                        leaks.push((col, row, got));
                    }
                } else if sines.iter().all(|&s| s < critical - 1e-3) {
                    escaping += 1;
                    if got <= 0.0 {
                        dark.push((col, row));
                    }
                }
            }
        }
        eprintln!(
            "{name}: {trapped} pixels totally reflected ({} not black), {escaping} refracted out ({} black)",
            leaks.len(),
            dark.len()
        );
        assert!(trapped >= 200 && escaping >= 200, "the camera does not see both regimes");
        assert!(
            leaks.is_empty(),
            "{name}: light leaks out of total internal reflection: {:?}",
            &leaks[..leaks.len().min(8)]
        );
        assert!(dark.is_empty(), "{name}: refracted pixels are black: {:?}", &dark[..dark.len().min(8)]);
    }
}

/// Fresnel reflectance of a smooth dielectric (unpolarised), cos_i on the incident side,
/// eta = n_i / n_t; 1 under total internal reflection.
fn fresnel(cos_i: f64, eta: f64) -> f64 {
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_s = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_p = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_s * r_s + r_p * r_p)
}

#[test]
fn glass_tir_in_a_furnace_shows_n_squared_times_the_room() {
    // glass_tir's ball and camera in a room of six inward-facing emitters (L_e = 1, black):
    // a ray from the eye meets the ball's surface at the same incidence at every bounce, so
    // the light the eye receives through the glass is n² L_e (1 − F) Σ_{k<d} F^k =
    // n² (1 − F^d) (radiance compressed into the denser medium; d the surface hits the
    // depth allows), 0 where F = 1 (trapped). Pass 2 splits both branches, so its pixels are
    // that sum exactly; the path tracer chooses by F, so its mean over the pixels is it.
    let base = small(load("glass_tir"));
    let ball_index = object_index(&base, "glass ball");
    let Shape::Sphere { center, radius } = base.objects[ball_index].shape else { panic!("the glass ball is a sphere") };
    let (c, r) = (dv(center), radius as f64);
    let mut s = base.clone();
    s.materials.push(Material { name: "furnace".into(), emission: Vec3::ONE, ior: 1.5, ..Default::default() });
    let furnace = s.materials.len() - 1;
    let q = |name: &str, origin: Vec3, u: Vec3, v: Vec3| Object {
        name: name.into(),
        material: furnace,
        shape: Shape::Quad { origin, edge_u: u, edge_v: v },
        source: None,
    };
    let (x, y, z, lo) = (Vec3::X * 8.0, Vec3::Y * 8.0, Vec3::Z * 8.0, Vec3::new(-4.0, -3.0, -4.0));
    let hi = lo + Vec3::splat(8.0);
    // Each u × v points into the room.
    s.objects = vec![
        base.objects[ball_index].clone(),
        q("floor", lo, z, x),
        q("ceiling", Vec3::new(lo.x, hi.y, lo.z), x, z),
        q("left", lo, y, z),
        q("right", Vec3::new(hi.x, lo.y, lo.z), z, y),
        q("front", lo, x, y),
        q("back", Vec3::new(lo.x, lo.y, hi.z), y, x),
    ];
    s.settings.spp = 4;
    let oracle = Oracle::new(&s);
    let n2 = 1.5f64 * 1.5;
    let depth = s.settings.max_depth as i32;
    // The pixels whose whole footprint is well away from the critical angle, with their F.
    let mut escaping = Vec::new();
    for row in 0..HEIGHT {
        for col in 0..WIDTH {
            let cosines: Vec<f64> = (0..9)
                .map(|k| {
                    let (o, d) =
                        oracle.camera_ray(col as f64 + (k % 3) as f64 * 0.5, row as f64 + (k / 3) as f64 * 0.5);
                    let sin = (o - c).cross(d).length() / r;
                    (1.0 - sin * sin).sqrt()
                })
                .collect();
            let f: Vec<f64> = cosines.iter().map(|&cos| fresnel(cos, 1.5)).collect();
            if f.iter().all(|&f| f < 0.3) {
                escaping.push(((row * WIDTH + col) as usize, f));
            }
        }
    }
    assert!(escaping.len() >= 200, "{} pixels see out of the ball", escaping.len());
    // Pass 2: every escaping pixel within the spread of its footprint's sum (F^d < 3e-4 here,
    // whichever way the depth is counted).
    let Some(whitted) = run("glass_tir in a furnace", &s, IndirectMode::Face) else { return };
    let mut worst = 0.0f64;
    for (i, f) in &escaping {
        let sums: Vec<f64> = f.iter().map(|&f| n2 * (1.0 - f.powi(depth))).collect();
        let (lo, hi) = sums.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let got = lum(whitted.pixels[*i]);
        let off = if got < lo {
            (lo - got) / lo
        } else if got > hi {
            (got - hi) / hi
        } else {
            0.0
        };
        worst = worst.max(off);
    }
    eprintln!(
        "glass_tir in a furnace, pass 2: {} escaping pixels, worst {worst:.2e} outside n²(1 − F^d)",
        escaping.len()
    );
    assert!(worst < 1e-4, "pass 2 through the glass is {worst:.2e} off n² (1 − F^d) L_e");
    // The path tracer: the mean over the escaping pixels (n² (1 − F^4096) = n² here).
    let Some(mut renderer) = common::renderer() else { return };
    let mut p = s.clone();
    p.settings.spp = 64;
    let path = render(&mut renderer, &p, &FrameOptions { method: Method::Path, ..Default::default() }).expect("render");
    common::assert_no_validation_messages();
    let values: Vec<f64> = escaping.iter().map(|(i, _)| lum(path.pixels[*i])).collect();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let sigma = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt();
    let error = sigma / (values.len() as f64).sqrt();
    eprintln!("glass_tir in a furnace, path tracer: mean {mean:.5} over the escaping pixels (want {n2}, standard error {error:.1e})");
    assert!((mean - n2).abs() < 4.0 * error + 1e-4 * n2, "the path tracer through the glass: {mean} against {n2}");
}

#[test]
fn nested_glass() {
    let scene = small(load("nested_glass"));
    let Some(_) = run("nested_glass", &scene, IndirectMode::Face) else { return };
    // An air bubble (relative ior 1/1.5) instead: also finite.
    let mut bubble = scene.clone();
    set_ior(&mut bubble, "inner_glass", 1.0 / 1.5);
    let Some(_) = run("nested_glass (bubble)", &bubble, IndirectMode::Face) else { return };
    // With a relative ior of 1 the inner ball is no interface at all: the image must be the
    // outer ball's alone (the inner crossings only use up two levels of the depth).
    let mut same = scene.clone();
    set_ior(&mut same, "inner_glass", 1.0);
    let mut outer_only = scene.clone();
    outer_only.objects.remove(object_index(&scene, "inner ball"));
    // The analytic estimator: no shadow-ray noise where the extra branches renumber the nodes.
    let Some(a) = run("nested_glass (inner ior 1)", &analytic(same), IndirectMode::None) else { return };
    let Some(b) = run("nested_glass (outer ball only)", &analytic(outer_only), IndirectMode::None) else { return };
    let (mean, p99) = flip(&a, &b);
    eprintln!("nested_glass: inner ball of relative ior 1 vs none: FLIP mean {mean:.5}, 99th percentile {p99:.5}");
    assert!(mean < 0.01, "an inner ball of relative ior 1 is visible (FLIP mean {mean})");
}

#[test]
fn slivers_render_like_quads() {
    let scene = analytic(small(load("slivers")));
    let Some(out) = run("slivers", &scene, IndirectMode::None) else { return };
    assert_oracle("slivers", &scene, &out, 4, 1, 0.02, 1e-6);
    // The same floor and wall as one quad each.
    let mut quads = scene.clone();
    for (name, shape) in [
        (
            "floor",
            Shape::Quad {
                origin: Vec3::new(-2.0, 0.0, -2.0),
                edge_u: Vec3::new(0.0, 0.0, 4.0),
                edge_v: Vec3::new(4.0, 0.0, 0.0),
            },
        ),
        (
            "back wall",
            Shape::Quad {
                origin: Vec3::new(-2.0, 0.0, 1.5),
                edge_u: Vec3::new(0.0, 2.5, 0.0),
                edge_v: Vec3::new(4.0, 0.0, 0.0),
            },
        ),
    ] {
        let i = object_index(&quads, name);
        quads.objects[i].shape = shape;
    }
    let Some(reference) = run("slivers (as quads)", &quads, IndirectMode::None) else { return };
    let holes: Vec<usize> =
        (0..out.pixels.len()).filter(|&i| lum(reference.pixels[i]) > 0.0 && lum(out.pixels[i]) == 0.0).collect();
    let (mean, p99) = flip(&out, &reference);
    eprintln!("slivers: {} holes; FLIP against quads mean {mean:.5}, 99th percentile {p99:.5}", holes.len());
    assert!(holes.is_empty(), "slivers: rays fall through the sliver triangles at pixels {holes:?}");
    assert!(mean < 0.005, "slivers: the sliver floor and wall differ from quads (FLIP mean {mean})");
    // And with the defaults (area estimator, indirect term): finite.
    let Some(_) = run("slivers (defaults)", &small(load("slivers")), IndirectMode::Face) else { return };
}

#[test]
fn far_from_origin_renders_like_at_the_origin() {
    let far = small(load("far_from_origin"));
    let mut near = far.clone();
    translate(&mut near, Vec3::splat(-1e5));
    let Some(a) = run("far_from_origin (at 1e5)", &far, IndirectMode::Face) else { return };
    let Some(b) = run("far_from_origin (at the origin)", &near, IndirectMode::Face) else { return };
    let (mean, p99) = flip(&a, &b);
    eprintln!("far_from_origin: FLIP between 1e5 and the origin: mean {mean:.5}, 99th percentile {p99:.5}");
    // The renderer moves a far scene to the origin by a whole-number shift of its centre
    // (src/scene/recentre.rs); the test's own translation is by exactly 1e5, so the two
    // differ by a small shift and need not be the same bits. Measured: FLIP mean 0.00017,
    // 99th percentile 0.0072 (a few shadow-ray decisions); the limits are 10x and 5x that.
    assert!(
        mean < 0.002,
        "far_from_origin: the scene at 1e5 renders unlike the scene at the origin (FLIP mean {mean})"
    );
    assert!(p99 < 0.04, "far_from_origin: some pixels at 1e5 differ from the origin's (FLIP 99th percentile {p99})");
}

#[test]
fn camera_inside_a_closed_box_sees_no_direct_light() {
    let scene = small(load("camera_inside"));
    // Decided: the box is closed and unlit inside. Direct light only: exactly black.
    let Some(direct) = run("camera_inside (direct only)", &scene, IndirectMode::None) else { return };
    let lit: Vec<(usize, f64)> = direct.pixels.iter().map(|&p| lum(p)).enumerate().filter(|&(_, v)| v != 0.0).collect();
    eprintln!(
        "camera_inside: {} of {} pixels lit by direct light: {:?}",
        lit.len(),
        direct.pixels.len(),
        &lit[..lit.len().min(8)]
    );
    assert!(lit.is_empty(), "camera_inside: light leaks into the closed box at {} pixels", lit.len());
    // The same, zoomed on an inner edge: the eye looks at the top edge of the box's +x wall
    // (fov 2 degrees, a pixel is 0.5 mm there), where a shadow ray from the wall towards
    // the lamp crosses the box's top within a fraction of a millimetre of its start.
    let mut zoomed = scene.clone();
    zoomed.camera.target = Vec3::new(0.5, 1.5, 0.1);
    zoomed.camera.fov_y_deg = 2.0;
    let Some(edge) = run("camera_inside (inner edge, direct only)", &zoomed, IndirectMode::None) else { return };
    let lit: Vec<(u32, u32, f64)> = edge
        .pixels
        .iter()
        .enumerate()
        .filter(|(_, p)| lum(**p) != 0.0)
        .map(|(i, p)| (i as u32 % WIDTH, i as u32 / WIDTH, lum(*p)))
        .collect();
    eprintln!(
        "camera_inside: zoomed on the inner edge, {} pixels lit by direct light: {:?}",
        lit.len(),
        &lit[..lit.len().min(8)]
    );
    assert!(
        lit.is_empty(),
        "camera_inside: light leaks into the closed box along its inner edge at {} pixels",
        lit.len()
    );
    // With the indirect term: no photon reaches the inside of the closed box, so every
    // face's inner side gets nothing: exactly black, as a path tracer sees it.
    let Some(full) = run("camera_inside", &scene, IndirectMode::Face) else { return };
    let lit = full.pixels.iter().filter(|&&p| lum(p) != 0.0).count();
    eprintln!("camera_inside: with the indirect term, {lit} pixels not black");
    assert_eq!(lit, 0, "the indirect component lights the inside of a closed unlit box");
    // The paper's global ambient does light it (its known weakness, kept as `paper`): a
    // uniform ρ · ambient / π.
    let Some(paper) = run("camera_inside (paper)", &scene, IndirectMode::Paper) else { return };
    let ambient = paper.stats.energy.as_ref().expect("pass 1 ran").paper.expect("R exists").ambient;
    let rho = scene.materials[scene.objects[object_index(&scene, "box")].material].diffuse.as_dvec3();
    let expected = (rho * DVec3::from_array(ambient)).dot(DVec3::ONE) / 3.0 / PI;
    let (min, max) =
        paper.pixels.iter().map(|&p| lum(p)).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    eprintln!("camera_inside: the paper's ambient, pixels in [{min:.6}, {max:.6}], rho * ambient / pi = {expected:.6}");
    assert!(
        expected > 0.0 && min >= expected * (1.0 - 1e-4) && max <= expected * (1.0 + 1e-4),
        "the paper's inside is not its uniform ambient"
    );
}

// ---------------------------------------------------------------------------------------
// Stability
// ---------------------------------------------------------------------------------------

#[test]
fn a_tiny_move_makes_a_tiny_change_and_runs_repeat_bit_for_bit() {
    let scene = small(load("box_on_floor"));
    let Some(a) = run("stability", &scene, IndirectMode::Face) else { return };
    let Some(again) = run("stability (again)", &scene, IndirectMode::Face) else { return };
    assert!(bits(&a.pixels) == bits(&again.pixels), "two renders of the same scene differ (flicker)");
    assert_eq!(a.stats.rays, again.stats.rays);

    // The scene is 4 m across: move the lamp, then the box, by 4e-4 (1e-4 of it).
    let step = 4e-4;
    let mut lamp_moved = scene.clone();
    let lamp = object_index(&scene, "lamp");
    if let Shape::Quad { origin, .. } = &mut lamp_moved.objects[lamp].shape {
        *origin += Vec3::new(step, 0.0, step);
    }
    let mut box_moved = scene.clone();
    let bx = object_index(&scene, "box");
    if let Shape::Box { min, max, .. } = &mut box_moved.objects[bx].shape {
        *min += Vec3::new(step, 0.0, 0.0);
        *max += Vec3::new(step, 0.0, 0.0);
    }
    for (what, moved) in [("lamp", lamp_moved), ("box", box_moved)] {
        let Some(b) = run(&format!("stability ({what} moved)"), &moved, IndirectMode::Face) else { return };
        let (mean, p99) = flip(&a, &b);
        eprintln!("stability: the {what} moved by {step}: FLIP mean {mean:.5}, 99th percentile {p99:.5}");
        assert!(mean < 0.01, "moving the {what} by {step} changed the image by FLIP mean {mean}");
    }
}

#[test]
fn tessellated_divider_lets_no_light_into_the_dark_half() {
    let mut scene = small(load("tessellated_divider"));
    // Closer than the scene's own view and finer than the suite's size, so that a patch
    // cell beside the slab is several pixels wide.
    scene.camera.eye = Vec3::new(0.7, 2.2, -1.4);
    scene.camera.target = Vec3::new(0.06, 0.0, 0.0);
    (scene.camera.width, scene.camera.height) = (96, 72);
    let slab = object_index(&scene, "divider/0");
    assert!(matches!(&scene.objects[slab].shape, Shape::Mesh { triangles, .. } if triangles.len() == 8576));
    // The oracle sees the slab as the box it is (8 576 triangles would make it slow).
    let mut proxy = scene.clone();
    proxy.objects[slab].shape =
        Shape::Box { min: Vec3::new(0.05, 0.0, -1.0), max: Vec3::new(0.07, 1.0, 1.0), rotate_y_deg: 0.0 };
    let floor = object_index(&scene, "floor");
    // Per pixel: the objects and points its 3 × 3 footprint sees (None: some point sees nothing).
    let footprint = |oracle: &Oracle, col: u32, row: u32| -> Option<Vec<(usize, DVec3)>> {
        let mut points = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                let (object, x, _) = oracle.see(col as f64 + i as f64 * 0.5, row as f64 + j as f64 * 0.5)?;
                points.push((object, x));
            }
        }
        Some(points)
    };
    // The scene's camera, right of the slab, sees its dark side and the dark floor beside it.
    let oracle = Oracle::new(&proxy);
    let Some(out) = run("tessellated_divider", &scene, IndirectMode::Patch) else { return };
    let (mut dark, mut dark_near, mut dark_slab, mut leaks) = (0, 0, 0, Vec::new());
    for row in 0..out.height {
        for col in 0..out.width {
            let Some(points) = footprint(&oracle, col, row) else { continue };
            let i = (row * out.width + col) as usize;
            // Right of the slab's +x face (x = 0.07, the face included): no light at all.
            if points.iter().all(|(_, x)| x.x >= 0.07 - 1e-9) {
                dark += 1;
                dark_near += points.iter().all(|(o, x)| *o == floor && x.x < 0.07 + 0.15) as usize;
                dark_slab += points.iter().all(|(o, _)| *o == slab) as usize;
                if lum(out.pixels[i]) != 0.0 {
                    leaks.push((col, row, points[4].1, lum(out.pixels[i])));
                }
            }
        }
    }
    // From as far left of the slab, the lit floor beside it: its indirect term (the render
    // less the direct light alone) next to the slab and away from it.
    let mut left = scene.clone();
    left.camera.eye.x = -left.camera.eye.x;
    let mut left_proxy = proxy.clone();
    left_proxy.camera = left.camera.clone();
    let oracle = Oracle::new(&left_proxy);
    let Some(lit) = run("tessellated_divider (from the left)", &left, IndirectMode::Patch) else { return };
    let Some(direct) = run("tessellated_divider (from the left, direct only)", &left, IndirectMode::None) else {
        return;
    };
    let (mut near_lit, mut far_lit) = (Vec::new(), Vec::new());
    for row in 0..lit.height {
        for col in 0..lit.width {
            let Some(points) = footprint(&oracle, col, row) else { continue };
            let i = (row * lit.width + col) as usize;
            if points.iter().all(|(o, _)| *o == floor) {
                let indirect = lum(lit.pixels[i]) - lum(direct.pixels[i]);
                if points.iter().all(|(_, x)| x.x < 0.05 && x.x > 0.05 - 0.15) {
                    near_lit.push(indirect);
                } else if points.iter().all(|(_, x)| x.x < -0.3 && x.x > -0.6) {
                    far_lit.push(indirect);
                }
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    eprintln!(
        "tessellated_divider: {dark} pixels in the dark half ({dark_near} of its floor within a patch cell of the \
         slab, {dark_slab} on the slab's dark side), {} lit; indirect on the lit floor {:.4} next to the slab \
         ({} pixels), {:.4} away from it ({} pixels)",
        leaks.len(),
        mean(&near_lit),
        near_lit.len(),
        mean(&far_lit),
        far_lit.len()
    );
    for (col, row, x, v) in leaks.iter().take(12) {
        eprintln!("  pixel ({col}, {row}) at {x:.3}: {v:.5}");
    }
    assert!(dark >= 1000 && dark_near >= 40 && dark_slab >= 40, "the oracle decided too few pixels where it matters");
    assert!(leaks.is_empty(), "{} pixels of the dark half show light through the slab", leaks.len());
    // The links must not cost the lit side its term: next to the slab (lit by the lamp
    // and by the slab's own lit face) it is no weaker than away from it.
    assert!(near_lit.len() >= 20 && far_lit.len() >= 20, "too few lit floor pixels");
    assert!(mean(&near_lit) >= mean(&far_lit), "the indirect term next to the slab is lost");
}
