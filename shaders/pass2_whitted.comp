#version 460
// Pass 2 of RadioRay: per-pixel Whitted ray tracing. Each of frame.spp jittered primary
// rays (box filter) grows an explicit-stack tree of mirror and refraction rays; at every
// visible diffuse point the radiosity is recomputed from the source surfaces with
// ray-traced form factors, plus point lights and the face's indirect component:
//     B(x) = E_i + rho_i * sum_s B_s F(x -> s) + I_i,   pixel radiance L = B / pi.
layout(local_size_x = 8, local_size_y = 8) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/direct_light.glsl"
#include "common/materials.glsl"
#include "common/texture.glsl"
#include "common/indirect.glsl"

// rgb = radiance (W sr^-1 m^-2), w = the pixel's traced rays as uint bits.
layout(std430, set = 0, binding = BINDING_OUTPUT) buffer OutputBuffer { vec4 radiance[]; };
// Per pixel, the weight of the mirror and glass branches frame.max_depth left untraced
// (mean of rgb over the samples): the share of the pixel's paths whose light is missing.
layout(std430, set = 0, binding = BINDING_DEPTH_CUT) buffer DepthCutBuffer { float depth_cut[]; };
layout(push_constant) uniform TileConstants { Tile tile; };

// Each node pushes at most two children (reflection, refraction) and pops itself, so a
// depth-first walk of a tree of depth D never holds more than D + 1 entries.
#define MAX_STACK 18

struct Branch {
    vec3 origin;
    vec3 direction;
    vec3 weight;
    uint depth;
};

vec3 camera_ray(uvec2 pixel, vec2 jitter) {
    vec2 ndc = (vec2(pixel) + jitter) / vec2(frame.width, frame.height) * 2.0 - 1.0;
    // Pixel (0, 0) is the top-left corner: image y grows downwards.
    return normalize(frame.forward.xyz + ndc.x * frame.right.xyz - ndc.y * frame.up.xyz);
}

vec3 trace_sample(vec3 eye, vec3 direction, uint sample_key, inout uint rays, inout vec3 cut) {
    Branch stack[MAX_STACK];
    uint top = 0u;
    stack[top++] = Branch(eye, direction, vec3(1.0), 0u);
    vec3 radiance = vec3(0.0);
    uint node = 0u;
    while (top > 0u) {
        Branch b = stack[--top];
        node++;
        rays++;
        Hit hit;
        if (!trace_closest(b.origin, b.direction, 3.0e38, hit)) {
            continue;  // black background
        }
        Primitive prim = primitives[hit.prim];
        Material mat = materials[prim.material];
        vec3 x = b.origin + hit.t * b.direction;
        vec3 n_geo = primitive_normal(prim, x);
        bool front = dot(n_geo, b.direction) < 0.0;
        vec3 n = front ? n_geo : -n_geo;

        if (front) {
            radiance += b.weight * mat.emission.rgb;
        }
        if (any(greaterThan(mat.diffuse.rgb, vec3(0.0)))) {
            uint pattern = hash_combine(sample_key, node);
            vec3 irradiance = source_irradiance(x, n, prim.face, pattern, rays)
                            + point_light_irradiance(x, n, rays);
            vec3 rho = diffuse_reflectance(prim, mat, x);
            vec3 indirect = indirect_at(prim, front ? 0u : 1u, x, n, rho, hash_combine(pattern, 0x85ebca6bu), rays);
            radiance += b.weight * (rho * irradiance + indirect) / PI;
        }
        if (b.depth >= frame.max_depth) {
            // What the branches from here would have carried on (mirror, and glass's
            // reflection and refraction together), were they traced.
            vec3 specular = (has_mirrors() ? mat.mirror.rgb : vec3(0.0))
                          + (has_refraction() ? mat.transmission.rgb : vec3(0.0));
            cut += b.weight * specular;
            continue;
        }
        vec3 reflect_weight = has_mirrors() ? mat.mirror.rgb : vec3(0.0);
        if (has_refraction() && any(greaterThan(mat.transmission.rgb, vec3(0.0)))) {
            float ior = mat.transmission.w;
            float eta = front ? 1.0 / ior : ior;
            float cos_t;
            float fresnel = fresnel_dielectric(-dot(b.direction, n), eta, cos_t);
            reflect_weight += mat.transmission.rgb * fresnel;
            // Radiance crossing into a medium of another index scales by eta^2 (the beam's
            // solid angle is compressed): a camera inside glass sees the room 2.25x brighter.
            vec3 refract_weight = mat.transmission.rgb * (1.0 - fresnel) * (eta * eta);
            if (fresnel < 1.0 && top < MAX_STACK) {
                vec3 d = refract_direction(b.direction, n, eta, cos_t);
                stack[top++] = Branch(offset_ray_origin(x, -n), d, b.weight * refract_weight, b.depth + 1u);
            }
        }
        if (any(greaterThan(reflect_weight, vec3(0.0))) && top < MAX_STACK) {
            vec3 d = reflect(b.direction, n);
            stack[top++] = Branch(offset_ray_origin(x, n), d, b.weight * reflect_weight, b.depth + 1u);
        }
    }
    return radiance;
}

void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= tile.width || local.y >= tile.height) {
        return;
    }
    uvec2 pixel = uvec2(tile.x0, tile.y0) + local;
    uint index = pixel.y * frame.width + pixel.x;
    uint pixel_key = hash_combine(seed_stream(frame.seed, STREAM_PASS2_PIXELS), index);
    uint jitter_pattern = hash_combine(pixel_key, 0x6a09e667u);
    uint rays = 0u;
    vec3 sum = vec3(0.0);
    vec3 cut = vec3(0.0);
    for (uint s = 0u; s < frame.spp; ++s) {
        vec2 jitter = cmj_sample(s, frame.pixel_grid_m, frame.pixel_grid_n, jitter_pattern);
        sum += trace_sample(frame.eye.xyz, camera_ray(pixel, jitter), hash_combine(pixel_key, s + 1u), rays, cut);
    }
    radiance[index] = vec4(sum / float(frame.spp), uintBitsToFloat(rays));
    depth_cut[index] = dot(cut, vec3(1.0 / 3.0)) / float(frame.spp);
}
