//! The validated scene, in world space. Everything downstream (BVH, GPU upload, passes)
//! reads only this; the file formats (native TOML, later glTF) produce it and
//! `validate` guarantees its invariants, so no later stage re-checks input.
//!
//! Units: lengths in scene units (the Cornell box uses mm), emission as radiance
//! L_e (W·sr⁻¹·m⁻²); a diffuse surface's radiosity is B = π·L. Point lights give
//! radiant intensity I (W/sr).

use glam::Vec3;

#[derive(Clone, Debug)]
pub struct Scene {
    /// Where the scene came from (a path, or `<built-in Cornell box>`), for messages.
    pub origin: String,
    pub camera: Camera,
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    pub point_lights: Vec<PointLight>,
    /// Base-colour textures (glTF import); materials refer to them by index.
    pub textures: Vec<Texture>,
    /// The scene's named viewpoints (`[[cameras]]`, a camera-path file), which
    /// `radioray render --view` picks from; view 0 is `[camera]` when there is one. Empty:
    /// `camera` is the only view.
    pub views: Vec<View>,
    pub settings: RenderSettings,
}

/// A named viewpoint: one frame of a walkthrough, one job of a render farm's array.
#[derive(Clone, Debug)]
pub struct View {
    pub name: String,
    pub camera: Camera,
}

impl Scene {
    /// Every view: `views`, or `camera` alone as view 0 named "camera".
    pub fn all_views(&self) -> Vec<View> {
        if self.views.is_empty() {
            vec![View { name: "camera".into(), camera: self.camera.clone() }]
        } else {
            self.views.clone()
        }
    }
}

/// An RGBA8 texture, sRGB-encoded like glTF's base colour; rows from the top, texture
/// coordinate (0, 0) at the top-left texel, wrapping (repeat) outside [0, 1].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
}

/// A pinhole camera. `fov_y_deg` is the full vertical field of view; pixel (0, 0)
/// is the top-left corner of the image.
#[derive(Clone, Debug)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
    pub width: u32,
    pub height: u32,
}

/// A mix of Lambertian diffuse, perfect mirror and smooth dielectric transmission.
/// Per channel `diffuse + mirror + transmission <= 1`. Emission is front-side only.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Material {
    pub name: String,
    /// Diffuse reflectance ρ (linear RGB).
    pub diffuse: Vec3,
    /// Emitted radiance L_e (front side only).
    pub emission: Vec3,
    /// Weight of the perfect mirror lobe.
    pub mirror: Vec3,
    /// Weight of the smooth dielectric lobe (split by Fresnel into reflection and refraction).
    pub transmission: Vec3,
    /// Index of refraction of the dielectric lobe (inside / outside).
    pub ior: f32,
    /// Base-colour texture multiplying `diffuse` (index into `Scene::textures`); meshes
    /// with texture coordinates sample it at the hit.
    pub texture: Option<usize>,
}

impl Material {
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    /// Index into `Scene::materials`.
    pub material: usize,
    pub shape: Shape,
    /// Whether the object is a source surface of pass 1. `None` means the default:
    /// emitters are sources, other objects are not.
    pub source: Option<bool>,
}

#[derive(Clone, Debug)]
pub enum Shape {
    /// Parallelogram `origin + s·edge_u + t·edge_v`, s, t in [0, 1];
    /// front normal = normalize(edge_u × edge_v).
    Quad {
        origin: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
    },
    /// Planar convex polygon, counter-clockwise seen from the front.
    Polygon {
        vertices: Vec<Vec3>,
    },
    /// Triangle mesh; front normal of triangle (a, b, c) = (b − a) × (c − a). `uvs` is
    /// empty or holds one texture coordinate per vertex.
    Mesh {
        vertices: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        uvs: Vec<[f32; 2]>,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// A sphere cut by a plane: the part with (x − center) · clip_normal ≤ clip_offset is
    /// kept (clip_normal unit; offset 0 keeps the half the normal points away from).
    ClippedSphere {
        center: Vec3,
        radius: f32,
        clip_normal: Vec3,
        clip_offset: f32,
    },
    /// Circular cylinder from `base` to `top`; `caps` closes both ends with discs.
    Cylinder {
        base: Vec3,
        top: Vec3,
        radius: f32,
        caps: bool,
    },
    /// Box from `min` to `max`, then rotated by `rotate_y_deg` about the vertical axis
    /// through its centre; six outward-facing quad faces.
    Box {
        min: Vec3,
        max: Vec3,
        rotate_y_deg: f32,
    },
}

/// The six faces of a `Shape::Box` as parallelograms (corner, edge u, edge v), each with
/// u × v pointing out of the box: the box's faces for every consumer (the GPU arrays, the
/// Mitsuba exporter).
pub fn box_faces(min: Vec3, max: Vec3, rotate_y_deg: f32) -> [(Vec3, Vec3, Vec3); 6] {
    let center = (min + max) * 0.5;
    let h = (max - min) * 0.5;
    let r = glam::Mat3::from_rotation_y(rotate_y_deg.to_radians());
    let (x, y, z) = (Vec3::X * 2.0 * h.x, Vec3::Y * 2.0 * h.y, Vec3::Z * 2.0 * h.z);
    let sides = [
        (Vec3::new(h.x, -h.y, -h.z), y, z),
        (Vec3::new(-h.x, -h.y, -h.z), z, y),
        (Vec3::new(-h.x, h.y, -h.z), z, x),
        (Vec3::new(-h.x, -h.y, -h.z), x, z),
        (Vec3::new(-h.x, -h.y, h.z), x, y),
        (Vec3::new(-h.x, -h.y, -h.z), y, x),
    ];
    sides.map(|(corner, u, v)| (center + r * corner, r * u, r * v))
}

#[derive(Clone, Debug)]
pub struct PointLight {
    pub name: String,
    pub position: Vec3,
    /// Radiant intensity I (W/sr) per channel.
    pub intensity: Vec3,
}

/// How pass 2 estimates the point-to-polygon form factor F(x→s).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FormFactorEstimator {
    /// Stratified area sampling of the source: unbiased.
    #[default]
    Area,
    /// Wallace, Elmquist & Haines 1989 disc approximation: bounded as r → 0.
    Disc,
    /// Lambert's exact contour formula times the unblocked fraction of the shadow rays.
    Analytic,
}

impl FormFactorEstimator {
    /// The value of the shader's FORM_FACTOR specialization constant.
    pub fn shader_id(self) -> u32 {
        match self {
            FormFactorEstimator::Area => 0,
            FormFactorEstimator::Disc => 1,
            FormFactorEstimator::Analytic => 2,
        }
    }
}

#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Jittered primary rays per pixel (box filter).
    pub spp: u32,
    /// Depth of the Whitted tree (mirror and refraction bounces).
    pub max_depth: u32,
    /// Seed of every random number (hash of pixel, sample, seed).
    pub seed: u32,
    pub form_factor: FormFactorEstimator,
    /// Shadow rays (source sample points) per source per visible diffuse point; with
    /// `adaptive_shadow_rays`, the most a receiver spends on one source.
    pub shadow_rays: u32,
    /// `--shadow-rays auto`: 4 rays first; only where they disagree (a penumbra) the full
    /// count, scaled down for a source of small solid angle.
    pub adaptive_shadow_rays: bool,
    /// PNG exposure in stops: pixel = sRGB(radiance · 2^exposure).
    pub exposure: f32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            spp: 4,
            max_depth: 5,
            seed: 0,
            form_factor: FormFactorEstimator::Area,
            shadow_rays: 16,
            adaptive_shadow_rays: false,
            exposure: 0.0,
        }
    }
}

/// Limits the shaders are compiled for; validation rejects scenes beyond them.
pub mod limits {
    /// Vertices of one source polygon (the GPU record holds this many).
    pub const MAX_SOURCE_VERTICES: usize = crate::gpu::constants::MAX_SOURCE_VERTICES as usize;
    /// The Whitted tree's depth limit (explicit stack in the shader).
    pub const MAX_DEPTH: u32 = 16;
    pub const MAX_SPP: u32 = 65_536;
    pub const MAX_SHADOW_RAYS: u32 = 4_096;
}
