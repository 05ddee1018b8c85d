#version 460
// Pass 1 of RadioRay, "progressive solution with a fixed number of steps": one source
// (a source surface, or a point light) shoots per step. SHOOT writes the irradiance
// H(p) = B_s F(p -> s) at every sample point, with the same form-factor estimators and
// BVH visibility as pass 2, and traces the shooter's landing rays (the fraction of its
// power that reaches a surface, for the energy normalisation). ACCUMULATE then adds
// dB(p) = scale * rho(p) * H(p) to the sample points' radiosity. Camera-independent.
layout(local_size_x = 64) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/form_factor.glsl"

layout(std430, set = 0, binding = BINDING_SAMPLES) readonly buffer SampleBuffer { SamplePoint samples[]; };
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) buffer SampleRadiosity { vec4 sample_radiosity[]; };
layout(std430, set = 0, binding = BINDING_STEP_IRRADIANCE) buffer StepIrradiance { vec4 step_irradiance[]; };
// Per landing ray: x = 1 if it hit a surface, yzw = that surface's diffuse reflectance.
layout(std430, set = 0, binding = BINDING_ESCAPE) buffer EscapeBuffer { vec4 landing[]; };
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
    uint pattern = hash_combine(hash_combine(hash_combine(params.seed, params.step + 1u), i), side);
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

// Surfaces reflect on both sides, so a sample point receives on both: the inside of a
// closed sphere and the outside of a ball are the same face.
vec3 sample_irradiance(uint i) {
    vec3 x = samples[i].position.xyz;
    vec3 n = samples[i].normal.xyz;
    return side_irradiance(i, x, n, 0u) + side_irradiance(i, x, -n, 1u);
}

// Landing ray k: from a stratified point of the source in a cosine-weighted direction
// (from a point light: a uniform direction). Escape rays are counted, never guessed.
vec4 landing_ray(uint k) {
    uint side = uint(sqrt(float(params.escape_rays)) + 0.5);
    uint base = hash_combine(params.seed ^ 0x3c6ef372u, params.step + 1u);
    vec2 u_dir = cmj_sample(k, side, side, hash_combine(base, 2u));
    vec3 origin;
    vec3 direction;
    if ((params.shooter & POINT_LIGHT_BIT) != 0u) {
        origin = point_lights[params.shooter & ~POINT_LIGHT_BIT].position.xyz;
        direction = sample_sphere(u_dir);
    } else {
        Source s = sources[params.shooter];
        vec3 n_s = s.normal_area.xyz;
        // The position pattern is walked in another order than the direction pattern, so
        // position and direction strata are not paired.
        uint k_pos = cmj_permute(k, params.escape_rays, hash_combine(base, 3u));
        vec3 y = sample_source(s, cmj_sample(k_pos, side, side, hash_combine(base, 1u)));
        origin = offset_ray_origin(y, n_s);
        direction = sample_cosine_hemisphere(n_s, u_dir);
    }
    Hit hit;
    if (!trace_closest(origin, direction, 3.0e38, hit)) {
        return vec4(0.0);
    }
    return vec4(1.0, materials[primitives[hit.prim].material].albedo.rgb);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (params.mode == PASS1_ACCUMULATE) {
        if (i < params.sample_count) {
            vec3 rho = materials[samples[i].material].albedo.rgb;
            sample_radiosity[i] += vec4(params.scale.rgb * rho * step_irradiance[i].rgb, 0.0);
        }
        return;
    }
    if (i < params.sample_count) {
        step_irradiance[i] = vec4(sample_irradiance(i), 0.0);
    } else if (i < params.sample_count + params.escape_rays) {
        landing[i - params.sample_count] = landing_ray(i - params.sample_count);
    }
}
