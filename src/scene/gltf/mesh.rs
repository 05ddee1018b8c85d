//! glTF primitives to `Shape::Mesh` objects in world space, one object per primitive.
//!
//! Triangle lists, strips and fans become lists (the spec's vertex orders, so fronts stay
//! fronts); points and lines are skipped. Positions are transformed by the node's world
//! matrix, and a matrix with a negative determinant (a mirroring) swaps two vertices of
//! every triangle, so the front face stays where the file put it. Each object keeps only
//! the vertices its triangles use: primitives often share one big vertex accessor.

use glam::{Mat4, Vec3};
use gltf::accessor::DataType;
use gltf::mesh::Mode;

use super::accessor::{read_indices, read_vectors};
use super::material::Materials;
use super::nodes::{self, Placed};
use super::warnings::{Kind, Warnings};
use super::Source;
use crate::scene::model::{Object, Shape};

static POINTS_LINES: Kind =
    Kind { what: "primitives that are points or lines", then: "skipped (radioray renders surfaces)" };
static DEGENERATE: Kind = Kind { what: "primitives with zero-area triangles", then: "those triangles dropped" };
static EMPTY: Kind = Kind { what: "primitives with no triangle of nonzero area", then: "skipped" };
static NO_TEXCOORD: Kind = Kind {
    what: "textured primitives without the texture coordinates their material names",
    then: "rendered untextured (base colour factor only)",
};
static MORPHS: Kind = Kind { what: "primitives with morph targets", then: "the base shape is imported" };
static SKINNED: Kind =
    Kind { what: "skinned nodes", then: "imported unskinned: the mesh as stored, under the node's transform" };

/// `mesh 2 ('Cube')` or `mesh 2`.
fn mesh_label(mesh: &gltf::Mesh) -> String {
    match mesh.name() {
        Some(name) => format!("mesh {} ('{name}')", mesh.index()),
        None => format!("mesh {}", mesh.index()),
    }
}

fn is_triangles(mode: Mode) -> bool {
    matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)
}

/// The objects of the mesh on `placed`'s node. An error names the mesh, the node and
/// the primitive.
pub fn objects(
    src: &Source,
    placed: &Placed,
    mesh: &gltf::Mesh,
    materials: &mut Materials,
    w: &mut Warnings,
) -> Result<Vec<Object>, String> {
    let node = &placed.node;
    let at = format!("{} on {}", mesh_label(mesh), nodes::label(node));
    if mesh.primitives().all(|p| !is_triangles(p.mode())) {
        return Err(format!("{at}: every primitive is points or lines; radioray needs triangles"));
    }
    if node.skin().is_some() {
        w.add(&SKINNED, nodes::label(node));
    }
    let base_name = node.name().or(mesh.name()).map_or(format!("node {}", node.index()), str::to_string);
    let mut out = Vec::new();
    for p in mesh.primitives() {
        let name = format!("{base_name}/{}", p.index());
        if !is_triangles(p.mode()) {
            w.add(&POINTS_LINES, &name);
            continue;
        }
        let at = format!("{at}, primitive {}", p.index());
        if p.morph_targets().len() > 0 {
            w.add(&MORPHS, &name);
        }
        let material = materials.get(src, p.material(), w).map_err(|e| format!("{at}: {e}"))?;
        let Some(shape) =
            primitive_shape(src, &p, placed.world, material.tex_coord, &name, w).map_err(|e| format!("{at}: {e}"))?
        else {
            continue;
        };
        // The node's mark (its own or the nearest marked ancestor's) is the more specific one.
        let source = placed.source.or(material.source);
        out.push(Object { name, material: material.index, shape, source });
    }
    Ok(out)
}

/// The primitive's triangles in world space, or `None` if none has area.
fn primitive_shape(
    src: &Source,
    p: &gltf::Primitive,
    world: Mat4,
    tex_coord: Option<u32>,
    name: &str,
    w: &mut Warnings,
) -> Result<Option<Shape>, String> {
    let positions_accessor = p.get(&gltf::Semantic::Positions).ok_or("has no POSITION attribute")?;
    let positions: Vec<[f32; 3]> = read_vectors(&positions_accessor, &src.buffers, "POSITION", &[DataType::F32])?;
    let n = positions.len();
    let indices = match p.indices() {
        Some(a) => read_indices(&a, &src.buffers)?,
        None => (0..n as u32).collect(),
    };
    if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
        return Err(format!(
            "index {k} is {i}, out of range (the primitive has {n} vertices, 0 to {})",
            n.saturating_sub(1)
        ));
    }
    let mut triangles = triangulate(p.mode(), &indices)?;

    // Only the vertices the triangles use, renumbered in first-use order.
    let mut remap = vec![u32::MAX; n];
    let mut used: Vec<usize> = Vec::new();
    for t in triangles.iter_mut() {
        for i in t.iter_mut() {
            let old = *i as usize;
            if remap[old] == u32::MAX {
                remap[old] = used.len() as u32;
                used.push(old);
            }
            *i = remap[old];
        }
    }
    let mut vertices = Vec::with_capacity(used.len());
    for &old in &used {
        let local = Vec3::from(positions[old]);
        if !local.is_finite() {
            return Err(format!("vertex {old} is {local} (NaN or infinite)"));
        }
        let v = world.transform_point3(local);
        if !v.is_finite() {
            return Err(format!("vertex {old} {local} is not finite after the node transform ({v})"));
        }
        vertices.push(v);
    }
    // A mirroring transform turns counter-clockwise into clockwise: swap to keep the front.
    if world.determinant() < 0.0 {
        for t in triangles.iter_mut() {
            t.swap(1, 2);
        }
    }
    let before = triangles.len();
    triangles.retain(|t| has_area(t.map(|i| vertices[i as usize])));
    if triangles.len() < before {
        w.add(&DEGENERATE, name);
    }
    if triangles.is_empty() {
        w.add(&EMPTY, name);
        return Ok(None);
    }
    let uvs = match tex_coord {
        None => vec![],
        Some(set) => match p.get(&gltf::Semantic::TexCoords(set)) {
            None => {
                w.add(&NO_TEXCOORD, name);
                vec![]
            }
            Some(a) => {
                let what = format!("TEXCOORD_{set}");
                let all: Vec<[f32; 2]> =
                    read_vectors(&a, &src.buffers, &what, &[DataType::F32, DataType::U8, DataType::U16])?;
                if all.len() != n {
                    return Err(format!("{what} has {} elements for {n} vertices", all.len()));
                }
                if let Some(bad) = used.iter().find(|&&i| !(all[i][0].is_finite() && all[i][1].is_finite())) {
                    return Err(format!("{what} of vertex {bad} is not finite"));
                }
                used.iter().map(|&i| all[i]).collect()
            }
        },
    };
    Ok(Some(Shape::Mesh { vertices, triangles, uvs }))
}

/// Index triples in the spec's order for each mode (glTF 2.0 §3.7.2.1), so every
/// triangle winds the way the file's front faces do.
fn triangulate(mode: Mode, v: &[u32]) -> Result<Vec<[u32; 3]>, String> {
    let n = v.len();
    Ok(match mode {
        Mode::Triangles => {
            if !n.is_multiple_of(3) {
                return Err(format!("a triangle list of {n} vertices (indices), not a multiple of 3"));
            }
            v.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
        }
        // p_i = {v_i, v_(i+1+i%2), v_(i+2−i%2)}: every other triangle swaps its last two.
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| if i % 2 == 0 { [v[i], v[i + 1], v[i + 2]] } else { [v[i], v[i + 2], v[i + 1]] })
            .collect(),
        // p_i = {v_(i+1), v_(i+2), v_0}.
        Mode::TriangleFan => (0..n.saturating_sub(2)).map(|i| [v[i + 1], v[i + 2], v[0]]).collect(),
        _ => vec![],
    })
}

/// Validation's own test (in f32, as the shaders compute normals), so the importer drops
/// exactly the triangles validation would reject.
/// A triangle with a vertex beyond the f32 range validation accepts is kept, so that
/// validation names the bound rather than the importer reporting an empty mesh.
fn has_area([a, b, c]: [Vec3; 3]) -> bool {
    let bound = crate::scene::validate::MAX_COORDINATE;
    let out_of_range = [a, b, c].iter().any(|v| !v.is_finite() || v.abs().max_element() > bound);
    out_of_range || crate::scene::validate::triangle_has_area(a, b, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_keep_the_winding() {
        // A quad 0-1-2-3 counter-clockwise: strip order 0, 1, 3, 2; fan order 0, 1, 2, 3.
        assert_eq!(triangulate(Mode::TriangleStrip, &[0, 1, 3, 2]).unwrap(), vec![[0, 1, 3], [1, 2, 3]]);
        assert_eq!(triangulate(Mode::TriangleFan, &[0, 1, 2, 3]).unwrap(), vec![[1, 2, 0], [2, 3, 0]]);
        assert_eq!(triangulate(Mode::TriangleStrip, &[0, 1]).unwrap(), Vec::<[u32; 3]>::new());
        assert!(triangulate(Mode::Triangles, &[0, 1, 2, 3]).is_err());
    }

    #[test]
    fn zero_area() {
        let (o, x, y) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert!(has_area([o, x, y]));
        assert!(!has_area([o, x, x * 2.0]));
        assert!(!has_area([o, o, y]));
        assert!(!has_area([o, o, o]));
    }
}
