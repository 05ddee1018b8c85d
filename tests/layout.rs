//! The host's #[repr(C)] structs against the shaders' structs, read from the compiled
//! SPIR-V with naga: same size and the same offset for every member, in every module
//! that declares the struct. Also checks that every module parses and validates.

use std::collections::HashMap;
use std::mem::{offset_of, size_of};

use radioray::gpu::layout::*;
use radioray::gpu::shaders;

/// (GLSL struct name, host size, [(member name, host offset)]).
type HostStruct = (&'static str, usize, Vec<(&'static str, usize)>);

fn host_structs() -> Vec<HostStruct> {
    vec![
        (
            "BvhNode",
            size_of::<GpuBvhNode>(),
            vec![
                ("xy0", offset_of!(GpuBvhNode, xy0)),
                ("xy1", offset_of!(GpuBvhNode, xy1)),
                ("z01", offset_of!(GpuBvhNode, z01)),
                ("children", offset_of!(GpuBvhNode, children)),
                ("_pad0", offset_of!(GpuBvhNode, _pad)),
                ("_pad1", offset_of!(GpuBvhNode, _pad) + 4),
            ],
        ),
        (
            "Primitive",
            size_of::<GpuPrimitive>(),
            vec![
                ("p0", offset_of!(GpuPrimitive, p0)),
                ("p1", offset_of!(GpuPrimitive, p1)),
                ("p2", offset_of!(GpuPrimitive, p2)),
                ("kind", offset_of!(GpuPrimitive, kind)),
                ("material", offset_of!(GpuPrimitive, material)),
                ("face", offset_of!(GpuPrimitive, face)),
                ("object", offset_of!(GpuPrimitive, object)),
            ],
        ),
        (
            "Material",
            size_of::<GpuMaterial>(),
            vec![
                ("diffuse", offset_of!(GpuMaterial, diffuse)),
                ("emission", offset_of!(GpuMaterial, emission)),
                ("mirror", offset_of!(GpuMaterial, mirror)),
                ("transmission", offset_of!(GpuMaterial, transmission)),
                ("albedo", offset_of!(GpuMaterial, albedo)),
            ],
        ),
        (
            "Texture",
            size_of::<GpuTexture>(),
            vec![
                ("offset", offset_of!(GpuTexture, offset)),
                ("width", offset_of!(GpuTexture, width)),
                ("height", offset_of!(GpuTexture, height)),
                ("_pad", offset_of!(GpuTexture, _pad)),
            ],
        ),
        (
            "TriangleUv",
            size_of::<GpuTriangleUv>(),
            vec![("ab", offset_of!(GpuTriangleUv, ab)), ("c", offset_of!(GpuTriangleUv, c))],
        ),
        (
            "Source",
            size_of::<GpuSource>(),
            vec![
                ("vertices", offset_of!(GpuSource, vertices)),
                ("normal_area", offset_of!(GpuSource, normal_area)),
                ("radiosity", offset_of!(GpuSource, radiosity)),
                ("vertex_count", offset_of!(GpuSource, vertex_count)),
                ("face", offset_of!(GpuSource, face)),
                ("object", offset_of!(GpuSource, object)),
                ("_pad", offset_of!(GpuSource, _pad)),
            ],
        ),
        (
            "PointLight",
            size_of::<GpuPointLight>(),
            vec![
                ("position", offset_of!(GpuPointLight, position)),
                ("intensity", offset_of!(GpuPointLight, intensity)),
            ],
        ),
        (
            "Frame",
            size_of::<GpuFrame>(),
            vec![
                ("eye", offset_of!(GpuFrame, eye)),
                ("forward", offset_of!(GpuFrame, forward)),
                ("right", offset_of!(GpuFrame, right)),
                ("up", offset_of!(GpuFrame, up)),
                ("width", offset_of!(GpuFrame, width)),
                ("height", offset_of!(GpuFrame, height)),
                ("spp", offset_of!(GpuFrame, spp)),
                ("max_depth", offset_of!(GpuFrame, max_depth)),
                ("seed", offset_of!(GpuFrame, seed)),
                ("shadow_rays", offset_of!(GpuFrame, shadow_rays)),
                ("shadow_grid_m", offset_of!(GpuFrame, shadow_grid_m)),
                ("shadow_grid_n", offset_of!(GpuFrame, shadow_grid_n)),
                ("pixel_grid_m", offset_of!(GpuFrame, pixel_grid_m)),
                ("pixel_grid_n", offset_of!(GpuFrame, pixel_grid_n)),
                ("source_count", offset_of!(GpuFrame, source_count)),
                ("point_light_count", offset_of!(GpuFrame, point_light_count)),
                ("gather_rays", offset_of!(GpuFrame, gather_rays)),
                ("_pad0", offset_of!(GpuFrame, _pad)),
                ("_pad1", offset_of!(GpuFrame, _pad) + 4),
                ("_pad2", offset_of!(GpuFrame, _pad) + 8),
            ],
        ),
        (
            "Tile",
            size_of::<GpuTile>(),
            vec![
                ("x0", offset_of!(GpuTile, x0)),
                ("y0", offset_of!(GpuTile, y0)),
                ("width", offset_of!(GpuTile, width)),
                ("height", offset_of!(GpuTile, height)),
            ],
        ),
        (
            "SamplePoint",
            size_of::<GpuSamplePoint>(),
            vec![
                ("position", offset_of!(GpuSamplePoint, position)),
                ("normal", offset_of!(GpuSamplePoint, normal)),
                ("face", offset_of!(GpuSamplePoint, face)),
                ("material", offset_of!(GpuSamplePoint, material)),
                ("_pad0", offset_of!(GpuSamplePoint, _pad)),
                ("_pad1", offset_of!(GpuSamplePoint, _pad) + 4),
            ],
        ),
        (
            "Face",
            size_of::<GpuFace>(),
            vec![
                ("rho_area", offset_of!(GpuFace, rho_area)),
                ("shot", offset_of!(GpuFace, shot)),
                ("first_sample", offset_of!(GpuFace, first_sample)),
                ("sample_count", offset_of!(GpuFace, sample_count)),
                ("shoot_step", offset_of!(GpuFace, shoot_step)),
                ("shoot_side", offset_of!(GpuFace, shoot_side)),
            ],
        ),
        (
            "EnergySums",
            size_of::<GpuEnergySums>(),
            vec![
                ("rho_area", offset_of!(GpuEnergySums, rho_area)),
                ("value_area", offset_of!(GpuEnergySums, value_area)),
                ("rho_value_area", offset_of!(GpuEnergySums, rho_value_area)),
            ],
        ),
        (
            "Pass1Params",
            size_of::<GpuPass1Params>(),
            vec![
                ("shooter", offset_of!(GpuPass1Params, shooter)),
                ("sample_count", offset_of!(GpuPass1Params, sample_count)),
                ("step", offset_of!(GpuPass1Params, step)),
                ("seed", offset_of!(GpuPass1Params, seed)),
            ],
        ),
        (
            "PhotonParams",
            size_of::<GpuPhotonParams>(),
            vec![
                ("fixed_scale", offset_of!(GpuPhotonParams, fixed_scale)),
                ("shooter", offset_of!(GpuPhotonParams, shooter)),
                ("step", offset_of!(GpuPhotonParams, step)),
                ("seed", offset_of!(GpuPhotonParams, seed)),
                ("photon_count", offset_of!(GpuPhotonParams, photon_count)),
                ("flags", offset_of!(GpuPhotonParams, flags)),
                ("first_photon", offset_of!(GpuPhotonParams, first_photon)),
                ("caustic_first", offset_of!(GpuPhotonParams, caustic_first)),
                ("caustic_slots", offset_of!(GpuPhotonParams, caustic_slots)),
            ],
        ),
        (
            "CausticRecord",
            size_of::<GpuCausticRecord>(),
            vec![
                ("position_normal", offset_of!(GpuCausticRecord, position_normal)),
                ("power_patch", offset_of!(GpuCausticRecord, power_patch)),
            ],
        ),
        (
            "CausticGrid",
            size_of::<GpuCausticGrid>(),
            vec![
                ("cell", offset_of!(GpuCausticGrid, cell)),
                ("mask", offset_of!(GpuCausticGrid, mask)),
                ("photons", offset_of!(GpuCausticGrid, photons)),
                ("_pad", offset_of!(GpuCausticGrid, _pad)),
            ],
        ),
        (
            "CausticCell",
            size_of::<GpuCausticCell>(),
            vec![
                ("key", offset_of!(GpuCausticCell, key)),
                ("first", offset_of!(GpuCausticCell, first)),
                ("count", offset_of!(GpuCausticCell, count)),
                ("_pad0", offset_of!(GpuCausticCell, _pad)),
                ("_pad1", offset_of!(GpuCausticCell, _pad) + 4),
            ],
        ),
        (
            "CausticPhoton",
            size_of::<GpuCausticPhoton>(),
            vec![
                ("position_radius", offset_of!(GpuCausticPhoton, position_radius)),
                ("power_normal", offset_of!(GpuCausticPhoton, power_normal)),
            ],
        ),
        (
            "FaceIndirect",
            size_of::<GpuFaceIndirect>(),
            vec![
                ("total", offset_of!(GpuFaceIndirect, total)),
                ("beyond_first", offset_of!(GpuFaceIndirect, beyond_first)),
            ],
        ),
        (
            "FacePatches",
            size_of::<GpuFacePatches>(),
            vec![
                ("origin", offset_of!(GpuFacePatches, origin)),
                ("first_patch", offset_of!(GpuFacePatches, first_patch)),
                ("axis_u", offset_of!(GpuFacePatches, axis_u)),
                ("cells_u", offset_of!(GpuFacePatches, cells_u)),
                ("axis_v", offset_of!(GpuFacePatches, axis_v)),
                ("cells_v", offset_of!(GpuFacePatches, cells_v)),
            ],
        ),
        (
            "PatchIndirect",
            size_of::<GpuPatchIndirect>(),
            vec![
                ("power_area", offset_of!(GpuPatchIndirect, power_area)),
                ("centre", offset_of!(GpuPatchIndirect, centre)),
                ("links", offset_of!(GpuPatchIndirect, links)),
            ],
        ),
        (
            "PatchModel",
            size_of::<GpuPatchModel>(),
            vec![("irradiance", offset_of!(GpuPatchModel, irradiance)), ("shot", offset_of!(GpuPatchModel, shot))],
        ),
        (
            "ReduceParams",
            size_of::<GpuReduceParams>(),
            vec![
                ("ambient", offset_of!(GpuReduceParams, ambient)),
                ("photon_unit", offset_of!(GpuReduceParams, photon_unit)),
                ("mode", offset_of!(GpuReduceParams, mode)),
                ("count", offset_of!(GpuReduceParams, count)),
                ("in_offset", offset_of!(GpuReduceParams, in_offset)),
                ("out_offset", offset_of!(GpuReduceParams, out_offset)),
            ],
        ),
        (
            "ViewPresent",
            size_of::<GpuViewPresent>(),
            vec![
                ("width", offset_of!(GpuViewPresent, width)),
                ("height", offset_of!(GpuViewPresent, height)),
                ("restart", offset_of!(GpuViewPresent, restart)),
                ("bgra", offset_of!(GpuViewPresent, bgra)),
                ("frame_scale", offset_of!(GpuViewPresent, frame_scale)),
                ("display_scale", offset_of!(GpuViewPresent, display_scale)),
                ("_pad0", offset_of!(GpuViewPresent, _pad)),
                ("_pad1", offset_of!(GpuViewPresent, _pad) + 4),
            ],
        ),
        (
            "PathParams",
            size_of::<GpuPathParams>(),
            vec![
                ("x0", offset_of!(GpuPathParams, x0)),
                ("y0", offset_of!(GpuPathParams, y0)),
                ("width", offset_of!(GpuPathParams, width)),
                ("height", offset_of!(GpuPathParams, height)),
                ("first_sample", offset_of!(GpuPathParams, first_sample)),
                ("sample_count", offset_of!(GpuPathParams, sample_count)),
                ("_pad0", offset_of!(GpuPathParams, _pad)),
                ("_pad1", offset_of!(GpuPathParams, _pad) + 4),
            ],
        ),
        (
            "BenchRay",
            size_of::<GpuBenchRay>(),
            vec![("origin", offset_of!(GpuBenchRay, origin)), ("direction", offset_of!(GpuBenchRay, direction))],
        ),
        (
            "RayBenchParams",
            size_of::<GpuRayBenchParams>(),
            vec![
                ("count", offset_of!(GpuRayBenchParams, count)),
                ("row", offset_of!(GpuRayBenchParams, row)),
                ("_pad0", offset_of!(GpuRayBenchParams, _pad)),
                ("_pad1", offset_of!(GpuRayBenchParams, _pad) + 4),
            ],
        ),
        (
            "ProbeQuery",
            size_of::<GpuProbeQuery>(),
            vec![("a", offset_of!(GpuProbeQuery, a)), ("b", offset_of!(GpuProbeQuery, b))],
        ),
        (
            "ProbeParams",
            size_of::<GpuProbeParams>(),
            vec![
                ("mode", offset_of!(GpuProbeParams, mode)),
                ("count", offset_of!(GpuProbeParams, count)),
                ("source", offset_of!(GpuProbeParams, source)),
                ("seed", offset_of!(GpuProbeParams, seed)),
            ],
        ),
    ]
}

/// Struct name → (size, [(member, offset)]) of every named struct in a module.
fn reflect(module: &naga::Module) -> HashMap<String, (u32, Vec<(String, u32)>)> {
    let mut out = HashMap::new();
    for (_, ty) in module.types.iter() {
        if let (Some(name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner) {
            let members = members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect();
            out.insert(name.clone(), (*span, members));
        }
    }
    out
}

fn parse(name: &str, spirv: &[u8]) -> naga::Module {
    naga::front::spv::parse_u8_slice(spirv, &naga::front::spv::Options::default())
        .unwrap_or_else(|e| panic!("naga cannot parse {name}.spv: {e:?}"))
}

#[test]
fn every_module_parses_and_validates() {
    for (name, spirv) in shaders::ALL {
        let module = parse(name, spirv);
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.spv does not validate: {e:?}"));
    }
}

#[test]
fn host_and_shader_structs_agree() {
    let host = host_structs();
    let mut checked = HashMap::<&str, usize>::new();
    for (module_name, spirv) in shaders::ALL {
        let reflected = reflect(&parse(module_name, spirv));
        for (name, size, members) in &host {
            let Some((shader_size, shader_members)) = reflected.get(*name) else { continue };
            *checked.entry(name).or_default() += 1;
            // A struct in an unsized array has its stride as its size; members must match one to one.
            assert_eq!(
                *shader_size as usize, *size,
                "{module_name}: struct {name}: shader size {shader_size}, host size {size}"
            );
            let shader: Vec<(&str, usize)> = shader_members.iter().map(|(n, o)| (n.as_str(), *o as usize)).collect();
            assert_eq!(
                &shader, members,
                "{module_name}: struct {name}: members (name, offset) differ between shader and host"
            );
        }
    }
    // Every host struct must be seen in at least one module, or the test checks nothing for it.
    for (name, _, _) in &host {
        assert!(checked.get(name).copied().unwrap_or(0) > 0, "struct {name} is declared by no shader module");
    }
}

/// Struct name → [(member, Offset)] from a module's raw SPIR-V (OpName, OpMemberName,
/// OpMemberDecorate … Offset): enough to compare the ray-query variants, which naga cannot
/// parse (it has no ray-query instructions), with the modules it checked above.
fn raw_offsets(spirv: &[u8]) -> HashMap<String, Vec<(String, u32)>> {
    let words: Vec<u32> = spirv.chunks(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    assert_eq!(words.first(), Some(&0x0723_0203), "not SPIR-V");
    let text = |w: &[u32]| -> String {
        let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).take_while(|&b| b != 0).collect();
        String::from_utf8_lossy(&bytes).into_owned()
    };
    let (mut names, mut members, mut offsets) =
        (HashMap::new(), HashMap::new(), HashMap::<u32, Vec<(u32, u32)>>::new());
    let mut i = 5;
    while i < words.len() {
        let (count, op) = ((words[i] >> 16) as usize, words[i] & 0xffff);
        let w = &words[i..i + count.max(1)];
        match op {
            5 => {
                names.insert(w[1], text(&w[2..]));
            }
            6 => {
                members.insert((w[1], w[2]), text(&w[3..]));
            }
            // OpMemberDecorate target member Offset(35) value
            72 if w[3] == 35 => offsets.entry(w[1]).or_default().push((w[2], w[4])),
            _ => {}
        }
        i += count.max(1);
    }
    offsets
        .into_iter()
        .filter_map(|(id, mut list)| {
            list.sort();
            let name = names.get(&id)?.clone();
            Some((
                name,
                list.into_iter().map(|(m, o)| (members.get(&(id, m)).cloned().unwrap_or_default(), o)).collect(),
            ))
        })
        .collect()
}

#[test]
fn ray_query_variants_declare_the_same_structs() {
    // Every `_rq` module is its kernel compiled again with rayquery.glsl in place of the
    // compute traversal: each struct it shares with its twin has the same member offsets.
    for (base, rq_name, rq) in shaders::RAYQUERY {
        let (_, twin) =
            shaders::ALL.iter().find(|(n, _)| n == base).unwrap_or_else(|| panic!("{rq_name}: no twin {base}"));
        let (a, b) = (raw_offsets(twin), raw_offsets(rq));
        let mut shared = 0;
        for (name, members) in &b {
            if let Some(theirs) = a.get(name) {
                assert_eq!(members, theirs, "{rq_name}: struct {name} differs from {base}'s");
                shared += 1;
            }
        }
        assert!(shared >= 3, "{rq_name}: only {shared} structs in common with {base}");
        assert!(b.contains_key("Primitive"), "{rq_name}: no Primitive struct");
    }
}

#[test]
fn device_address_variants_declare_the_same_structs_and_the_host_addresses() {
    // Every `_da` module is its kernel compiled again reading the scene's arrays through
    // device addresses: the structs it shares with its twin have the same offsets, and its
    // SceneAddresses (which no naga-readable module declares) is the host's.
    let host = vec![
        ("nodes".to_string(), offset_of!(GpuSceneAddresses, nodes) as u32),
        ("primitives".to_string(), offset_of!(GpuSceneAddresses, primitives) as u32),
        ("uvs".to_string(), offset_of!(GpuSceneAddresses, uvs) as u32),
        ("texels".to_string(), offset_of!(GpuSceneAddresses, texels) as u32),
        ("triangle_nodes".to_string(), offset_of!(GpuSceneAddresses, triangle_nodes) as u32),
        ("node_indirect".to_string(), offset_of!(GpuSceneAddresses, node_indirect) as u32),
    ];
    assert_eq!(size_of::<GpuSceneAddresses>(), 48);
    for table in [shaders::ADDRESSES, shaders::RAYQUERY] {
        for (base, name, module) in table {
            let (_, twin) =
                shaders::ALL.iter().find(|(n, _)| n == base).unwrap_or_else(|| panic!("{name}: no twin {base}"));
            let (a, b) = (raw_offsets(twin), raw_offsets(module));
            for (struct_name, members) in &b {
                if let Some(theirs) = a.get(struct_name) {
                    assert_eq!(members, theirs, "{name}: struct {struct_name} differs from {base}'s");
                }
            }
            assert_eq!(b.get("SceneAddresses"), Some(&host), "{name}: SceneAddresses differs from GpuSceneAddresses");
            assert!(b.contains_key("Primitive"), "{name}: no Primitive struct");
        }
    }
}

/// The photon bins' classes, totals and flags and the reduction's modes are written twice,
/// as `#define`s in shaders/common/layout.glsl and as constants in src/gpu/layout.rs: every
/// such define of the shader file agrees with its constant, and none is left unchecked.
#[test]
fn photon_and_reduction_defines_match_the_host_constants() {
    use radioray::gpu::layout::{photon, photon_flag, reduce_mode};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/common/layout.glsl");
    let text = std::fs::read_to_string(&path).expect("layout.glsl");
    let defines: HashMap<&str, &str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("#define "))
        .filter_map(|l| l.split_once(' '))
        .map(|(name, value)| (name, value.trim()))
        .collect();
    let host: &[(&str, u32)] = &[
        ("PHOTON_DIRECT", photon::DIRECT),
        ("PHOTON_FIRST_BOUNCE", photon::FIRST_BOUNCE),
        ("PHOTON_LATER", photon::LATER),
        ("PHOTON_LAST_FLIGHT", photon::LAST_FLIGHT),
        ("PHOTON_CLASSES", photon::CLASSES),
        ("PHOTON_EMITTED", photon::EMITTED),
        ("PHOTON_ESCAPED", photon::ESCAPED),
        ("PHOTON_ABSORBED", photon::ABSORBED),
        ("PHOTON_PASSED", photon::PASSED),
        ("PHOTON_IN_FLIGHT", photon::IN_FLIGHT),
        ("PHOTON_CAPPED", photon::CAPPED),
        ("PHOTON_FLIGHT_BEFORE_LAST", photon::FLIGHT_BEFORE_LAST),
        ("PHOTON_FLIGHT_LAST", photon::FLIGHT_LAST),
        ("PHOTON_ROULETTE_LOST", photon::ROULETTE_LOST),
        ("PHOTON_ROULETTE_GAINED", photon::ROULETTE_GAINED),
        ("PHOTON_SPECIALS", photon::SPECIALS),
        ("PHOTON_FLIGHTS", photon::FLIGHTS),
        ("PHOTON_MAX_FLIGHTS", photon::MAX_FLIGHTS),
        ("PHOTON_MAX_SEGMENTS", photon::MAX_SEGMENTS),
        ("PATCH_INDIRECT", photon::PATCH_INDIRECT),
        ("PATCH_LAST_FLIGHT", photon::PATCH_LAST_FLIGHT),
        ("PATCH_SQUARES", photon::PATCH_SQUARES),
        ("PATCH_DIRECT", photon::PATCH_DIRECT),
        ("PATCH_DIRECT_SQUARES", photon::PATCH_DIRECT_SQUARES),
        ("PATCH_LAST_SQUARES", photon::PATCH_LAST_SQUARES),
        ("PATCH_CLASSES", photon::PATCH_CLASSES),
        ("PHOTON_FLAG_VERTEX_STEP", photon_flag::VERTEX_STEP),
        ("PHOTON_FLAG_DROP_ONE", photon_flag::DROP_ONE),
        ("REDUCE_FACES", reduce_mode::FACES),
        ("REDUCE_PARTIALS", reduce_mode::PARTIALS),
        ("REDUCE_INDIRECT", reduce_mode::INDIRECT),
        ("REDUCE_PHOTON_INDIRECT", reduce_mode::PHOTON_INDIRECT),
    ];
    for (name, value) in host {
        let shader = defines.get(name).unwrap_or_else(|| panic!("layout.glsl has no #define {name}"));
        assert_eq!(*shader, format!("{value}u"), "{name}: the shader says {shader}, the host {value}");
    }
    // REDUCE_WORKGROUP is a plain integer (a local size); PATCH_SQUARE_SCALE a float.
    assert_eq!(defines.get("REDUCE_WORKGROUP"), Some(&reduce_mode::WORKGROUP.to_string().as_str()));
    let scale: f64 = defines["PATCH_SQUARE_SCALE"].parse().expect("PATCH_SQUARE_SCALE");
    assert!(
        (scale / photon::PATCH_SQUARE_SCALE - 1.0).abs() < 1e-12,
        "PATCH_SQUARE_SCALE: {scale} against {}",
        photon::PATCH_SQUARE_SCALE
    );
    let checked: Vec<&str> = host.iter().map(|(n, _)| *n).chain(["REDUCE_WORKGROUP", "PATCH_SQUARE_SCALE"]).collect();
    let unchecked: Vec<&&str> = defines
        .keys()
        .filter(|n| n.starts_with("PHOTON_") || n.starts_with("PATCH_") || n.starts_with("REDUCE_"))
        .filter(|n| !checked.contains(n))
        .collect();
    assert!(unchecked.is_empty(), "layout.glsl defines {unchecked:?} that no host constant is checked against");
}
