//! The validated scene flattened into the arrays the shaders read: primitives (analytic
//! shapes stay analytic), faces (the unit the indirect component is constant over),
//! source surfaces, materials and point lights.

use glam::Vec3;

use super::clusters::{cluster_mesh_faces, Candidate, ClusterReport, CLUSTER_CELLS};
use crate::gpu::layout::{
    kind, GpuFace, GpuMaterial, GpuPointLight, GpuPrimitive, GpuSamplePoint, GpuSource, GpuTexture, GpuTriangleUv,
    EMITTER_FLAG, NEVER_SHOT,
};
use crate::scene::Texture;
use crate::scene::{Scene, Shape};

/// A face: a quad, a polygon, a mesh triangle, a box side, a sphere, a cylinder side or
/// cap. The indirect component is constant over a face; pass 1 samples it at its points.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    pub area: f32,
    pub material: u32,
    pub object: u32,
    /// The polygon (ccw from the front) of a planar face; empty for curved faces.
    pub polygon: Vec<Vec3>,
    /// The face's pass-1 sample points: `first_sample .. first_sample + sample_count`.
    pub first_sample: u32,
    pub sample_count: u32,
}

/// How far a polygon's sample point moves from its vertex towards the centroid, as a
/// fraction of the distance: off shared edges and out of the corner where a neighbour
/// (a box standing on a floor) may touch, so no sample point lies in another object.
pub const SAMPLE_INSET: f32 = 1e-3;

#[derive(Clone, Debug, Default)]
pub struct SceneArrays {
    /// In object order; the BVH build reorders a copy.
    pub primitives: Vec<GpuPrimitive>,
    pub faces: Vec<Face>,
    /// The user's source surfaces (emitters unless `source = false`, and `source = true`
    /// objects), in declaration order, with B = π·L_e (zero for non-emitters until pass 1).
    pub sources: Vec<GpuSource>,
    /// Pass-1 sample points, grouped by face.
    pub samples: Vec<GpuSamplePoint>,
    pub materials: Vec<GpuMaterial>,
    pub point_lights: Vec<GpuPointLight>,
    pub textures: Vec<GpuTexture>,
    /// Every texture's RGBA8 sRGB texels, packed little-endian in a u32 each.
    pub texels: Vec<u32>,
    /// Texture coordinates of the textured triangles.
    pub uvs: Vec<GpuTriangleUv>,
    /// How the small faces of meshes were clustered into faces.
    pub clusters: ClusterReport,
    /// Per triangle of a mesh cluster, its three mesh vertices as nodes (w unused): pass 2
    /// blends the clusters' term at the nodes across the triangle (src/resident/clusters.rs).
    /// A triangle finds its record through p1.w (index + 1 as bits; 0: none).
    pub triangle_nodes: Vec<[u32; 4]>,
    /// Nodes: the vertices of the cluster triangles, numbered across meshes (a vertex of
    /// two meshes is two nodes).
    pub node_count: u32,
}

impl SceneArrays {
    pub fn has_refraction(&self) -> bool {
        self.materials.iter().any(|m| m.transmission[..3].iter().any(|&t| t > 0.0))
    }

    /// The kinds among the primitives, bit `1 << kind` (the PRIMITIVE_KINDS constant); at
    /// least one bit, so an empty scene still compiles a leaf test.
    pub fn primitive_kinds(&self) -> u32 {
        let kinds = self.primitives.iter().fold(0u32, |k, p| k | 1u32.checked_shl(p.kind).unwrap_or(0));
        if kinds == 0 {
            1 << kind::TRIANGLE
        } else {
            kinds
        }
    }

    pub fn has_textures(&self) -> bool {
        !self.textures.is_empty()
    }

    pub fn has_mirrors(&self) -> bool {
        self.materials.iter().any(|m| m.mirror[..3].iter().any(|&t| t > 0.0))
    }
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

struct Builder<'a> {
    scene: &'a Scene,
    out: SceneArrays,
    /// Faces of meshes that are not sources, which clustering may merge.
    cluster_candidates: Vec<Candidate>,
}

impl Builder<'_> {
    /// Adds a face with its sample points (position, receiving normal).
    fn face(&mut self, area: f32, material: usize, object: usize, polygon: Vec<Vec3>, samples: &[(Vec3, Vec3)]) -> u32 {
        let face = self.out.faces.len() as u32;
        let first_sample = self.out.samples.len() as u32;
        for (p, n) in samples {
            self.out.samples.push(GpuSamplePoint {
                position: v4(*p, 1.0),
                normal: v4(*n, 0.0),
                face,
                material: material as u32,
                _pad: [0; 2],
            });
        }
        self.out.faces.push(Face {
            area,
            material: material as u32,
            object: object as u32,
            polygon,
            first_sample,
            sample_count: samples.len() as u32,
        });
        face
    }

    /// A planar face with its sample points ([`planar_samples`]).
    fn planar_face(&mut self, polygon: &[Vec3], material: usize, object: usize) -> u32 {
        let (area, _, _) = planar_geometry(polygon);
        self.face(area, material, object, polygon.to_vec(), &planar_samples(polygon))
    }

    /// A planar face of a mesh that clustering may take: no sample points yet (a cluster
    /// gets its own, a face left as it is its [`planar_samples`] then), so a mesh of
    /// millions of triangles never holds seven points for each (1.3 GB at 4·10⁶).
    fn clusterable_face(&mut self, polygon: &[Vec3], material: usize, object: usize) -> u32 {
        let (area, centroid, normal) = planar_geometry(polygon);
        let face = self.face(area, material, object, polygon.to_vec(), &[]);
        self.cluster_candidates.push(Candidate { face, centroid, normal });
        face
    }

    fn primitive(&mut self, kind: u32, mut p: [[f32; 4]; 3], face: u32, material: usize, object: usize) {
        // The emitter bit of the closest-hit tie rule (bvh.glsl).
        p[2][3] = if self.scene.materials[material].is_emissive() { EMITTER_FLAG } else { 0.0 };
        self.out.primitives.push(GpuPrimitive {
            p0: p[0],
            p1: p[1],
            p2: p[2],
            kind,
            material: material as u32,
            face,
            object: object as u32,
        });
    }

    /// Registers the face as a source surface if its object is one: emitters are sources
    /// unless `source = false`; `source = true` makes any planar object one.
    fn source(&mut self, face: u32, object: usize) {
        let obj = &self.scene.objects[object];
        let material = &self.scene.materials[obj.material];
        let is_source = obj.source.unwrap_or(material.is_emissive());
        if is_source {
            if let Some(record) = source_record(&self.out.faces[face as usize], face, material.emission) {
                self.out.sources.push(record);
            }
        }
    }

    fn parallelogram(&mut self, origin: Vec3, u: Vec3, v: Vec3, material: usize, object: usize) {
        let face = self.planar_face(&[origin, origin + u, origin + u + v, origin + v], material, object);
        self.primitive(kind::PARALLELOGRAM, [v4(origin, 0.0), v4(u, 0.0), v4(v, 0.0)], face, material, object);
        self.source(face, object);
    }

    fn object(&mut self, object: usize) {
        let obj = &self.scene.objects[object];
        let m = obj.material;
        match &obj.shape {
            Shape::Quad { origin, edge_u, edge_v } => self.parallelogram(*origin, *edge_u, *edge_v, m, object),
            Shape::Polygon { vertices } => {
                let v0 = vertices[0];
                let face = self.planar_face(vertices, m, object);
                for i in 1..vertices.len() - 1 {
                    let (b, c) = (vertices[i], vertices[i + 1]);
                    self.primitive(kind::TRIANGLE, [v4(v0, 0.0), v4(b - v0, 0.0), v4(c - v0, 0.0)], face, m, object);
                }
                self.source(face, object);
            }
            Shape::Mesh { vertices, triangles, uvs } => {
                let textured = !uvs.is_empty() && self.scene.materials[m].texture.is_some();
                let clusterable = !obj.source.unwrap_or(self.scene.materials[m].is_emissive());
                let node_base = self.out.node_count;
                if clusterable {
                    self.out.node_count += vertices.len() as u32;
                }
                for group in mesh_faces(vertices, triangles) {
                    let polygon: Vec<Vec3> = group.polygon.iter().map(|&i| vertices[i as usize]).collect();
                    let face = if clusterable {
                        self.clusterable_face(&polygon, m, object)
                    } else {
                        self.planar_face(&polygon, m, object)
                    };
                    for t in &triangles[group.triangles.clone()] {
                        let [a, b, c] = t.map(|i| vertices[i as usize]);
                        // A textured triangle finds its texture coordinates through p0.w.
                        let uv_ref = if textured {
                            let [ua, ub, uc] = t.map(|i| uvs[i as usize]);
                            self.out
                                .uvs
                                .push(GpuTriangleUv { ab: [ua[0], ua[1], ub[0], ub[1]], c: [uc[0], uc[1], 0.0, 0.0] });
                            f32::from_bits(self.out.uvs.len() as u32)
                        } else {
                            0.0
                        };
                        let node_ref = if clusterable {
                            let [na, nb, nc] = t.map(|i| node_base + i);
                            self.out.triangle_nodes.push([na, nb, nc, 0]);
                            f32::from_bits(self.out.triangle_nodes.len() as u32)
                        } else {
                            0.0
                        };
                        self.primitive(
                            kind::TRIANGLE,
                            [v4(a, uv_ref), v4(b - a, node_ref), v4(c - a, 0.0)],
                            face,
                            m,
                            object,
                        );
                    }
                    self.source(face, object);
                }
            }
            Shape::Sphere { center, radius } => {
                // The surface points standing for the 8 corners of the bounding box.
                let samples: Vec<(Vec3, Vec3)> = box_corner_directions().map(|d| (*center + *radius * d, d)).collect();
                let face = self.face(4.0 * std::f32::consts::PI * radius * radius, m, object, vec![], &samples);
                self.primitive(kind::SPHERE, [v4(*center, *radius), [0.0; 4], [0.0; 4]], face, m, object);
            }
            Shape::ClippedSphere { center, radius, clip_normal, clip_offset } => {
                let n = clip_normal.normalize();
                let samples: Vec<(Vec3, Vec3)> = box_corner_directions()
                    .map(|d| clipped_sphere_sample(*center, *radius, n, *clip_offset, d))
                    .collect();
                // The area of the kept part: 2πr·(h + r) for a cut at height h (a zone).
                let area = 2.0 * std::f32::consts::PI * radius * (clip_offset + radius);
                let face = self.face(area, m, object, vec![], &samples);
                self.primitive(
                    kind::CLIPPED_SPHERE,
                    [v4(*center, *radius), v4(n, *clip_offset), [0.0; 4]],
                    face,
                    m,
                    object,
                );
            }
            Shape::Cylinder { base, top, radius, caps } => {
                let axis = *top - *base;
                let r = *radius;
                let samples = cylinder_side_samples(*base, axis, r);
                let face = self.face(2.0 * std::f32::consts::PI * r * axis.length(), m, object, vec![], &samples);
                self.primitive(kind::CYLINDER, [v4(*base, r), v4(axis, 0.0), [0.0; 4]], face, m, object);
                if *caps {
                    let n = axis.normalize();
                    for (center, normal) in [(*base, -n), (*top, n)] {
                        let samples = disc_samples(center, normal, r);
                        let face = self.face(std::f32::consts::PI * r * r, m, object, vec![], &samples);
                        self.primitive(kind::DISC, [v4(center, r), v4(normal, 0.0), [0.0; 4]], face, m, object);
                    }
                }
            }
            Shape::Box { min, max, rotate_y_deg } => {
                for (corner, u, v) in crate::scene::box_faces(*min, *max, *rotate_y_deg) {
                    self.parallelogram(corner, u, v, m, object);
                }
            }
        }
    }
}

/// A planar polygon's area, centroid and unit front normal.
fn planar_geometry(polygon: &[Vec3]) -> (f32, Vec3, Vec3) {
    let centroid = polygon.iter().copied().sum::<Vec3>() / polygon.len() as f32;
    let mut normal = Vec3::ZERO;
    for i in 1..polygon.len() - 1 {
        normal += (polygon[i] - polygon[0]).cross(polygon[i + 1] - polygon[0]);
    }
    (0.5 * normal.length(), centroid, normal.normalize_or_zero())
}

/// A planar face's sample points (position, receiving normal): the paper's points, its
/// vertices moved SAMPLE_INSET towards the centroid; then, beyond the paper, the centroid
/// and the points half-way to it, so the interpolated radiosity has the face's middle too.
pub(crate) fn planar_samples(polygon: &[Vec3]) -> Vec<(Vec3, Vec3)> {
    let (_, centroid, n) = planar_geometry(polygon);
    let mut samples: Vec<(Vec3, Vec3)> = polygon.iter().map(|&v| (v + SAMPLE_INSET * (centroid - v), n)).collect();
    samples.push((centroid, n));
    samples.extend(polygon.iter().map(|&v| (0.5 * (v + centroid), n)));
    samples
}

/// A face of a mesh: consecutive triangles that share an edge, lie in one plane and make
/// one convex polygon (a quad exported as two triangles, a fan-triangulated polygon).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFace {
    /// Vertex indices, counter-clockwise seen from the front.
    pub polygon: Vec<u32>,
    /// The mesh's triangles `triangles` make up the face.
    pub triangles: std::ops::Range<usize>,
}

/// Relative tolerance of "in one plane" when triangles are merged into a face (in units of
/// the polygon's size): far below any visible fold, far above f32 rounding.
const COPLANAR: f32 = 1e-5;

/// The mesh's faces. The indirect component is constant over a face, so a quad split into
/// two triangles must be one face, or its diagonal shows as a seam; merging stops at a
/// fold, a non-convex outline or a polygon a source record cannot hold.
pub fn mesh_faces(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Vec<MeshFace> {
    let mut faces: Vec<MeshFace> = Vec::new();
    for (k, t) in triangles.iter().enumerate() {
        if let Some(last) = faces.last_mut() {
            if let Some(polygon) = merged(vertices, &last.polygon, t) {
                last.polygon = polygon;
                last.triangles.end = k + 1;
                continue;
            }
        }
        faces.push(MeshFace { polygon: t.to_vec(), triangles: k..k + 1 });
    }
    faces
}

/// The polygon with triangle t added, if t shares an edge with it (the other way round, so
/// both face the same way), lies in its plane and the result is convex and small enough.
fn merged(vertices: &[Vec3], polygon: &[u32], t: &[u32; 3]) -> Option<Vec<u32>> {
    if polygon.len() >= crate::scene::limits::MAX_SOURCE_VERTICES {
        return None;
    }
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        // t must run b → a; its third vertex goes between a and b.
        let Some(j) = (0..3).find(|&j| t[j] == b && t[(j + 1) % 3] == a) else { continue };
        let apex = t[(j + 2) % 3];
        if polygon.contains(&apex) {
            return None;
        }
        let mut out = polygon.to_vec();
        out.insert(i + 1, apex);
        return (planar_and_convex(vertices, &out)).then_some(out);
    }
    None
}

fn planar_and_convex(vertices: &[Vec3], polygon: &[u32]) -> bool {
    let p: Vec<Vec3> = polygon.iter().map(|&i| vertices[i as usize]).collect();
    let mut newell = Vec3::ZERO;
    for i in 1..p.len() - 1 {
        newell += (p[i] - p[0]).cross(p[i + 1] - p[0]);
    }
    let Some(normal) = newell.try_normalize() else { return false };
    let size = p.iter().map(|v| (*v - p[0]).length()).fold(0.0, f32::max);
    if p.iter().any(|v| (*v - p[0]).dot(normal).abs() > COPLANAR * size) {
        return false;
    }
    // Every corner turns the same way as the whole (no reflex or straight corner).
    (0..p.len()).all(|i| {
        let (a, b, c) = (p[i], p[(i + 1) % p.len()], p[(i + 2) % p.len()]);
        (b - a).cross(c - b).dot(normal) > COPLANAR * size * size
    })
}

/// The mean of a texture's texels in linear colour (the sRGB transfer undone).
fn mean_linear(t: &Texture) -> Vec3 {
    let decode = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let sum: Vec3 = t.texels.iter().map(|p| Vec3::new(decode(p[0]), decode(p[1]), decode(p[2]))).sum();
    if t.texels.is_empty() {
        Vec3::ONE
    } else {
        sum / t.texels.len() as f32
    }
}

/// The GPU record of a planar face as a source surface shooting B = π·L_e, or None for a
/// curved face or a polygon with more vertices than a source record holds.
pub fn source_record(face: &Face, index: u32, emission: Vec3) -> Option<GpuSource> {
    let vertices = &face.polygon;
    if vertices.len() < 3 || vertices.len() > crate::scene::limits::MAX_SOURCE_VERTICES {
        return None;
    }
    let mut normal = Vec3::ZERO;
    for i in 1..vertices.len() - 1 {
        normal += (vertices[i] - vertices[0]).cross(vertices[i + 1] - vertices[0]);
    }
    let mut record = GpuSource {
        normal_area: v4(normal.normalize_or_zero(), 0.5 * normal.length()),
        radiosity: v4(emission * std::f32::consts::PI, 0.0),
        vertex_count: vertices.len() as u32,
        face: index,
        object: face.object,
        ..Default::default()
    };
    for (slot, v) in record.vertices.iter_mut().zip(vertices) {
        *slot = v4(*v, 1.0);
    }
    Some(record)
}

/// The unit directions from a box's centre to its 8 corners, for a cube.
fn box_corner_directions() -> impl Iterator<Item = Vec3> {
    (0..8).map(|i| {
        let s = |bit: i32| if i & bit != 0 { 1.0 } else { -1.0 };
        Vec3::new(s(1), s(2), s(4)).normalize()
    })
}

/// The sample point of a clipped sphere for corner direction d: the surface point in that
/// direction if it was kept, else the nearest point of the rim, moved SAMPLE_INSET of the
/// radius back into the kept part.
fn clipped_sphere_sample(c: Vec3, r: f32, n: Vec3, h: f32, d: Vec3) -> (Vec3, Vec3) {
    if (r * d).dot(n) <= h - SAMPLE_INSET * r {
        return (c + r * d, d);
    }
    let height = h - SAMPLE_INSET * r;
    let tangent = (d - d.dot(n) * n).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
    let p = height * n + (r * r - height * height).max(0.0).sqrt() * tangent;
    (c + p, p / r)
}

/// The points of a cylinder's side nearest the 8 corners of its bounding box, kept a
/// little inside the ends (SAMPLE_INSET) so none sits on a cap's edge.
fn cylinder_side_samples(base: Vec3, axis: Vec3, r: f32) -> Vec<(Vec3, Vec3)> {
    let a = axis.normalize();
    let extent = Vec3::new(1.0 - a.x * a.x, 1.0 - a.y * a.y, 1.0 - a.z * a.z).max(Vec3::ZERO).powf(0.5) * r;
    let (lo, hi) = (base.min(base + axis) - extent, base.max(base + axis) + extent);
    (0..8)
        .map(|i| {
            let corner = Vec3::new(
                if i & 1 != 0 { hi.x } else { lo.x },
                if i & 2 != 0 { hi.y } else { lo.y },
                if i & 4 != 0 { hi.z } else { lo.z },
            );
            let t = ((corner - base).dot(axis) / axis.length_squared()).clamp(SAMPLE_INSET, 1.0 - SAMPLE_INSET);
            let on_axis = base + t * axis;
            let radial = corner - on_axis;
            let radial = (radial - radial.dot(a) * a).normalize_or_zero();
            (on_axis + r * radial, radial)
        })
        .collect()
}

/// Four points on a disc's rim, just inside it.
fn disc_samples(center: Vec3, normal: Vec3, r: f32) -> Vec<(Vec3, Vec3)> {
    let t = normal.any_orthonormal_vector();
    let b = normal.cross(t);
    [t, b, -t, -b].iter().map(|d| (center + (1.0 - SAMPLE_INSET) * r * *d, normal)).collect()
}

/// Flattens a validated scene. Validation guarantees the invariants relied on here
/// (polygons with ≥ 3 vertices, indices in range, materials that exist).
pub fn scene_arrays(scene: &Scene) -> SceneArrays {
    let mut b = Builder { scene, out: SceneArrays::default(), cluster_candidates: Vec::new() };
    for object in 0..scene.objects.len() {
        b.object(object);
    }
    for t in &scene.textures {
        b.out.textures.push(GpuTexture {
            offset: b.out.texels.len() as u32,
            width: t.width,
            height: t.height,
            _pad: 0,
        });
        b.out.texels.extend(t.texels.iter().map(|p| u32::from_le_bytes(*p)));
    }
    b.out.materials = scene
        .materials
        .iter()
        .map(|m| {
            let mean = m.texture.and_then(|t| scene.textures.get(t)).map_or(Vec3::ONE, mean_linear);
            GpuMaterial {
                diffuse: v4(m.diffuse, m.texture.map_or(0.0, |t| (t + 1) as f32)),
                emission: v4(m.emission, 0.0),
                mirror: v4(m.mirror, 0.0),
                transmission: v4(m.transmission, m.ior),
                albedo: v4(m.diffuse * mean, 0.0),
            }
        })
        .collect();
    b.out.point_lights = scene
        .point_lights
        .iter()
        .map(|l| GpuPointLight { position: v4(l.position, 1.0), intensity: v4(l.intensity, 0.0) })
        .collect();
    // After the materials: clustering reads their albedo.
    let candidates = std::mem::take(&mut b.cluster_candidates);
    b.out.clusters = cluster_mesh_faces(&mut b.out, &candidates, CLUSTER_CELLS);
    b.out
}

/// The GPU faces of the reduction (ρ, area, sample range, nothing shot yet).
pub fn gpu_faces(arrays: &SceneArrays) -> Vec<GpuFace> {
    arrays
        .faces
        .iter()
        .map(|f| {
            let m = &arrays.materials[f.material as usize];
            GpuFace {
                rho_area: [m.albedo[0], m.albedo[1], m.albedo[2], f.area],
                shot: [0.0; 4],
                first_sample: f.first_sample,
                sample_count: f.sample_count,
                shoot_step: NEVER_SHOT,
                shoot_side: 0,
            }
        })
        .collect()
}
