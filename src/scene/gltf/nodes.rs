//! The node hierarchy flattened: every node of the imported glTF scene with its world
//! transform (the product of its ancestors' matrix or TRS transforms) and its inherited
//! radioray source mark.

use glam::Mat4;

use super::extras::source_mark;
use super::warnings::{Kind, Warnings};

/// A node placed in the world.
pub struct Placed<'a> {
    pub node: gltf::Node<'a>,
    pub world: Mat4,
    /// `extras.radioray.source` of the node or its nearest marked ancestor.
    pub source: Option<bool>,
}

/// `node 3 ('Cube')` or `node 3`.
pub fn label(node: &gltf::Node) -> String {
    match node.name() {
        Some(name) => format!("node {} ('{name}')", node.index()),
        None => format!("node {}", node.index()),
    }
}

/// A DAG of shared nodes (invalid glTF, but it parses) could place exponentially many.
const MAX_PLACED: usize = 1_000_000;
/// The traversal recurses; a deeper chain is refused rather than overflowing the stack.
const MAX_DEPTH: usize = 512;

static NODE_EXTENSIONS: Kind = Kind {
    what: "node extensions radioray does not read",
    then: "ignored (EXT_mesh_gpu_instancing's instances, for one, are not imported)",
};
static OTHER_SCENES: Kind = Kind {
    what: "scenes besides the imported one",
    then: "not imported (the file's default scene, else its first, is)",
};

/// Every node of the default scene (else the first scene; with no scenes, every node
/// that is no node's child), parents before children.
pub fn flatten<'a>(doc: &'a gltf::Document, warnings: &mut Warnings) -> Result<Vec<Placed<'a>>, String> {
    let chosen = doc.default_scene().or_else(|| doc.scenes().next());
    let roots: Vec<gltf::Node<'a>> = match &chosen {
        Some(scene) => {
            for other in doc.scenes().filter(|s| s.index() != scene.index()) {
                warnings.add(&OTHER_SCENES, other.name().map_or(format!("scene {}", other.index()), str::to_string));
            }
            scene.nodes().collect()
        }
        None => {
            let mut is_child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut out = Vec::new();
    let mut path = Vec::new();
    for root in roots {
        visit(root, Mat4::IDENTITY, None, &mut path, &mut out, warnings)?;
    }
    Ok(out)
}

fn visit<'a>(
    node: gltf::Node<'a>,
    parent: Mat4,
    inherited: Option<bool>,
    path: &mut Vec<usize>,
    out: &mut Vec<Placed<'a>>,
    warnings: &mut Warnings,
) -> Result<(), String> {
    if path.contains(&node.index()) {
        return Err(format!("{}: the node hierarchy has a cycle (a node is its own ancestor)", label(&node)));
    }
    if path.len() >= MAX_DEPTH {
        return Err(format!("{}: the node hierarchy is deeper than {MAX_DEPTH} levels", label(&node)));
    }
    if out.len() >= MAX_PLACED {
        return Err(format!(
            "the node hierarchy places more than {MAX_PLACED} nodes (nodes shared by several parents?)"
        ));
    }
    let local = Mat4::from_cols_array_2d(&node.transform().matrix());
    if !local.is_finite() {
        return Err(format!("{}: its transform has a NaN or infinite entry", label(&node)));
    }
    let world = parent * local;
    let source = source_mark(node.extras(), &label(&node))?.or(inherited);
    // KHR_lights_punctual is parsed by the gltf crate; the others arrive here by name.
    for ext in node.extensions().into_iter().flat_map(|e| e.keys()) {
        warnings.add(&NODE_EXTENSIONS, format!("{}: {ext}", label(&node)));
    }
    path.push(node.index());
    out.push(Placed { node: node.clone(), world, source });
    for child in node.children() {
        visit(child, world, source, path, out, warnings)?;
    }
    path.pop();
    Ok(())
}
