//! `face`'s indirect component, per face and side, against an independent estimator: an
//! f64 CPU gatherer over the scene's primitives (brute-force intersection, no BVH, no GPU
//! code): at points spread uniformly over a face side, the irradiance of light that has
//! bounced at least once, by cosine-sampled paths with next-event estimation on the
//! emitters. The photons shoot from the lights; this gathers at the receivers, so the two
//! share no estimator. Each photon figure is the mean of 16 pass-1 seeds; the comparison,
//! in each channel on its own, is Welch's t from the standard errors of both (measured,
//! printed) and nothing else. (Measured with
//! 200 000 points a face and 16 seeds: every Cornell box face within 0.5 % of the gatherer.
//! This test also found that a power-iteration tail after 4 flights put faces 3-7 % off:
//! the photons now go on by Russian roulette.)

mod common;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use glam::{DVec3, Vec3};
use radioray::bvh::reference::{any_hit_brute_force, closest_hit_brute_force, offset_ray_origin, primitive_normal};
use radioray::gpu::layout::GpuPrimitive;
use radioray::radiosity::RadiositySettings;
use radioray::render::frame::FrameOptions;
use radioray::render::Session;
use radioray::resident::arrays::SceneArrays;
use radioray::scene::{self, Scene};

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

struct Light {
    triangles: Vec<[DVec3; 3]>,
    area: f64,
    normal: DVec3,
    radiance: DVec3,
}

struct Gatherer<'a> {
    arrays: &'a SceneArrays,
    lights: Vec<Light>,
}

fn d(v: [f32; 4]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

fn fan(polygon: &[DVec3]) -> Vec<[DVec3; 3]> {
    (1..polygon.len() - 1).map(|i| [polygon[0], polygon[i], polygon[i + 1]]).collect()
}

fn tri_area(t: &[DVec3; 3]) -> f64 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
}

/// A uniform point of a fan of triangles.
fn sample_fan(triangles: &[[DVec3; 3]], rng: &mut SmallRng) -> DVec3 {
    let total: f64 = triangles.iter().map(tri_area).sum();
    let mut pick = rng.gen::<f64>() * total;
    for t in triangles {
        let a = tri_area(t);
        if pick < a || std::ptr::eq(t, triangles.last().unwrap()) {
            let (u, v) = (rng.gen::<f64>().sqrt(), rng.gen::<f64>());
            return (1.0 - u) * t[0] + u * (1.0 - v) * t[1] + u * v * t[2];
        }
        pick -= a;
    }
    triangles[0][0]
}

fn cosine(n: DVec3, rng: &mut SmallRng) -> DVec3 {
    let (u1, u2) = (rng.gen::<f64>(), rng.gen::<f64>());
    let r = u1.sqrt();
    let phi = 2.0 * std::f64::consts::PI * u2;
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    (r * phi.cos() * t + r * phi.sin() * b + (1.0 - u1).max(0.0).sqrt() * n).normalize()
}

impl<'a> Gatherer<'a> {
    fn new(arrays: &'a SceneArrays) -> Gatherer<'a> {
        let lights = arrays
            .faces
            .iter()
            .filter(|f| arrays.materials[f.material as usize].emission[..3].iter().any(|&e| e > 0.0))
            .map(|f| {
                let polygon: Vec<DVec3> = f.polygon.iter().map(|v| v.as_dvec3()).collect();
                assert!(polygon.len() >= 3, "the test's emitters are planar");
                let triangles = fan(&polygon);
                let normal = (polygon[1] - polygon[0]).cross(polygon[2] - polygon[0]).normalize();
                Light {
                    area: triangles.iter().map(tri_area).sum(),
                    triangles,
                    normal,
                    radiance: d(arrays.materials[f.material as usize].emission),
                }
            })
            .collect();
        for m in &arrays.materials {
            assert!(
                m.mirror[..3].iter().chain(&m.transmission[..3]).all(|&k| k == 0.0),
                "the gatherer handles diffuse only"
            );
        }
        Gatherer { arrays, lights }
    }

    fn prims(&self) -> &[GpuPrimitive] {
        &self.arrays.primitives
    }

    /// Irradiance at y (normal n, the side light arrives on) straight from the emitters.
    fn direct(&self, y: DVec3, n: DVec3, rng: &mut SmallRng) -> DVec3 {
        let mut e = DVec3::ZERO;
        for l in &self.lights {
            let z = sample_fan(&l.triangles, rng);
            let w = z - y;
            let r2 = w.length_squared();
            let w = w / r2.sqrt();
            let (cos_y, cos_l) = (n.dot(w), -l.normal.dot(w));
            if cos_y <= 0.0 || cos_l <= 0.0 {
                continue;
            }
            let origin = offset_ray_origin(y.as_vec3(), n.as_vec3());
            let end = offset_ray_origin(z.as_vec3(), l.normal.as_vec3());
            if !any_hit_brute_force(self.prims(), origin, end) {
                e += l.radiance * cos_y * cos_l / r2 * l.area;
            }
        }
        e
    }

    /// One sample of the irradiance at x (normal n) of light that bounced at least once:
    /// Σ_k (ρ_1 ⋯ ρ_k) E_direct(y_k) along a cosine-sampled path, Russian roulette after 3.
    fn indirect_sample(&self, x: DVec3, n: DVec3, rng: &mut SmallRng) -> DVec3 {
        let (mut origin, mut normal) = (x, n);
        let mut throughput = DVec3::ONE;
        let mut sum = DVec3::ZERO;
        for depth in 0..10_000 {
            let dir = cosine(normal, rng);
            let o = offset_ray_origin(origin.as_vec3(), normal.as_vec3());
            let Some((t, i)) = closest_hit_brute_force(self.prims(), o, dir.as_vec3(), f32::MAX) else { break };
            let p = &self.prims()[i];
            let y = o.as_dvec3() + t as f64 * dir;
            let n_geo = primitive_normal(p, y.as_vec3()).as_dvec3();
            let n_y = if n_geo.dot(dir) < 0.0 { n_geo } else { -n_geo };
            throughput *= d(self.arrays.materials[p.material as usize].albedo);
            sum += throughput * self.direct(y, n_y, rng);
            if depth >= 3 {
                let keep = throughput.max_element().min(0.95);
                if rng.gen::<f64>() >= keep {
                    break;
                }
                throughput /= keep;
            }
            (origin, normal) = (y, n_y);
        }
        sum
    }

    /// (mean, standard error) of the indirect irradiance over one side of a planar face: one
    /// path from each of `points` uniform points (several paths from one point would share
    /// its place on the face and make the error estimate too small).
    fn face_side(&self, face: usize, side: usize, points: usize, rng: &mut SmallRng) -> (DVec3, DVec3) {
        let polygon: Vec<DVec3> = self.arrays.faces[face].polygon.iter().map(|v| v.as_dvec3()).collect();
        let triangles = fan(&polygon);
        let front = (polygon[1] - polygon[0]).cross(polygon[2] - polygon[0]).normalize();
        let n = if side == 0 { front } else { -front };
        let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
        for _ in 0..points {
            let x = sample_fan(&triangles, rng);
            let s = self.indirect_sample(x, n, rng);
            sum += s;
            sum2 += s * s;
        }
        mean_and_error(sum, sum2, points)
    }
}

/// A patch's front-side irradiance over the runs' seeds: (mean, its standard error).
fn front_over_seeds(runs: &[radioray::radiosity::pass1::Pass1Result], patch: u32) -> (DVec3, DVec3) {
    let r = runs.len() as f64;
    let values: Vec<DVec3> = runs
        .iter()
        .map(|run| {
            let v = run.patch_indirect[2 * patch as usize].power_area;
            d(v) / v[3] as f64
        })
        .collect();
    let mean = values.iter().sum::<DVec3>() / r;
    let var = values.iter().map(|v| (*v - mean) * (*v - mean)).sum::<DVec3>() / (r - 1.0);
    (mean, (var / r).powf(0.5))
}

/// (mean, standard error) of `count` samples from their sum and sum of squares.
fn mean_and_error(sum: DVec3, sum2: DVec3, count: usize) -> (DVec3, DVec3) {
    let n = count as f64;
    let mean = sum / n;
    let var = (sum2 / n - mean * mean).max(DVec3::ZERO) * n / (n - 1.0);
    (mean, (var / n).powf(0.5))
}

/// Pass-1 seeds per scene: the photons' standard error comes from their spread over these,
/// with SEEDS − 1 degrees of freedom.
const SEEDS: u32 = 16;
/// Family-wise false-alarm rate of the comparisons, split evenly (Bonferroni) over the
/// file's 3 scenes compared and, in each, its face sides and their 3 channels.
const ALPHA: f64 = 0.01;
const SCENES: f64 = 3.0;
const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// Pass 1 of `scene` at seeds 0 .. SEEDS with `photons` photons, and the scene's arrays.
/// Pass 1 of `scene` at SEEDS seeds with `photons` photons; `smooth`: the patches smoothed
/// for their noise (the default) or as the photons binned them.
fn pass1_runs(
    scene: &Scene,
    photons: u32,
    smooth: bool,
) -> Option<(SceneArrays, Vec<radioray::radiosity::pass1::Pass1Result>)> {
    let mut runs = Vec::new();
    let mut arrays = None;
    for seed in 0..SEEDS {
        let mut s = scene.clone();
        s.settings.seed = seed;
        let mut renderer = common::renderer()?;
        let radiosity = RadiositySettings { photons, smooth_patches: smooth, ..Default::default() };
        let options = FrameOptions { radiosity, ..Default::default() };
        let mut session = Session::new(&mut *renderer, &s).expect("prepare");
        session.solve(&s.camera, &s.settings, &options).expect("solve");
        common::assert_no_validation_messages();
        runs.push(session.pass1().expect("pass 1 ran").clone());
        arrays = Some(session.arrays().clone());
    }
    Some((arrays?, runs))
}

/// Per face and side, the photons' indirect irradiance: (mean over SEEDS seeds, its
/// standard error).
fn photon_faces(scene: &Scene) -> Option<(SceneArrays, Vec<[(DVec3, DVec3); 2]>)> {
    // A quarter of the default photons a seed: SEEDS seeds cost what 4 seeds of the
    // default did (rho_098's pass 1 is most of this binary's time), and their mean has
    // the same standard error. (Measured: 16 seeds of each agree on every face of the
    // Cornell box and box_on_floor within 1.8 standard errors of their difference, of
    // rho_098 within 2.7.)
    let (arrays, results) = pass1_runs(scene, RadiositySettings::default().photons / 4, true)?;
    let runs: Vec<_> = results.into_iter().map(|r| r.indirect).collect();
    let r = SEEDS as f64;
    let faces = (0..arrays.faces.len())
        .map(|f| {
            std::array::from_fn(|side| {
                let values: Vec<DVec3> = runs.iter().map(|run| d(run[f].total[side])).collect();
                let mean = values.iter().sum::<DVec3>() / r;
                let var = values.iter().map(|v| (*v - mean) * (*v - mean)).sum::<DVec3>() / (r - 1.0);
                (mean, (var / r).powf(0.5))
            })
        })
        .collect();
    Some((arrays, faces))
}

/// One face side's indirect irradiance by the photons and by the gatherer, each a (mean,
/// standard error) per channel.
#[derive(Clone)]
struct FaceSide {
    face: usize,
    side: usize,
    object: String,
    photons: (DVec3, DVec3),
    gatherer: (DVec3, DVec3),
    /// The gatherer's paths (one a point).
    points: usize,
}

/// Every planar, non-emitting face side of the scene, by the photons and by the gatherer
/// with `points` points a side. Made once per process for each scene (`name`): the check
/// and the planted-defect test judge the same figures (both are deterministic, so a second
/// run would only cost time). None when the GPU tests are skipped.
fn compared(name: &str, scene: &Scene, points: usize) -> Option<Arc<Vec<FaceSide>>> {
    // Always taken before the renderer, so the two locks cannot deadlock.
    static DONE: Mutex<BTreeMap<String, Arc<Vec<FaceSide>>>> = Mutex::new(BTreeMap::new());
    let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(sides) = done.get(name) {
        return Some(sides.clone());
    }
    let (arrays, photons) = photon_faces(scene)?;
    let gatherer = Gatherer::new(&arrays);
    let mut rng = SmallRng::seed_from_u64(7);
    let mut sides = Vec::new();
    for (face, f) in arrays.faces.iter().enumerate() {
        if f.polygon.is_empty() || arrays.materials[f.material as usize].emission[..3].iter().any(|&e| e > 0.0) {
            continue;
        }
        for side in 0..2 {
            sides.push(FaceSide {
                face,
                side,
                object: scene.objects[f.object as usize].name.clone(),
                photons: photons[face][side],
                gatherer: gatherer.face_side(face, side, points, &mut rng),
                points,
            });
        }
    }
    let sides = Arc::new(sides);
    done.insert(name.into(), sides.clone());
    Some(sides)
}

/// Two-sided p of the photons' and the gatherer's means in channel `c` being equal: Welch's
/// t, its degrees of freedom from both standard errors (SEEDS − 1 for the photons, a point
/// less than the points for the gatherer).
fn welch_p(side: &FaceSide, c: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let ((gpu, gpu_err), (cpu, cpu_err)) = (side.photons, side.gatherer);
    let (a, b) = (gpu_err[c].powi(2), cpu_err[c].powi(2));
    let difference = (gpu[c] - cpu[c]).abs();
    if a + b == 0.0 {
        return if difference == 0.0 { 1.0 } else { 0.0 };
    }
    let dof = (a + b).powi(2) / (a * a / (SEEDS as f64 - 1.0) + b * b / (side.points as f64 - 1.0));
    let t = StudentsT::new(0.0, 1.0, dof).unwrap();
    2.0 * (1.0 - t.cdf(difference / (a + b).sqrt()))
}

/// Judges every face side in each channel: the photons' mean against the gatherer's, from
/// both standard errors (measured, printed) and nothing else. Ok: what was measured.
fn faces_verdict(name: &str, sides: &[FaceSide]) -> Result<String, String> {
    let alpha = ALPHA / SCENES / (sides.len() * 3) as f64;
    let (mut measured, mut failures) = (Vec::new(), Vec::new());
    let rgb = |v: DVec3| format!("{:.5} {:.5} {:.5}", v.x, v.y, v.z);
    for s in sides {
        let what = format!("{name}: face {} ({}) side {}", s.face, s.object, s.side);
        let p: [f64; 3] = std::array::from_fn(|c| welch_p(s, c));
        measured.push(format!(
            "{what}: photons {} ± {}, gatherer {} ± {} (rgb, W/m²), p {:.1e} {:.1e} {:.1e}",
            rgb(s.photons.0),
            rgb(s.photons.1),
            rgb(s.gatherer.0),
            rgb(s.gatherer.1),
            p[0],
            p[1],
            p[2]
        ));
        // Sides no light reaches are 0 for both, up to what slips through the f32
        // cracks at the edges of separate meshes (measured inside the Cornell box's
        // blocks: 2e-5 W/m², against 0.1-0.4 outside), which the error bars cover.
        for c in 0..3 {
            if !(p[c] >= alpha) {
                failures.push(format!(
                    "{what}, {}: photons {} vs gatherer {}, p = {:.1e} < {alpha:.1e}",
                    CHANNELS[c], s.photons.0[c], s.gatherer.0[c], p[c]
                ));
            }
        }
    }
    if sides.len() < 4 {
        failures.push(format!("{name}: {} face sides checked", sides.len()));
    }
    if failures.is_empty() {
        Ok(measured.join("\n"))
    } else {
        Err(format!("{}\n{}", measured.join("\n"), failures.join("\n")))
    }
}

/// Every planar face side of the scene with the gatherer against the photons.
fn check(name: &str, scene: &Scene, points: usize) {
    let Some(sides) = compared(name, scene, points) else { return };
    match faces_verdict(name, &sides) {
        Ok(measured) => eprintln!("{measured}"),
        Err(failure) => panic!("{failure}"),
    }
}

fn stress(name: &str) -> Scene {
    let scene = scene::load_scene(&common::repo_path(&format!("scenes/stress/{name}.toml"))).expect("scene");
    scene::validate(&scene).expect("valid");
    scene
}

#[test]
fn an_open_box_the_cornell_box() {
    // Open at the front: light escapes, which the paper's energy factor ignores.
    check("cornell", &scene::cornell_box(), 20_000);
}

#[test]
fn a_box_standing_on_a_floor() {
    check("box_on_floor", &stress("box_on_floor"), 20_000);
}

#[test]
fn a_closed_room_that_reflects_98_percent() {
    // Paths run about 25 bounces here (Russian roulette); fewer of them. The lamp is white
    // in the scene file; tinted here so that the three channels have different answers.
    let mut scene = stress("rho_098");
    let lamp = scene.materials.iter_mut().find(|m| m.name == "lamp").expect("lamp");
    lamp.emission *= Vec3::new(1.0, 0.7, 0.4);
    check("rho_098", &scene, 4_000);
}

#[test]
fn the_inside_of_a_closed_unlit_box_is_exactly_black() {
    let scene = stress("camera_inside");
    let Some((arrays, photons)) = photon_faces(&scene) else { return };
    let bx = scene.objects.iter().position(|o| o.name == "box").expect("box");
    let mut inner = 0;
    for face in (0..arrays.faces.len()).filter(|&f| arrays.faces[f].object as usize == bx) {
        // The box's faces point outwards: their back side (1) is the inside.
        assert_eq!(photons[face][1].0, DVec3::ZERO, "inner side of box face {face} got indirect light");
        assert!(
            photons[face][0].0.min_element() > 0.0,
            "outer side of box face {face} got none in some channel: the test would show nothing"
        );
        inner += 1;
    }
    assert_eq!(inner, 6);
}

#[test]
fn faces_verdict_rejects_a_planted_defect() {
    // The Cornell box's figures as measured, and with the photons' value in one channel off
    // by 8 % on every face. The gatherer's 20 000 points a side make its standard error
    // ~1 % of a face's value, and the bound ~4.2 of the two errors together (measured: one
    // channel 6 % off fails 4 to 9 face sides in each channel, 5 % 0 to 6, 3 % at most
    // one), so 8 % is found with room to spare; 2 % would pass. Red and blue swapped (a
    // channel read from the wrong place) fails too.
    let Some(sides) = compared("cornell", &scene::cornell_box(), 20_000) else { return };
    faces_verdict("cornell", &sides).expect("the Cornell box as measured");
    let planted = |defect: &dyn Fn(DVec3) -> DVec3| -> Vec<FaceSide> {
        sides
            .iter()
            .map(|s| {
                let mut s = s.clone();
                s.photons = (defect(s.photons.0), defect(s.photons.1));
                s
            })
            .collect()
    };
    for c in 0..3 {
        for scale in [1.08f64, 0.92] {
            let verdict = faces_verdict(
                "cornell",
                &planted(&|mut v: DVec3| {
                    v[c] *= scale;
                    v
                }),
            );
            assert!(verdict.is_err(), "the photons' {} × {scale} passed:\n{}", CHANNELS[c], verdict.unwrap());
        }
    }
    let verdict = faces_verdict("cornell", &planted(&|v: DVec3| DVec3::new(v.z, v.y, v.x)));
    assert!(verdict.is_err(), "red and blue swapped passed:\n{}", verdict.unwrap());
}

/// One patch side of the Cornell box by the photons (mean over SEEDS seeds, standard
/// error) and the gatherer's mean over uniform points of the patch.
struct PatchSide {
    what: String,
    photons: (DVec3, DVec3),
    /// Each seed's photon figure.
    runs: Vec<DVec3>,
    gatherer: (DVec3, DVec3),
    points: usize,
}

/// The Cornell box's patches (`--indirect patch`, the default budget), by the photons over
/// SEEDS seeds and by the gatherer at `points` uniform points of each of a face's corner
/// cells and its middle one, on the front side of every wall, the floor and the ceiling.
/// Also checks that every face's patches hold exactly its power: the same deposits,
/// binned twice. The second list reads each photon figure from the cell mirrored along u
/// (a planted defect: a grid read the wrong way round). `smooth` as in [`pass1_runs`].
fn patch_sides(points: usize, smooth: bool) -> Option<(Vec<PatchSide>, Vec<PatchSide>)> {
    let scene = scene::cornell_box();
    let (arrays, runs) = pass1_runs(&scene, RadiositySettings::default().photons, smooth)?;
    let layout = &runs[0].patches;
    for run in &runs {
        for (face, g) in layout.grids.iter().enumerate() {
            for side in 0..2 {
                let power: DVec3 = (g.first_patch..g.first_patch + g.cells_u * g.cells_v)
                    .map(|p| d(run.patch_indirect[2 * p as usize + side].power_area))
                    .sum();
                let face_power = d(run.indirect[face].total[side]) * arrays.faces[face].area as f64;
                let off = (power - face_power).abs().max_element();
                assert!(
                    off <= 1e-5 * face_power.max_element() + 1e-9,
                    "face {face} side {side}: its patches hold {power}, the face {face_power}"
                );
            }
        }
    }
    let gatherer = Gatherer::new(&arrays);
    let mut rng = SmallRng::seed_from_u64(11);
    let (mut out, mut mirrored) = (Vec::new(), Vec::new());
    for (face, f) in arrays.faces.iter().enumerate() {
        let g = layout.grids[face];
        let object = &scene.objects[f.object as usize].name;
        if g.cells_u * g.cells_v < 4 || f.polygon.is_empty() || f.object as usize >= 5 {
            continue; // the five room faces, whose front sides see the light
        }
        let polygon: Vec<DVec3> = f.polygon.iter().map(|v| v.as_dvec3()).collect();
        let triangles = fan(&polygon);
        let n = (polygon[1] - polygon[0]).cross(polygon[2] - polygon[0]).normalize();
        let (nu, nv) = (g.cells_u, g.cells_v);
        let full = f.area / (nu * nv) as f32;
        for (i, j) in [(0, 0), (nu - 1, 0), (0, nv - 1), (nu - 1, nv - 1), (nu / 2, nv / 2)] {
            let patch = g.first_patch + j * nu + i;
            // A corner of the grid the (not quite rectangular) polygon leaves mostly empty
            // is left out: few points would land there.
            if layout.areas[patch as usize] < 0.5 * full
                || layout.areas[(g.first_patch + j * nu + nu - 1 - i) as usize] < 0.5 * full
            {
                continue;
            }
            let photons = |read: u32| front_over_seeds(&runs, read);
            let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
            for _ in 0..points {
                let x = loop {
                    let x = sample_fan(&triangles, &mut rng);
                    if layout.patch_at(face, x.as_vec3()) == patch {
                        break x;
                    }
                };
                let s = gatherer.indirect_sample(x, n, &mut rng);
                sum += s;
                sum2 += s * s;
            }
            let what = format!("face {face} ({object}) cell ({i}, {j}) of {nu} x {nv}");
            let gathered = mean_and_error(sum, sum2, points);
            let each = |p: u32| -> Vec<DVec3> {
                runs.iter()
                    .map(|r| {
                        d(r.patch_indirect[2 * p as usize].power_area)
                            / r.patch_indirect[2 * p as usize].power_area[3] as f64
                    })
                    .collect()
            };
            out.push(PatchSide {
                what: what.clone(),
                photons: photons(patch),
                runs: each(patch),
                gatherer: gathered,
                points,
            });
            let mirror = g.first_patch + j * nu + (nu - 1 - i);
            mirrored.push(PatchSide { what, photons: photons(mirror), runs: each(mirror), gatherer: gathered, points });
        }
    }
    Some((out, mirrored))
}

/// Every patch side in each channel by Welch's t, as `faces_verdict` judges the faces.
fn patches_verdict(sides: &[PatchSide], min_lit: usize) -> Result<String, String> {
    let alpha = ALPHA / (sides.len() * 3) as f64;
    let (mut measured, mut failures, mut lit) = (Vec::new(), Vec::new(), 0);
    for s in sides {
        let side = FaceSide {
            face: 0,
            side: 0,
            object: String::new(),
            photons: s.photons,
            gatherer: s.gatherer,
            points: s.points,
        };
        let p: [f64; 3] = std::array::from_fn(|c| welch_p(&side, c));
        measured.push(format!(
            "{}: photons {:.4} {:.4} {:.4} ± {:.1} %, gatherer {:.4} {:.4} {:.4} ± {:.1} %, p {:.1e} {:.1e} {:.1e}",
            s.what,
            s.photons.0.x,
            s.photons.0.y,
            s.photons.0.z,
            100.0 * s.photons.1.y / s.photons.0.y,
            s.gatherer.0.x,
            s.gatherer.0.y,
            s.gatherer.0.z,
            100.0 * s.gatherer.1.y / s.gatherer.0.y,
            p[0],
            p[1],
            p[2]
        ));
        // The ceiling behind the lamp is dark for both; the check needs lit patches.
        if s.gatherer.0.min_element() > 0.0 {
            lit += 1;
        }
        for c in 0..3 {
            if !(p[c] >= alpha) {
                failures.push(format!("{}, {}: p = {:.1e} < {alpha:.1e}", s.what, CHANNELS[c], p[c]));
            }
        }
    }
    if lit < min_lit {
        failures.push(format!("{lit} lit patch sides checked"));
    }
    if failures.is_empty() {
        Ok(measured.join("\n"))
    } else {
        Err(format!("{}\n{}", measured.join("\n"), failures.join("\n")))
    }
}

/// The photons' binning per cell, unsmoothed: unbiased against the gatherer cell by cell.
#[test]
fn the_cornell_box_patches_agree_with_the_gatherer_and_hold_their_faces_power() {
    let Some((sides, mirrored)) = patch_sides(4_000, false) else { return };
    match patches_verdict(&sides, 20) {
        Ok(measured) => eprintln!("{measured}"),
        Err(failure) => panic!("{failure}"),
    }
    // Planted: each figure read from the cell mirrored along u (the floor's corner by the
    // red wall against the one by the green wall).
    let verdict = patches_verdict(&mirrored, 20);
    assert!(verdict.is_err(), "patches read mirrored passed:\n{}", verdict.unwrap());
}

/// The smoothing (patch_smoothing.rs) against the same gatherer: a single pass 1's cells
/// are closer to the truth smoothed than as binned, bias included, even at the cells
/// checked here, the corners and middles of the faces, where a smoother's bias is largest
/// (RMS relative error over them, each seed alone, the gatherer's own 1 000-point noise in
/// both; measured 0.148 binned, 0.121 smoothed). Its faces keep their power (the check
/// inside `patch_sides`).
#[test]
fn smoothed_cells_are_closer_to_the_gatherer_than_binned_ones() {
    let (Some((binned, _)), Some((smoothed, _))) = (patch_sides(1_000, false), patch_sides(1_000, true)) else {
        return;
    };
    let rms = |sides: &[PatchSide]| {
        let (mut sum, mut n) = (0.0, 0);
        for s in sides.iter().filter(|s| s.gatherer.0.min_element() > 0.0) {
            for r in &s.runs {
                sum += ((*r - s.gatherer.0) / s.gatherer.0).length_squared() / 3.0;
                n += 1;
            }
        }
        (sum / n as f64).sqrt()
    };
    let (b, m) = (rms(&binned), rms(&smoothed));
    eprintln!("RMS relative error of one pass 1's cells against the gatherer: binned {b:.3}, smoothed {m:.3}");
    assert!(m < 0.9 * b, "smoothing did not bring the cells closer to the truth: {b:.3} -> {m:.3}");
}

#[test]
fn a_spheres_patches_follow_its_map_and_agree_with_the_gatherer() {
    // A white ball floating in the Cornell box: its face is cut on the sphere's equal-area
    // map (patches.glsl, curved_coordinates: u the longitude about y from +x, v the height).
    // Cells at its bottom, equator and top, each on both sides of it, by the photons over
    // SEEDS seeds against the gatherer at points of that cell found by the same map.
    let mut scene = scene::cornell_box();
    let white = scene.objects[0].material;
    let (centre, radius) = (Vec3::new(278.0, 330.0, 279.0), 90.0f32);
    scene.objects.push(scene::Object {
        name: "ball".into(),
        material: white,
        shape: scene::Shape::Sphere { center: centre, radius },
        source: None,
    });
    let Some((arrays, runs)) = pass1_runs(&scene, RadiositySettings::default().photons, true) else { return };
    let layout = &runs[0].patches;
    let face = arrays.primitives.iter().find(|p| p.kind == radioray::gpu::layout::kind::SPHERE).expect("ball").face;
    let g = layout.grids[face as usize];
    let (nu, nv) = (g.cells_u, g.cells_v);
    assert!(nu >= 8 && nv >= 3, "the ball is cut into {nu} x {nv} cells");
    let area = arrays.faces[face as usize].area as f64;
    let cells = &layout.areas[g.first_patch as usize..(g.first_patch + nu * nv) as usize];
    assert!(cells.iter().all(|&a| (a as f64 - area / (nu * nv) as f64).abs() < 1e-6 * area), "equal areas");
    let gatherer = Gatherer::new(&arrays);
    let mut rng = SmallRng::seed_from_u64(5);
    let photons = |patch: u32| front_over_seeds(&runs, patch);
    let points = 3_000;
    let (mut sides, mut mirrored) = (Vec::new(), Vec::new());
    for j in [0, nv / 2, nv - 1] {
        for i in [0, nu / 4, nu / 2, 3 * nu / 4] {
            let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
            for _ in 0..points {
                // Uniform on the cell: uniform in (u, v) on an equal-area map.
                let u = (i as f64 + rng.gen::<f64>()) / nu as f64;
                let v = (j as f64 + rng.gen::<f64>()) / nv as f64;
                let (y, phi) = (2.0 * v - 1.0, std::f64::consts::TAU * (u - 0.5));
                let s = (1.0 - y * y).max(0.0).sqrt();
                let n = DVec3::new(s * phi.cos(), y, s * phi.sin());
                let x = centre.as_dvec3() + radius as f64 * n;
                let e = gatherer.indirect_sample(x, n, &mut rng);
                sum += e;
                sum2 += e * e;
            }
            let gathered = mean_and_error(sum, sum2, points);
            let what = format!("ball cell ({i}, {j}) of {nu} x {nv}");
            sides.push(PatchSide {
                what: what.clone(),
                photons: photons(g.first_patch + j * nu + i),
                runs: Vec::new(),
                gatherer: gathered,
                points,
            });
            // Planted: read upside down (the bottom, lit by the floor, against the top).
            let flipped = g.first_patch + (nv - 1 - j) * nu + i;
            mirrored.push(PatchSide { what, photons: photons(flipped), runs: Vec::new(), gatherer: gathered, points });
        }
    }
    match patches_verdict(&sides, 12) {
        Ok(measured) => eprintln!("{measured}"),
        Err(failure) => panic!("{failure}"),
    }
    let verdict = patches_verdict(&mirrored, 12);
    assert!(verdict.is_err(), "the ball's patches read upside down passed:\n{}", verdict.unwrap());
}

/// The built-in Cornell box with a bumpy ball of 2·(n − 1)·n triangles (an n × n latitude–
/// longitude grid, radius 62 mm, 4 % bumps) floating 10 mm over the floor by the red wall:
/// a tessellated mesh, as glTF models are, for mesh clustering (src/resident/clusters.rs).
fn cornell_with_a_bumpy_ball(n: usize, source: Option<bool>) -> Scene {
    let mut scene = scene::cornell_box();
    let centre = Vec3::new(400.0, 75.0, 140.0);
    let mut vertices = Vec::with_capacity(n * n);
    for i in 0..n {
        let theta = std::f32::consts::PI * (i as f32 + 0.5) / n as f32;
        for j in 0..n {
            let phi = std::f32::consts::TAU * j as f32 / n as f32;
            let r = 62.0 * (1.0 + 0.04 * (9.0 * theta).sin() * (9.0 * phi).sin());
            vertices.push(centre + r * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()));
        }
    }
    let mut triangles = Vec::new();
    for i in 0..n - 1 {
        for j in 0..n {
            let at = |i: usize, j: usize| (i * n + j % n) as u32;
            triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            triangles.push([at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    let white = scene.materials.iter().position(|m| m.name == "white").expect("white");
    scene.objects.push(scene::Object {
        name: "ball".into(),
        material: white,
        shape: scene::Shape::Mesh { vertices, triangles, uvs: Vec::new() },
        source,
    });
    scene::validate(&scene).expect("valid");
    scene
}

#[test]
fn a_tessellated_ball_is_clustered_into_few_faces_that_keep_its_area() {
    let cornell = radioray::resident::arrays::scene_arrays(&scene::cornell_box());
    let scene = cornell_with_a_bumpy_ball(60, None);
    let arrays = radioray::resident::arrays::scene_arrays(&scene);
    let ball = scene.objects.len() as u32 - 1;
    let prims: Vec<&GpuPrimitive> = arrays.primitives.iter().filter(|p| p.object == ball).collect();
    let faces: Vec<usize> = (0..arrays.faces.len()).filter(|&f| arrays.faces[f].object == ball).collect();
    assert_eq!(prims.len(), 2 * 59 * 60);
    assert!(
        (100..=prims.len() / 3).contains(&faces.len()),
        "{} triangles in {} faces: clustering did not merge them",
        prims.len(),
        faces.len()
    );
    assert_eq!(arrays.faces.len() - faces.len(), cornell.faces.len(), "the box's faces are left as they are");
    let triangle_area: f64 = prims.iter().map(|p| 0.5 * d(p.p1).cross(d(p.p2)).length()).sum();
    let face_area: f64 = faces.iter().map(|&f| arrays.faces[f].area as f64).sum();
    assert!((face_area / triangle_area - 1.0).abs() < 1e-5, "faces {face_area} against triangles {triangle_area}");
    for &f in &faces {
        let face = &arrays.faces[f];
        assert!(face.polygon.is_empty() && (1..=7).contains(&face.sample_count), "face {f}: {face:?}");
        for s in &arrays.samples[face.first_sample as usize..(face.first_sample + face.sample_count) as usize] {
            assert_eq!(s.face as usize, f, "a sample point of face {f} names another");
        }
    }
    for p in &prims {
        assert_eq!(arrays.faces[p.face as usize].object, ball, "a ball triangle in another object's face");
        assert!(p.p1[3].to_bits() > 0, "a cluster triangle without its nodes");
    }
    // A mesh marked as a source is sampled face by face: never clustered.
    let marked = cornell_with_a_bumpy_ball(8, Some(true));
    let scene::Shape::Mesh { vertices, triangles, .. } = &marked.objects.last().expect("ball").shape else {
        unreachable!()
    };
    let mesh_faces = radioray::resident::arrays::mesh_faces(vertices, triangles).len();
    let source = radioray::resident::arrays::scene_arrays(&marked);
    assert_eq!(source.faces.len() - cornell.faces.len(), mesh_faces, "a source mesh was clustered");
    assert_eq!(source.clusters.clusters, 0);
    // A glass mesh is clustered too: its per-face arrays would limit the scene as well.
    let mut glass = cornell_with_a_bumpy_ball(60, None);
    glass.materials.push(scene::Material {
        name: "glass".into(),
        diffuse: Vec3::ZERO,
        emission: Vec3::ZERO,
        mirror: Vec3::ZERO,
        transmission: Vec3::ONE,
        ior: 1.5,
        texture: None,
    });
    glass.objects.last_mut().expect("ball").material = glass.materials.len() - 1;
    let glass = radioray::resident::arrays::scene_arrays(&glass);
    assert!(glass.faces.len() - cornell.faces.len() <= prims.len() / 3, "{} glass faces", glass.faces.len());
}

#[test]
fn node_blending_keeps_a_constant_term_and_reaches_every_node() {
    use radioray::gpu::layout::GpuPatchIndirect;
    use radioray::radiosity::patches;
    let scene = cornell_with_a_bumpy_ball(60, None);
    let arrays = radioray::resident::arrays::scene_arrays(&scene);
    let layout = patches::layout(&arrays, patches::DEFAULT_PATCHES);
    // Every patch side 2.5 W/m² in red, 1.5 in green, 0.5 in blue on the front, 0 behind.
    let values: Vec<GpuPatchIndirect> = layout
        .areas
        .iter()
        .flat_map(|&a| {
            [
                GpuPatchIndirect { power_area: [2.5 * a, 1.5 * a, 0.5 * a, a], ..Default::default() },
                GpuPatchIndirect { power_area: [0.0, 0.0, 0.0, a], ..Default::default() },
            ]
        })
        .collect();
    let nodes = radioray::radiosity::nodes::node_irradiance(&arrays, &layout, &values);
    assert_eq!(nodes.len(), 2 * arrays.node_count as usize);
    for (k, pair) in nodes.chunks(2).enumerate() {
        let [front, back] = [pair[0], pair[1]];
        assert!(front[3] > 0.0, "node {k} has no cluster within reach: its pixels would be black");
        for (c, want) in [2.5f32, 1.5, 0.5].iter().enumerate() {
            assert!((front[c] - want).abs() < 1e-5 * want, "node {k} front {front:?}");
        }
        assert_eq!(back[..3], [0.0; 3], "node {k} back {back:?}");
    }
}

/// The pixels of the ball of [`cornell_with_a_bumpy_ball`] in a `width`² view of the box:
/// a disc just inside its outline, from the camera's projection.
fn ball_pixels(scene: &Scene, width: u32) -> Vec<usize> {
    let cam = &scene.camera;
    let f = 0.5 * width as f32 / (0.5 * cam.fov_y_deg.to_radians()).tan();
    let c = Vec3::new(400.0, 75.0, 140.0) - cam.eye;
    let (x, y, r) = (0.5 * width as f32 - f * c.x / c.z, 0.5 * width as f32 - f * c.y / c.z, f * 62.0 / c.z);
    (0..(width * width) as usize)
        .filter(|&i| {
            let (px, py) = ((i as u32 % width) as f32 + 0.5, (i as u32 / width) as f32 + 0.5);
            (px - x).powi(2) + (py - y).powi(2) < (0.92 * r).powi(2)
        })
        .collect()
}

/// The ball's pixels against the path tracer's (1 = equal), and their relMSE.
fn ball_verdict(ours: &[[f32; 3]], reference: &[[f32; 3]], pixels: &[usize]) -> (f64, f64) {
    let sum = |img: &[[f32; 3]]| pixels.iter().map(|&i| img[i].iter().map(|&c| c as f64).sum::<f64>()).sum::<f64>();
    let rel: f64 = pixels
        .iter()
        .flat_map(|&i| (0..3).map(move |c| (ours[i][c] as f64, reference[i][c] as f64)))
        .map(|(x, r)| (x - r).powi(2) / (r * r + 0.01))
        .sum::<f64>()
        / (3 * pixels.len()) as f64;
    (sum(ours) / sum(reference), rel)
}

/// A mesh of 7 080 small triangles, lit only indirectly on its lower half: the clusters'
/// term (the default `patch`) against the path tracer over the ball's pixels, 96², mean of
/// 4 pass-1 seeds. Measured: the ball +0.5 to +4.5 % a seed, +3.0 % over the 4 (clusters
/// average their normals' light, which lifts the dim side; +3.4 % at 256² on a
/// 4·10⁵-triangle ball against Mitsuba 3), relMSE 0.0024-0.0027 a seed; before clustering,
/// every triangle a face, relMSE 0.06 (speckle) and the 4·10⁵-triangle ball −17 %.
/// Planted: the indirect term 25 % too dark fails the bound on the mean (measured −9 %;
/// 20 % gives −6.7 %, too near the bound to show much: the check's resolution is its bias
/// plus the seeds' noise, a few %).
#[test]
fn a_tessellated_ball_is_lit_like_the_path_tracer() {
    use radioray::render::frame::Method;
    const WIDTH: u32 = 96;
    let mut scene = cornell_with_a_bumpy_ball(60, None);
    scene.camera.width = WIDTH;
    scene.camera.height = WIDTH;
    let pixels = ball_pixels(&scene, WIDTH);
    assert!(pixels.len() > 150, "{} ball pixels", pixels.len());
    let Some(mut renderer) = common::renderer() else { return };
    let mut path = scene.clone();
    path.settings.spp = 256;
    let reference = {
        let mut session = Session::new(&mut *renderer, &path).expect("prepare");
        let options = FrameOptions { method: Method::Path, ..Default::default() };
        session.render(&path.camera, &path.settings, &options).expect("path tracer").pixels
    };
    let seeds = |scale: f32, renderer: &mut radioray::resident::Renderer| {
        let (mut mean, mut worst) = (0.0, 0.0f64);
        for seed in 1..=4 {
            let mut s = scene.clone();
            s.settings.seed = seed;
            let radiosity = RadiositySettings { inject_indirect_scale: scale, ..Default::default() };
            let options = FrameOptions { radiosity, ..Default::default() };
            let mut session = Session::new(&mut *renderer, &s).expect("prepare");
            let ours = session.render(&s.camera, &s.settings, &options).expect("render").pixels;
            assert!(ours.iter().flatten().all(|c| c.is_finite()), "seed {seed}: a pixel that is not finite");
            let (ratio, rel) = ball_verdict(&ours, &reference, &pixels);
            eprintln!(
                "bumpy ball, indirect ×{scale}, seed {seed}: ball {:+.2} % of the path tracer, relMSE {rel:.5}",
                100.0 * (ratio - 1.0)
            );
            mean += ratio / 4.0;
            worst = worst.max(rel);
        }
        (mean, worst)
    };
    let (mean, worst) = seeds(1.0, &mut renderer);
    common::assert_no_validation_messages();
    assert!((mean - 1.0).abs() < 0.06, "the ball is {:+.2} % off the path tracer (bound 6 %)", 100.0 * (mean - 1.0));
    assert!(worst < 0.005, "the ball's relMSE {worst:.5} (bound 0.005): speckled or blotchy");
    let (planted, _) = seeds(0.75, &mut renderer);
    assert!(
        (planted - 1.0).abs() >= 0.06,
        "the indirect term 25 % too dark passed: ball {:+.2} %",
        100.0 * (planted - 1.0)
    );
}

/// A mesh of 998 284 triangles (the ball of the test above, a 707 × 707 grid) renders at
/// the default settings: its clusters keep every per-face array small (before, the
/// photon bins alone needed 192 MB, past lavapipe's 128 MiB binding limit, and pass 1
/// traced 7·10⁶ sample points). The ball's pixels match the 7 080-triangle ball's within
/// 5 % (measured −3.0 %, relMSE 0.0007): the term follows the surface, not its
/// tessellation.
#[test]
fn a_million_triangle_ball_renders_like_its_coarse_tessellation() {
    const WIDTH: u32 = 48;
    let views: Vec<Scene> = [60, 707]
        .iter()
        .map(|&n| {
            let mut s = cornell_with_a_bumpy_ball(n, None);
            s.camera.width = WIDTH;
            s.camera.height = WIDTH;
            s
        })
        .collect();
    let pixels = ball_pixels(&views[0], WIDTH);
    let Some(mut renderer) = common::renderer() else { return };
    let mut images = Vec::new();
    for s in &views {
        let mut session = Session::new(&mut *renderer, s).expect("prepare");
        let frame = session.render(&s.camera, &s.settings, &FrameOptions::default()).expect("render");
        assert!(frame.pixels.iter().flatten().all(|c| c.is_finite()), "a pixel that is not finite");
        eprintln!("{} primitives in {} faces", frame.stats.primitives, frame.stats.faces);
        assert!(frame.stats.faces < 5_000, "{} faces: the mesh was not clustered", frame.stats.faces);
        images.push(frame.pixels);
    }
    common::assert_no_validation_messages();
    let (ratio, rel) = ball_verdict(&images[1], &images[0], &pixels);
    eprintln!("ball of 998 284 triangles against 7 080: {:+.2} %, relMSE {rel:.5}", 100.0 * (ratio - 1.0));
    assert!((ratio - 1.0).abs() < 0.05, "the fine ball is {:+.2} % off the coarse one", 100.0 * (ratio - 1.0));
}

/// `--stats`' predicted error of the patch term (from the deposits' second moment, one
/// pass 1) against its measured spread over 16 pass-1 seeds of the Cornell box: the
/// relative RMS over the scene of each patch side's standard deviation. Independent
/// deposits would make them equal (the stratified starts make the spread smaller, a
/// photon's repeated deposits in one patch larger). Measured, the cells as binned: 1.01-1.03
/// of the prediction per channel (photons 2^14); smoothed (the default), 0.42: the
/// smoothing takes out more than half the noise. Planted: a prediction half or twice as
/// large falls outside.
#[test]
fn the_predicted_patch_error_matches_the_spread_over_seeds() {
    let spread = |smooth: bool| -> Option<[f64; 3]> {
        let (_, runs) = pass1_runs(&scene::cornell_box(), 1 << 14, smooth)?;
        let sides = runs[0].patch_indirect.len();
        let mut ratio = [0.0; 3];
        for c in 0..3 {
            let (mut noise, mut signal) = (0.0, 0.0);
            for i in 0..sides {
                let area = runs[0].patch_indirect[i].power_area[3] as f64;
                if area <= 0.0 {
                    continue; // a cell the polygon does not reach
                }
                let e: Vec<f64> = runs.iter().map(|r| r.patch_indirect[i].power_area[c] as f64 / area).collect();
                let mean = e.iter().sum::<f64>() / e.len() as f64;
                let var = e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (e.len() - 1) as f64;
                noise += area * var;
                signal += area * mean * mean;
            }
            let measured = (noise / signal).sqrt();
            let predicted = runs.iter().map(|r| r.report.patches.predicted_error[c]).sum::<f64>() / runs.len() as f64;
            ratio[c] = measured / predicted;
            eprintln!(
                "{}{}: measured {:.3} %, predicted {:.3} %",
                CHANNELS[c],
                if smooth { " smoothed" } else { "" },
                100.0 * measured,
                100.0 * predicted
            );
        }
        Some(ratio)
    };
    let Some(ratio) = spread(false) else { return };
    let within = |r: [f64; 3]| r.iter().all(|&x| (0.8..=1.25).contains(&x));
    assert!(within(ratio), "measured over predicted error {ratio:?}");
    assert!(!within(ratio.map(|x| 2.0 * x)), "a prediction half as large passed: {ratio:?}");
    assert!(!within(ratio.map(|x| 0.5 * x)), "a prediction twice as large passed: {ratio:?}");
    let Some(smoothed) = spread(true) else { return };
    assert!(smoothed.iter().all(|&x| x < 0.6), "the smoothing left the noise at {smoothed:?} of the prediction");
}

/// Pass 1 of `scene` at the default settings but `caustic_map`.
fn pass1_of(scene: &Scene, caustic_map: bool) -> Option<radioray::radiosity::pass1::Pass1Result> {
    let mut renderer = common::renderer()?;
    let radiosity = RadiositySettings { caustic_map, ..Default::default() };
    let options = FrameOptions { radiosity, ..Default::default() };
    let mut session = Session::new(&mut *renderer, scene).expect("prepare");
    session.solve(&scene.camera, &scene.settings, &options).expect("solve");
    common::assert_no_validation_messages();
    Some(session.pass1().expect("pass 1 ran").clone())
}

/// The caustic map takes the photons that reach a diffuse surface straight from glass or a
/// mirror out of the patches and moves no watt: the patches' power with the map, plus the
/// map's, is the patches' power without it (the same photons: the map changes no random
/// number). The caustics scene maps most of its glass ball's photons; a scene without a
/// mirror or glass has no map.
#[test]
fn the_caustic_map_takes_the_caustic_photons_and_moves_no_watt() {
    let scene = scene::load_scene(&common::repo_path("scenes/caustics.toml")).expect("scene");
    let (Some(with), Some(without)) = (pass1_of(&scene, true), pass1_of(&scene, false)) else { return };
    let patch_power = |r: &radioray::radiosity::pass1::Pass1Result| -> DVec3 {
        r.patch_indirect
            .iter()
            .map(|p| DVec3::new(p.power_area[0] as f64, p.power_area[1] as f64, p.power_area[2] as f64))
            .sum()
    };
    let c = &with.report.caustics;
    assert!(c.mapped >= 100 && c.mapped > c.to_patches, "the glass ball's caustic is mapped: {c:?}");
    assert!(
        with.caustics.grid.photons >= c.mapped,
        "each mapped photon is filed at least once: {:?}",
        with.caustics.grid
    );
    assert_eq!(without.report.caustics.slots, 0, "--no-caustic-map: no map");
    assert_eq!(without.caustics.grid.photons, 0);
    let mapped = DVec3::from_array(c.mapped_power);
    let (a, b) = (patch_power(&with) + mapped, patch_power(&without));
    for k in 0..3 {
        assert!(
            ((a[k] - b[k]) / b[k]).abs() < 1e-5,
            "channel {k}: patches {} + map {} = {} W, without the map the patches hold {} W",
            patch_power(&with)[k],
            mapped[k],
            a[k],
            b[k]
        );
    }
    assert!(mapped.x > 0.1 * b.x, "the map holds a real share of the term: {mapped} of {b}");
    // The face term (face, vertex, gather read it) is the same photons binned per face: unchanged.
    assert_eq!(with.indirect, without.indirect, "the per-face term does not depend on the map");

    let cornell = pass1_of(&scene::cornell_box(), true).expect("renderer");
    assert_eq!(cornell.report.caustics.slots, 0, "the Cornell box has no mirror or glass");
}
