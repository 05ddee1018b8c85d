//! Each kernel's bindings, read from its compiled SPIR-V, against the list its Rust module
//! creates the pipeline with: the same binding numbers, all in set 0, every one a storage
//! buffer but the ray-query variants' TLAS. A binding the shader declares and the host does
//! not bind (or the reverse) fails here, by name, rather than as a validation message in
//! whichever test first dispatches that kernel with that feature on.
//!
//! The SPIR-V is read word by word (OpDecorate, OpVariable), not through naga, because
//! naga cannot parse the ray-query variants.

use std::collections::{BTreeMap, BTreeSet};

use radioray::gpu::constants::binding;
use radioray::gpu::shaders;

const OP_VARIABLE: u32 = 59;
const OP_DECORATE: u32 = 71;
const DECORATION_BINDING: u32 = 33;
const DECORATION_DESCRIPTOR_SET: u32 = 34;
const STORAGE_CLASS_UNIFORM_CONSTANT: u32 = 0;
const STORAGE_CLASS_STORAGE_BUFFER: u32 = 12;

/// (binding number → (descriptor set, storage class)) of every resource the module declares.
fn reflect(name: &str, spirv: &[u8]) -> BTreeMap<u32, (u32, u32)> {
    assert_eq!(spirv.len() % 4, 0, "{name}: SPIR-V is not whole words");
    let words: Vec<u32> = spirv.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(words[0], 0x0723_0203, "{name}: not SPIR-V");
    let (mut bindings, mut sets, mut classes) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    let mut i = 5;
    while i < words.len() {
        let (count, opcode) = ((words[i] >> 16) as usize, words[i] & 0xffff);
        assert!(count > 0 && i + count <= words.len(), "{name}: malformed instruction at word {i}");
        let operands = &words[i + 1..i + count];
        match opcode {
            OP_DECORATE if operands[1] == DECORATION_BINDING => {
                bindings.insert(operands[0], operands[2]);
            }
            OP_DECORATE if operands[1] == DECORATION_DESCRIPTOR_SET => {
                sets.insert(operands[0], operands[2]);
            }
            OP_VARIABLE => {
                classes.insert(operands[1], operands[2]);
            }
            _ => {}
        }
        i += count;
    }
    let mut out = BTreeMap::new();
    for (id, number) in bindings {
        let set = *sets.get(&id).unwrap_or_else(|| panic!("{name}: binding {number} has no descriptor set"));
        let class = *classes.get(&id).unwrap_or_else(|| panic!("{name}: binding {number} decorates no variable"));
        assert!(out.insert(number, (set, class)).is_none(), "{name}: two resources at binding {number}");
    }
    out
}

/// Every kernel with the binding list its module creates it with.
fn kernels() -> Vec<(&'static str, &'static [u8], Vec<u32>)> {
    vec![
        (
            "pass1_vertex_radiosity",
            shaders::PASS1_VERTEX_RADIOSITY,
            radioray::radiosity::pass1_vertex_radiosity::bindings(),
        ),
        ("pass1_photons", shaders::PASS1_PHOTONS, radioray::radiosity::pass1_photons::bindings()),
        ("reduce_energy", shaders::REDUCE_ENERGY, radioray::radiosity::reduce_energy::BINDINGS.to_vec()),
        ("vertex_gather", shaders::VERTEX_GATHER, radioray::radiosity::vertex_gather::bindings()),
        ("pass2_whitted", shaders::PASS2_WHITTED, radioray::render::pass2_whitted::bindings()),
        ("path_reference", shaders::PATH_REFERENCE, radioray::render::path_reference::bindings()),
        ("probe", shaders::PROBE, radioray::render::probe::bindings()),
        ("bench_rays", shaders::BENCH_RAYS, radioray::bench::rays::bindings()),
        ("view_present", shaders::VIEW_PRESENT, radioray::view::present::BINDINGS.to_vec()),
    ]
}

fn check(name: &str, spirv: &[u8], host: &[u32], tlas: Option<u32>) {
    let declared = reflect(name, spirv);
    let host_set: BTreeSet<u32> = host.iter().copied().collect();
    assert_eq!(host_set.len(), host.len(), "{name}: the host lists a binding twice: {host:?}");
    let shader_set: BTreeSet<u32> = declared.keys().copied().collect();
    assert_eq!(
        shader_set,
        host_set,
        "{name}: the shader declares bindings {shader_set:?}, its module creates the pipeline with {host_set:?} \
         (only in the shader: {:?}; only on the host: {:?})",
        shader_set.difference(&host_set).collect::<Vec<_>>(),
        host_set.difference(&shader_set).collect::<Vec<_>>()
    );
    for (number, (set, class)) in declared {
        assert_eq!(set, 0, "{name}: binding {number} is in set {set}; the kernels use set 0 only");
        let want = if Some(number) == tlas { STORAGE_CLASS_UNIFORM_CONSTANT } else { STORAGE_CLASS_STORAGE_BUFFER };
        assert_eq!(class, want, "{name}: binding {number} has storage class {class}, the host binds {want}");
    }
}

#[test]
fn every_kernel_declares_exactly_the_bindings_its_module_binds() {
    let kernels = kernels();
    // Every module in shaders::ALL is listed here.
    for (name, _) in shaders::ALL {
        assert!(kernels.iter().any(|(k, _, _)| k == name), "{name}: no binding list in this test");
    }
    for (name, spirv, host) in &kernels {
        check(name, spirv, host, None);
    }
}

#[test]
fn every_ray_query_variant_adds_the_tlas_and_the_primitive_map() {
    let kernels = kernels();
    for (base, variant, spirv) in shaders::RAYQUERY {
        let (_, _, host) = kernels.iter().find(|(k, _, _)| k == base).unwrap_or_else(|| panic!("{base}: not listed"));
        // The list KernelCache::get creates a ray-query variant with.
        let with_accel = shaders::variant_bindings(host, shaders::Variant::RayQuery);
        assert!(with_accel.contains(&binding::TLAS) && with_accel.contains(&binding::SCENE_ADDRESSES));
        check(variant, spirv, &with_accel, Some(binding::TLAS));
    }
}

#[test]
fn every_device_address_variant_reads_the_scene_arrays_through_their_addresses() {
    let kernels = kernels();
    for (base, variant, spirv) in shaders::ADDRESSES {
        let (_, _, host) = kernels.iter().find(|(k, _, _)| k == base).unwrap_or_else(|| panic!("{base}: not listed"));
        // Each of these kernels binds the nodes and primitives in its bound build.
        assert!(host.contains(&binding::NODES) && host.contains(&binding::PRIMITIVES), "{base}: {host:?}");
        let addressed = shaders::variant_bindings(host, shaders::Variant::Addresses);
        for b in shaders::ADDRESSED_BINDINGS {
            assert!(!addressed.contains(&b), "{variant}: still binds {b}");
        }
        check(variant, spirv, &addressed, None);
    }
    // Every kernel that traces rays has both variants.
    let names = |t: &[(&str, &str, &[u8])]| t.iter().map(|(b, _, _)| b.to_string()).collect::<BTreeSet<_>>();
    assert_eq!(names(shaders::ADDRESSES), names(shaders::RAYQUERY));
}
