#version 460
// The probe kernel: evaluates the shaders' own functions (BVH traversal, form factors,
// point lights, Fresnel, the sampling routines) at points the host chooses, so tests check
// the code that renders, not a copy of it. One query per invocation; the modes and their
// queries are documented at probe_mode in src/gpu/constants.rs.
layout(local_size_x = 64) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/direct_light.glsl"
#include "common/materials.glsl"
#include "common/source_sampling.glsl"

layout(std430, set = 0, binding = BINDING_PROBE) readonly buffer ProbeBuffer { ProbeQuery queries[]; };
layout(std430, set = 0, binding = BINDING_OUTPUT) buffer ResultBuffer { vec4 results[]; };
layout(push_constant) uniform ProbeConstants { ProbeParams params; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    ProbeQuery q = queries[i];
    vec4 result = vec4(0.0);
    // The random numbers: an independent stream per query, the seed hashed first as in
    // every kernel (seed_stream).
    uint stream = seed_stream(params.seed, STREAM_PROBE);
    uint rng = hash_combine(stream, i);
    uint rays = 0u;
    if (params.mode == PROBE_CLOSEST_HIT) {
        Hit hit;
        if (trace_closest(q.a.xyz, q.b.xyz, q.a.w, hit)) {
            // The primitive's object field identifies it (the BVH reorders primitives).
            result = vec4(hit.t, float(primitives[hit.prim].object), float(primitives[hit.prim].face), 1.0);
        } else {
            result = vec4(-1.0, 0.0, 0.0, 0.0);
        }
    } else if (params.mode == PROBE_ANY_HIT) {
        result.x = trace_any(q.a.xyz, q.b.xyz) ? 1.0 : 0.0;
    } else if (params.mode == PROBE_FORM_FACTOR) {
        vec2 f = form_factor(q.a.xyz, normalize(q.b.xyz), params.source, hash_combine(stream, i), rays);
        result = vec4(f, float(rays), lambert_form_factor(q.a.xyz, normalize(q.b.xyz), sources[params.source]));
    } else if (params.mode == PROBE_POINT_LIGHTS) {
        result = vec4(point_light_irradiance(q.a.xyz, normalize(q.b.xyz), rays), float(rays));
    } else if (params.mode == PROBE_RADIOSITY) {
        // The diffuse radiosity pass 2 computes at a visible point of face (a.w / 2) on
        // side (a.w mod 2): rho * (H + the face side's indirect irradiance).
        uint face = uint(q.a.w) / 2u;
        uint side = uint(q.a.w) % 2u;
        vec3 n = normalize(q.b.xyz);
        vec3 rho = materials[uint(q.b.w)].diffuse.rgb;
        vec3 h = source_irradiance(q.a.xyz, n, face, hash_combine(stream, i), rays)
               + point_light_irradiance(q.a.xyz, n, rays);
        result = vec4(rho * (h + face_indirect[face].total[side].rgb), float(rays));
    } else if (params.mode == PROBE_FRESNEL) {
        float cos_t;
        float f = fresnel_dielectric(q.a.x, q.a.y, cos_t);
        result = vec4(f, f >= 1.0 ? 1.0 : 0.0, cos_t, 0.0);
    } else if (params.mode == PROBE_SAMPLE_CMJ) {
        uint pattern = hash_combine(stream, uint(q.b.x));
        result.xy = cmj_sample(uint(q.a.x), uint(q.a.y), uint(q.a.z), pattern);
    } else if (params.mode == PROBE_SAMPLE_COSINE) {
        vec2 u = vec2(random_float(rng), random_float(rng));
        result.xyz = sample_cosine_hemisphere(q.a.xyz, u);
    } else if (params.mode == PROBE_SAMPLE_SPHERE) {
        vec2 u = vec2(random_float(rng), random_float(rng));
        result.xyz = sample_sphere(u);
    } else if (params.mode == PROBE_SAMPLE_SOURCE) {
        vec2 u = vec2(random_float(rng), random_float(rng));
        result.xyz = q.a.x == 0.0 ? sample_source(sources[params.source], u) : sample_source_at(params.source, u);
    } else if (params.mode == PROBE_DIELECTRIC) {
        vec3 d = q.a.xyz;
        bool reflected = dielectric_scatter(d, q.b.xyz, q.a.w, random_float(rng));
        result = vec4(d, reflected ? 1.0 : 0.0);
    }
    results[i] = result;
}
