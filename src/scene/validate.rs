//! The invariants of `model::Scene`, checked once for every front end (native TOML,
//! later glTF), so that no later stage re-checks input and nothing downstream sees a
//! NaN, a degenerate face or a value the shaders were not compiled for.
//!
//! Each check returns a plain message; `validate` adds the file and the object.
//! Geometry is measured in f64 so the checks themselves do not add rounding.

use std::f64::consts::TAU;

use glam::{DVec3, Vec3};

use super::model::{limits, Camera, Material, Object, PointLight, RenderSettings, Scene, Shape};
use crate::error::{Error, Result};

/// Largest image side accepted (a 16384² HDR image is already 4 GiB of RGBA f32).
pub const MAX_IMAGE_SIZE: u32 = 16_384;
/// Most vertices of any polygon (sources have the lower `limits::MAX_SOURCE_VERTICES`).
pub const MAX_POLYGON_VERTICES: usize = 64;

/// Largest coordinate magnitude (positions, radii). The shaders work in f32 (largest
/// 3.4e38) and form factors take the 4th power of distances: a scene inside ±1e9 has
/// distances under 3.5e9, whose 4th power (1.5e38) still fits.
pub const MAX_COORDINATE: f32 = 1e9;
/// Largest emitted radiance per channel: a source's power π·L·A, with A up to
/// (3.5e9)² = 1.2e19, stays below 4e31, leaving f32 headroom for the sums of pass 1.
pub const MAX_RADIANCE: f32 = 1e12;
/// Largest point-light intensity per channel (I / d² with d down to 1e-9 stays finite).
pub const MAX_INTENSITY: f32 = 1e18;
/// Largest texture side, and most texels of one scene's textures together (the texel
/// buffer is indexed with 32-bit integers and bounded by maxStorageBufferRange anyway).
pub const MAX_TEXTURE_SIZE: u32 = 16_384;
/// A face whose f32 cross product |e1 × e2| is below this fraction of longest-edge² is
/// rounding noise for the shaders: the cross product of f32 edges carries an error of a
/// few ulps (2⁻²³ ≈ 1.2e-7) of |e1|·|e2|, so its normal can come out zero or NaN.
pub const MIN_RELATIVE_AREA: f32 = 1e-6;

type Check = std::result::Result<(), String>;

/// Checks every invariant of `scene`; the first violation is returned as `Error::Input`
/// naming `scene.origin`, the object (or material, camera, render setting) and the fault.
pub fn validate(scene: &Scene) -> Result<()> {
    let file = scene.origin.as_str();
    camera(&scene.camera).map_err(|m| Error::file(file, format!("camera: {m}")))?;
    for (i, v) in scene.views.iter().enumerate() {
        if v.name.trim().is_empty() {
            return Err(Error::file(
                file,
                format!("view {i}: the name is empty; every [[cameras]] entry needs a name"),
            ));
        }
        if let Some(j) = scene.views[..i].iter().position(|w| w.name == v.name) {
            return Err(Error::file(
                file,
                format!("view '{}': the name is used by view {j} too; view names must differ", v.name),
            ));
        }
        camera(&v.camera).map_err(|m| Error::file(file, format!("view '{}': {m}", v.name)))?;
    }
    settings(&scene.settings).map_err(|m| Error::file(file, format!("render settings: {m}")))?;
    for t in &scene.textures {
        texture(t).map_err(|msg| Error::file(file, format!("texture '{}': {msg}", t.name)))?;
    }
    for m in &scene.materials {
        material(m).map_err(|msg| Error::file(file, format!("material '{}': {msg}", m.name)))?;
        if let Some(t) = m.texture.filter(|&t| t >= scene.textures.len()) {
            return Err(Error::file(
                file,
                format!(
                    "material '{}': texture index {t} is out of range (the scene has {} textures)",
                    m.name,
                    scene.textures.len()
                ),
            ));
        }
    }
    if scene.objects.is_empty() {
        return Err(Error::file(file, "the scene has no objects; add at least one [[objects]] entry"));
    }
    for o in &scene.objects {
        object(o, &scene.materials).map_err(|m| Error::object(file, &o.name, m))?;
    }
    for l in &scene.point_lights {
        point_light(l).map_err(|m| Error::file(file, format!("point light '{}': {m}", l.name)))?;
    }
    Ok(())
}

/// A number for messages: at most 4 decimals, no trailing zeros ("1.2", not "1.2000001").
fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let s = format!("{x:.4}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// A number of any size for messages: `num` below a million, else in e-notation.
fn big(x: f32) -> String {
    if x.abs() < 1e6 {
        num(x.into())
    } else {
        format!("{x:e}")
    }
}

fn vec(v: Vec3) -> String {
    format!("[{}, {}, {}]", num(v.x.into()), num(v.y.into()), num(v.z.into()))
}

fn finite(key: &str, x: f32) -> Check {
    if x.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} = {x} is not a finite number"))
    }
}

fn finite3(key: &str, v: Vec3) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} = {} is not a finite vector (NaN or infinity)", vec(v)))
    }
}

/// A position (or extent) the f32 shaders can carry: finite and within ±MAX_COORDINATE.
fn coordinate(key: &str, v: Vec3) -> Check {
    finite3(key, v)?;
    if v.abs().max_element() > MAX_COORDINATE {
        return Err(format!(
            "{key} = [{}, {}, {}] is beyond the largest coordinate the f32 shaders carry, ±{MAX_COORDINATE:e} \
             (validate::MAX_COORDINATE); scale the scene down",
            big(v.x),
            big(v.y),
            big(v.z)
        ));
    }
    Ok(())
}

/// A length: finite, > 0 and at most MAX_COORDINATE.
fn length(key: &str, x: f32) -> Check {
    positive(key, x)?;
    if x > MAX_COORDINATE {
        return Err(format!("{key} = {x:e} is beyond the largest length the f32 shaders carry, {MAX_COORDINATE:e} (validate::MAX_COORDINATE)"));
    }
    Ok(())
}

/// Whether triangle (a, b, c) has an area the f32 shaders can see (a finite, nonzero
/// normal): |(b − a) × (c − a)| in f32 above MIN_RELATIVE_AREA · longest edge². The glTF
/// importer drops the triangles this rejects.
pub fn triangle_has_area(a: Vec3, b: Vec3, c: Vec3) -> bool {
    parallelogram_has_area(b - a, c - a, (c - b).length())
}

/// The same for the parallelogram of edges u and v (`third`: another edge length to
/// count in the longest, 0 if none).
fn parallelogram_has_area(u: Vec3, v: Vec3, third: f32) -> bool {
    let longest = u.length().max(v.length()).max(third);
    let n = u.cross(v);
    n.length() > MIN_RELATIVE_AREA * longest * longest && n.normalize().is_finite()
}

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// A per-channel quantity: finite, ≥ 0, and ≤ `max` if given.
fn channels(key: &str, v: Vec3, max: Option<f32>) -> Check {
    finite3(key, v)?;
    for (c, x) in CHANNELS.iter().zip(v.to_array()) {
        if x < 0.0 {
            return Err(format!("{key} is {} in the {c} channel, must be ≥ 0", num(x.into())));
        }
        if max.is_some_and(|m| x > m) {
            return Err(format!("{key} is {} in the {c} channel, must be ≤ 1", num(x.into())));
        }
    }
    Ok(())
}

fn camera(c: &Camera) -> Check {
    coordinate("eye", c.eye)?;
    coordinate("target", c.target)?;
    finite3("up", c.up)?;
    finite("fov_y_deg", c.fov_y_deg)?;
    let (eye, target, up) = (c.eye.as_dvec3(), c.target.as_dvec3(), c.up.as_dvec3());
    let dir = target - eye;
    // Relative to the coordinates' size: f32 cannot tell apart points closer than that.
    let scale = eye.abs().max(target.abs()).max_element();
    if dir.length() <= 1e-6 * scale {
        return Err(format!("eye and target are the same point {}: no view direction", vec(c.eye)));
    }
    if up.length() == 0.0 {
        return Err("up is the zero vector".into());
    }
    if dir.normalize().cross(up.normalize()).length() < 1e-6 {
        return Err(format!(
            "up = {} is parallel to the view direction (target - eye = {}); choose an up that is not",
            vec(c.up),
            vec(c.target - c.eye)
        ));
    }
    if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
        return Err(format!(
            "fov_y_deg = {} is outside the open interval (0, 180) (the full vertical field of view, in degrees)",
            num(c.fov_y_deg.into())
        ));
    }
    for (key, v) in [("width", c.width), ("height", c.height)] {
        if v == 0 || v > MAX_IMAGE_SIZE {
            return Err(format!("{key} = {v} is out of range: must be 1 to {MAX_IMAGE_SIZE} pixels"));
        }
    }
    Ok(())
}

fn texture(t: &super::model::Texture) -> Check {
    for (key, v) in [("width", t.width), ("height", t.height)] {
        if v == 0 || v > MAX_TEXTURE_SIZE {
            return Err(format!("{key} = {v} is out of range: must be 1 to {MAX_TEXTURE_SIZE} texels"));
        }
    }
    let want = t.width as usize * t.height as usize;
    if t.texels.len() != want {
        return Err(format!("{} texels for a {}x{} image ({want} expected)", t.texels.len(), t.width, t.height));
    }
    Ok(())
}

fn settings(s: &RenderSettings) -> Check {
    let range = |key: &str, v: u32, lo: u32, hi: u32| {
        if v < lo || v > hi {
            Err(format!("{key} = {v} is out of range: must be {lo} to {hi}"))
        } else {
            Ok(())
        }
    };
    range("spp", s.spp, 1, limits::MAX_SPP)?;
    range("max_depth", s.max_depth, 0, limits::MAX_DEPTH)?;
    range("shadow_rays", s.shadow_rays, 1, limits::MAX_SHADOW_RAYS)?;
    finite("exposure", s.exposure)
}

fn material(m: &Material) -> Check {
    channels("diffuse", m.diffuse, Some(1.0))?;
    channels("mirror", m.mirror, Some(1.0))?;
    channels("transmission", m.transmission, Some(1.0))?;
    channels("emission", m.emission, None)?;
    if m.emission.max_element() > MAX_RADIANCE {
        return Err(format!(
            "emission = {:e} exceeds the largest radiance the f32 shaders carry, {MAX_RADIANCE:e} (validate::MAX_RADIANCE); \
             scale the emission down (the image scales with it; --exposure compensates)",
            m.emission.max_element()
        ));
    }
    let sum = m.diffuse + m.mirror + m.transmission;
    for (c, s) in CHANNELS.iter().zip(sum.to_array()) {
        // The tolerance lets 0.7 + 0.3 (which f32 may round above 1) through.
        if s > 1.0 + 1e-5 {
            return Err(format!(
                "weights diffuse + mirror + transmission sum to {} in the {c} channel, must be ≤ 1",
                num(s.into())
            ));
        }
    }
    finite("ior", m.ior)?;
    if m.ior <= 0.0 {
        return Err(format!("ior = {} must be > 0", num(m.ior.into())));
    }
    Ok(())
}

fn point_light(l: &PointLight) -> Check {
    coordinate("position", l.position)?;
    channels("intensity", l.intensity, None)?;
    if l.intensity.max_element() > MAX_INTENSITY {
        return Err(format!(
            "intensity = {:e} exceeds the largest intensity the f32 shaders carry, {MAX_INTENSITY:e} (validate::MAX_INTENSITY)",
            l.intensity.max_element()
        ));
    }
    Ok(())
}

fn kind(shape: &Shape) -> &'static str {
    match shape {
        Shape::Quad { .. } => "quad",
        Shape::Polygon { .. } => "polygon",
        Shape::Mesh { .. } => "mesh",
        Shape::Sphere { .. } | Shape::ClippedSphere { .. } => "sphere",
        Shape::Cylinder { .. } => "cylinder",
        Shape::Box { .. } => "box",
    }
}

fn object(o: &Object, materials: &[Material]) -> Check {
    let Some(material) = materials.get(o.material) else {
        return Err(format!(
            "material index {} is out of range (the scene has {} materials)",
            o.material,
            materials.len()
        ));
    };
    shape(&o.shape)?;

    // Sources need planar faces: pass 1 and the form factors work on polygons. Quads,
    // polygons, mesh triangles and box faces are planar; spheres and cylinders are not.
    let curved = matches!(o.shape, Shape::Sphere { .. } | Shape::ClippedSphere { .. } | Shape::Cylinder { .. });
    let emissive = material.is_emissive();
    let is_source = o.source.unwrap_or(emissive);
    if curved && o.source == Some(true) {
        return Err(format!(
            "a source surface must be planar, and a {} is not (use a quad, polygon, mesh or box)",
            kind(&o.shape)
        ));
    }
    if curved && is_source {
        return Err(format!(
            "emissive {}s cannot light the scene: sources must be planar polygons; \
             set source = false to keep it as a visible-only emitter",
            kind(&o.shape)
        ));
    }
    if let Shape::Polygon { vertices } = &o.shape {
        if is_source && vertices.len() > limits::MAX_SOURCE_VERTICES {
            return Err(format!(
                "a source polygon may have at most {} vertices (limits::MAX_SOURCE_VERTICES), this one has {}; \
                 split it, or set source = false",
                limits::MAX_SOURCE_VERTICES,
                vertices.len()
            ));
        }
    }
    Ok(())
}

fn shape(s: &Shape) -> Check {
    match s {
        Shape::Quad { origin, edge_u, edge_v } => {
            coordinate("origin", *origin)?;
            coordinate("edge_u", *edge_u)?;
            coordinate("edge_v", *edge_v)?;
            coordinate("origin + edge_u + edge_v", *origin + *edge_u + *edge_v)?;
            if !parallelogram_has_area(*edge_u, *edge_v, 0.0) {
                return Err(format!(
                    "the quad has zero area in f32: edge_u = {} and edge_v = {} are parallel or zero \
                     (|edge_u × edge_v| ≤ {MIN_RELATIVE_AREA:e} · longest edge²)",
                    vec(*edge_u),
                    vec(*edge_v)
                ));
            }
            Ok(())
        }
        Shape::Polygon { vertices } => polygon(vertices),
        Shape::Mesh { vertices, triangles, uvs } => {
            if !uvs.is_empty() && uvs.len() != vertices.len() {
                return Err(format!("{} texture coordinates for {} vertices", uvs.len(), vertices.len()));
            }
            if let Some(i) = uvs.iter().position(|uv| !uv[0].is_finite() || !uv[1].is_finite()) {
                return Err(format!("texture coordinate {i} is not a finite number"));
            }
            mesh(vertices, triangles)
        }
        Shape::Sphere { center, radius } => {
            coordinate("center", *center)?;
            length("radius", *radius)
        }
        Shape::ClippedSphere { center, radius, clip_normal, clip_offset } => {
            coordinate("center", *center)?;
            length("radius", *radius)?;
            finite3("clip_normal", *clip_normal)?;
            if clip_normal.length() <= 1e-6 {
                return Err("clip_normal is zero: it must give the cutting plane's direction".into());
            }
            if !clip_offset.is_finite() || clip_offset.abs() >= *radius {
                return Err(format!(
                    "clip_offset = {clip_offset} must lie strictly between -radius and radius ({radius}), \
                     or the plane cuts away all or none of the sphere"
                ));
            }
            Ok(())
        }
        Shape::Cylinder { base, top, radius, caps: _ } => {
            coordinate("base", *base)?;
            coordinate("top", *top)?;
            length("radius", *radius)?;
            let scale = base.abs().max(top.abs()).max_element() as f64;
            if (top.as_dvec3() - base.as_dvec3()).length() <= 1e-6 * scale {
                return Err(format!("base and top are the same point {}: the cylinder has no axis", vec(*base)));
            }
            Ok(())
        }
        Shape::Box { min, max, rotate_y_deg } => {
            coordinate("min", *min)?;
            coordinate("max", *max)?;
            finite("rotate_y_deg", *rotate_y_deg)?;
            for (axis, lo, hi) in [("x", min.x, max.x), ("y", min.y, max.y), ("z", min.z, max.z)] {
                if lo >= hi {
                    return Err(format!(
                        "min.{axis} = {} is not less than max.{axis} = {}: the box is empty along {axis}",
                        num(lo.into()),
                        num(hi.into())
                    ));
                }
            }
            Ok(())
        }
    }
}

fn positive(key: &str, x: f32) -> Check {
    finite(key, x)?;
    if x <= 0.0 {
        return Err(format!("{key} = {} must be > 0", num(x.into())));
    }
    Ok(())
}

/// Whether a polygon of this area is more than f32 rounding noise for its size (`scale`:
/// its diameter); the area of a triangle is |cross| / 2, hence the half. False for NaN.
fn has_area(area: f64, scale: f64) -> bool {
    area > 0.5 * MIN_RELATIVE_AREA as f64 * scale * scale
}

fn mesh(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Check {
    if triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    for (i, v) in vertices.iter().enumerate() {
        coordinate(&format!("vertex {i}"), *v)?;
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&bad) = tri.iter().find(|&&k| k as usize >= vertices.len()) {
            return Err(format!(
                "triangle {t} {tri:?} uses vertex index {bad}, out of range (the mesh has {} vertices, 0 to {})",
                vertices.len(),
                vertices.len().saturating_sub(1)
            ));
        }
        let [a, b, c] = tri.map(|k| vertices[k as usize]);
        if !triangle_has_area(a, b, c) {
            return Err(format!(
                "triangle {t} {tri:?} is degenerate in f32: its vertices are collinear or repeated \
                 (|(b − a) × (c − a)| ≤ {MIN_RELATIVE_AREA:e} · longest edge², validate::MIN_RELATIVE_AREA)"
            ));
        }
    }
    Ok(())
}

/// Planar, convex, simple, at most `MAX_POLYGON_VERTICES`. The winding defines the
/// front (counter-clockwise seen from it), so either winding is accepted, but not a mix.
fn polygon(vertices: &[Vec3]) -> Check {
    let n = vertices.len();
    if n < 3 {
        return Err(format!("a polygon needs at least 3 vertices, this one has {n}"));
    }
    if n > MAX_POLYGON_VERTICES {
        return Err(format!("a polygon may have at most {MAX_POLYGON_VERTICES} vertices, this one has {n}"));
    }
    for (i, v) in vertices.iter().enumerate() {
        coordinate(&format!("vertex {i}"), *v)?;
    }
    let p: Vec<DVec3> = vertices.iter().map(|v| v.as_dvec3()).collect();
    let (lo, hi) = p.iter().fold((p[0], p[0]), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    let size = (hi - lo).length();
    // Newell's normal: the area-weighted normal of the polygon, robust for any
    // (even slightly non-planar) polygon; |newell| / 2 is the area of its projection.
    let newell: DVec3 = (0..n).map(|i| p[i].cross(p[(i + 1) % n])).sum();
    if !has_area(newell.length() / 2.0, size) {
        return Err("the polygon has zero area (its vertices are collinear or repeated)".into());
    }
    let normal = newell.normalize();
    let centroid = p.iter().sum::<DVec3>() / n as f64;
    for (i, v) in p.iter().enumerate() {
        let d = (*v - centroid).dot(normal).abs();
        if d > 1e-4 * size {
            return Err(format!(
                "the polygon is not planar: vertex {i} is {:.3e} from the best-fit plane (tolerance {:.3e}, \
                 1e-4 of the polygon's size)",
                d,
                1e-4 * size
            ));
        }
    }
    // Convex and simple: every turn goes the same way as the normal, and the turns add
    // up to exactly one full turn (a pentagram turns the same way but twice around).
    let mut total = 0.0;
    for i in 0..n {
        let e1 = p[i] - p[(i + n - 1) % n];
        let e2 = p[(i + 1) % n] - p[i];
        if e1.length() <= 1e-9 * size {
            return Err(format!(
                "vertices {} and {i} coincide (the first vertex is not repeated at the end)",
                (i + n - 1) % n
            ));
        }
        let sin = e1.cross(e2).dot(normal);
        if sin < -1e-6 * e1.length() * e2.length() {
            return Err(format!(
                "the polygon is not convex: it turns the other way at vertex {i} \
                 (vertices must go around a convex boundary in one direction)"
            ));
        }
        total += sin.atan2(e1.dot(e2));
    }
    if (total - TAU).abs() > 1e-3 {
        return Err(format!("the polygon is self-intersecting: its boundary winds {} times around", num(total / TAU)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(pts: &[[f32; 3]]) -> Check {
        polygon(&pts.iter().map(|p| Vec3::from(*p)).collect::<Vec<_>>())
    }

    #[test]
    fn polygons() {
        let square = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
        assert_eq!(poly(&square), Ok(()));
        let mut cw = square;
        cw.reverse();
        assert_eq!(poly(&cw), Ok(()), "either winding defines a front");
        // A collinear vertex on an edge is harmless.
        assert_eq!(poly(&[[0., 0., 0.], [0.5, 0., 0.], [1., 0., 0.], [1., 1., 0.]]), Ok(()));
        let dart = [[0., 0., 0.], [2., 0., 0.], [1., 0.5, 0.], [1., 2., 0.]];
        assert!(poly(&dart).unwrap_err().contains("not convex"));
        let bowtie = [[0., 0., 0.], [1., 1., 0.], [1., 0., 0.], [0., 1., 0.]];
        assert!(poly(&bowtie).is_err());
        // A pentagram: every turn the same way, but it winds twice.
        let star: Vec<[f32; 3]> = (0..5)
            .map(|k| {
                let a = (k * 2) as f32 * std::f32::consts::TAU / 5.0;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        assert!(poly(&star).unwrap_err().contains("self-intersecting"), "{:?}", poly(&star));
        let bent = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.1], [0., 1., 0.]];
        assert!(poly(&bent).unwrap_err().contains("not planar"));
        let dup = [[0., 0., 0.], [1., 0., 0.], [1., 0., 0.], [0., 1., 0.]];
        assert!(poly(&dup).unwrap_err().contains("coincide"));
    }

    #[test]
    fn numbers_in_messages() {
        assert_eq!(num(1.2000000476837158), "1.2");
        assert_eq!(num(180.0), "180");
        assert_eq!(num(-0.00001), "0");
        assert_eq!(num(f64::NAN), "NaN");
    }
}
