#version 460
// Pass 1 of RadioRay, "progressive solution with a fixed number of steps": one source
// (a source surface, or a point light) shoots per step, and every sample point adds the
// radiosity it reflects of it, dB(p) = rho(p) B_s F(p -> s), with the same form-factor
// estimators and BVH visibility as pass 2. Per side: a point receives on its front and
// on its back separately (index 2 p + side), so light on one side of a wall never shows
// on the other. Camera-independent. The energy of the indirect term is the photons'
// business (pass1_photons.comp); these values give the shooting order, what a
// non-emitting source shoots, and the first bounce that `gather` and `vertex` trace.
layout(local_size_x = 64) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/form_factor.glsl"

layout(std430, set = 0, binding = BINDING_SAMPLES) readonly buffer SampleBuffer { SamplePoint samples[]; };
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) buffer SampleRadiosity { vec4 sample_radiosity[]; };
layout(push_constant) uniform Pass1Constants { Pass1Params params; };

vec3 point_light_irradiance_at(PointLight light, vec3 x, vec3 n) {
    vec3 to_light = light.position.xyz - x;
    float r2 = dot(to_light, to_light);
    float cos_x = dot(n, to_light) * inversesqrt(r2);
    if (cos_x <= 0.0 || trace_any(offset_ray_origin(x, n), light.position.xyz)) {
        return vec3(0.0);
    }
    return light.intensity.rgb * cos_x / r2;
}

// Irradiance on one side (normal n) of sample point i.
vec3 side_irradiance(uint i, vec3 x, vec3 n, uint side) {
    SamplePoint p = samples[i];
    uint pattern = hash_combine(hash_combine(hash_combine(seed_stream(params.seed, STREAM_PASS1_POINTS), params.step + 1u), i), side);
    if ((params.shooter & POINT_LIGHT_BIT) != 0u) {
        return point_light_irradiance_at(point_lights[params.shooter & ~POINT_LIGHT_BIT], x, n);
    }
    Source s = sources[params.shooter];
    if (s.face == p.face) {
        return vec3(0.0);  // a source does not light itself
    }
    uint rays = 0u;
    vec2 f = form_factor(x, n, params.shooter, pattern, rays);
    return s.radiosity.rgb * f.x;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.sample_count) {
        return;
    }
    vec3 x = samples[i].position.xyz;
    vec3 n = samples[i].normal.xyz;
    vec3 rho = materials[samples[i].material].albedo.rgb;
    sample_radiosity[2u * i] += vec4(rho * side_irradiance(i, x, n, 0u), 0.0);
    sample_radiosity[2u * i + 1u] += vec4(rho * side_irradiance(i, x, -n, 1u), 0.0);
}
