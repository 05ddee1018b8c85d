//! Compiles every `shaders/*.comp` to SPIR-V with the glslang crate, so `cargo build`
//! needs no system tool. `#include "file"` is expanded here (each file once) with
//! `#line` directives, so a shader error fails the build and names file:line.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

// The constants host and shaders share (one definition, in the crate's own source).
#[path = "src/gpu/constants.rs"]
#[allow(dead_code)]
mod constants;

fn main() {
    let shader_dir = Path::new("shaders");
    println!("cargo:rerun-if-changed=shaders");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let compiler = glslang::Compiler::acquire().expect("glslang failed to initialise");
    println!("cargo:rerun-if-changed=src/gpu/constants.rs");
    std::fs::write(out_dir.join(GENERATED_HEADER), constants::glsl_header()).expect("write the constants header");

    let mut entries: Vec<PathBuf> = std::fs::read_dir(shader_dir)
        .expect("shaders/ directory is missing")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for dir in entries.iter().filter(|p| p.is_dir()) {
        for f in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            println!("cargo:rerun-if-changed={}", f.path().display());
        }
    }

    let mut failed = false;
    for path in entries.iter().filter(|p| p.extension().is_some_and(|e| e == "comp")) {
        println!("cargo:rerun-if-changed={}", path.display());
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        // Every kernel that traces rays (includes bvh.glsl) is compiled three times: NAME.spv
        // binds the scene's arrays as storage buffers (devices without bufferDeviceAddress),
        // `NAME_da.spv` reads them through device addresses (scene_buffers.glsl), and
        // `NAME_rq.spv` does too with trace_closest / trace_any as VK_KHR_ray_query
        // (rayquery.glsl), for `--accel rayquery`.
        let variants = match expand(path) {
            Ok((_, traces)) if traces => vec![
                (name.clone(), Variant::default()),
                (format!("{name}_da"), Variant { ray_query: false, addresses: true }),
                (format!("{name}_rq"), Variant { ray_query: true, addresses: true }),
            ],
            _ => vec![(name.clone(), Variant::default())],
        };
        for (out_name, variant) in variants {
            match compile(compiler, path, variant) {
                Ok(words) => {
                    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                    std::fs::write(out_dir.join(format!("{out_name}.spv")), bytes).expect("write SPIR-V");
                }
                Err(message) => {
                    // One line per diagnostic, in the `file:line: message` form editors understand.
                    for line in message.lines().filter(|l| !l.trim().is_empty()) {
                        println!("cargo:warning={out_name}: {line}");
                    }
                    eprintln!("{message}");
                    failed = true;
                }
            }
        }
    }
    if failed {
        panic!("shader compilation failed (see the file:line messages above)");
    }
}

/// What a kernel's variant is compiled with (see main).
#[derive(Clone, Copy, Default)]
struct Variant {
    ray_query: bool,
    addresses: bool,
}

fn compile(compiler: &glslang::Compiler, path: &Path, variant: Variant) -> Result<Vec<u32>, String> {
    let (mut source, _) = expand(path)?;
    // After the #version line (and the line-directive extension expand() puts second).
    let at = source.match_indices('\n').nth(1).map_or(source.len(), |(i, _)| i + 1);
    if variant.ray_query {
        source.insert_str(at, "#extension GL_EXT_ray_query : require\n#define ACCEL_RAYQUERY 1\n");
    }
    if variant.addresses {
        source.insert_str(
            at,
            "#extension GL_EXT_buffer_reference : require\n#extension GL_EXT_buffer_reference_uvec2 : require\n\
             #define SCENE_ADDRESSES 1\n",
        );
    }
    let source = glslang::ShaderSource::from(source);
    let options = glslang::CompilerOptions {
        source_language: glslang::SourceLanguage::GLSL,
        target: glslang::Target::Vulkan {
            version: glslang::VulkanVersion::Vulkan1_2,
            // SPIR-V 1.3: from 1.4 on glslang copies structs out of buffers with OpCopyLogical,
            // which naga (the layout test's reader) does not parse; nothing here needs 1.4.
            // The ray-query variants stay at 1.3 too: SPV_KHR_ray_query is an extension of
            // SPIR-V 1.0 on (naga cannot read them anyway: it has no ray-query instructions).
            spirv_version: glslang::SpirvVersion::SPIRV1_3,
        },
        version_profile: None,
        messages: glslang::ShaderMessage::DEFAULT,
    };
    let input = glslang::ShaderInput::new(
        &source,
        glslang::ShaderStage::Compute,
        &options,
        None::<&[(&str, Option<&str>)]>,
        None,
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let shader = compiler.create_shader(input).map_err(|e| format!("{e}"))?;
    shader.compile().map_err(|e| format!("{e}"))
}

/// The shader with its includes expanded in place, and whether it includes bvh.glsl (traces
/// rays). The first line must be `#version`; every file is preceded by `#line 1 "path"` and
/// followed by a `#line` back into its includer.
fn expand(path: &Path) -> Result<(String, bool), String> {
    let text = read(path)?;
    let mut lines = text.lines();
    let version = lines.next().unwrap_or_default();
    if !version.starts_with("#version") {
        return Err(format!("{}:1: the first line must be #version", path.display()));
    }
    let mut out = String::new();
    writeln!(out, "{version}").unwrap();
    writeln!(out, "#extension GL_GOOGLE_cpp_style_line_directive : require").unwrap();
    let mut seen = HashSet::new();
    let rest: Vec<&str> = lines.collect();
    expand_lines(path, &rest, 2, &mut seen, &mut out)?;
    let traces = seen.contains(Path::new("shaders/common/bvh.glsl"));
    Ok((out, traces))
}

fn expand_lines(
    path: &Path,
    lines: &[&str],
    first_line: usize,
    seen: &mut HashSet<PathBuf>,
    out: &mut String,
) -> Result<(), String> {
    writeln!(out, "#line {first_line} \"{}\"", path.display()).unwrap();
    for (i, line) in lines.iter().enumerate() {
        let number = first_line + i;
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("#include") {
            let name = rest.trim().trim_matches('"');
            let included = resolve(path, name)
                .ok_or_else(|| format!("{}:{number}: cannot find include \"{name}\"", path.display()))?;
            if seen.insert(included.clone()) {
                let text = read(&included)?;
                let inner: Vec<&str> = text.lines().collect();
                expand_lines(&included, &inner, 1, seen, out)?;
            }
            writeln!(out, "#line {} \"{}\"", number + 1, path.display()).unwrap();
        } else {
            writeln!(out, "{line}").unwrap();
        }
    }
    Ok(())
}

/// The header build.rs writes into OUT_DIR from src/gpu/constants.rs.
const GENERATED_HEADER: &str = "radioray_constants.glsl";

/// Includes are relative to the including file, then to shaders/common; the generated
/// header is in OUT_DIR.
fn resolve(includer: &Path, name: &str) -> Option<PathBuf> {
    if name == GENERATED_HEADER {
        return std::env::var_os("OUT_DIR").map(|d| PathBuf::from(d).join(name)).filter(|p| p.is_file());
    }
    let local = includer.parent().unwrap_or(Path::new(".")).join(name);
    let common = Path::new("shaders/common").join(name);
    [local, common].into_iter().find(|p| p.is_file()).map(normalize)
}

fn normalize(p: PathBuf) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))
}
