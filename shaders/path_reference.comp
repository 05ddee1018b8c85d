#version 460
// The reference path tracer (`--method path`): what RadioRay is judged against. Same
// scene, BVH and materials as pass 2. Next-event estimation on the area lights combined
// with BSDF sampling by multiple importance sampling (power heuristic), point lights
// (delta: next-event only), mirror and dielectric lobes (exact Fresnel, TIR), unbounded
// depth with Russian roulette after depth 5. Each dispatch adds a batch of samples to an
// f32 accumulation buffer; every sample's random numbers are a hash of (pixel, sample, seed).
layout(local_size_x = 8, local_size_y = 8) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/sampling.glsl"
#include "common/materials.glsl"
#include "common/source_sampling.glsl"
#include "common/texture.glsl"

// rgb = sum of the samples' radiance so far, w = rays traced as uint bits.
layout(std430, set = 0, binding = BINDING_OUTPUT) buffer AccumulationBuffer { vec4 accumulation[]; };
layout(push_constant) uniform PathConstants { PathParams params; };

#define RR_DEPTH 5
// Russian roulette ends paths long before (it keeps at most 0.95 a bounce), but it weights
// the survivors up, so a cap is a bias of the light beyond it: rho^cap. At 256, a closed
// room of rho = 0.98 lost 0.57 % (measured against Mitsuba: -0.76 %); at 4096 it is nothing,
// and a path that long has probability 0.95^4091 (about 1e-91).
#define MAX_BOUNCES 4096

const vec3 LUMINANCE = vec3(0.2126, 0.7152, 0.0722);

// The light index of the source on this face, or -1 (emitters that are not sources are
// only found by BSDF sampling).
int source_of_face(uint face) {
    for (uint s = 0u; s < frame.source_count; ++s) {
        if (sources[s].face == face) {
            return int(s);
        }
    }
    return -1;
}

// Solid-angle density of next-event estimation choosing direction w to point y of source s
// from x: a uniform source, then a uniform point of it.
float light_pdf(uint s, float r2, float cos_light) {
    return r2 / (cos_light * sources[s].normal_area.w * float(frame.source_count));
}

// One path's state between bounces.
struct PathState {
    vec3 origin;
    vec3 direction;
    vec3 radiance;
    vec3 throughput;
    bool specular;    // the last bounce was a delta lobe (or the camera)
    float bsdf_pdf;   // solid-angle density of the last diffuse bounce
    int depth;
    uint rng;
};

// A new path through the pixel: sample `sample_index` of the pixel with key pixel_key.
PathState start_path(uvec2 pixel, uint pixel_key, uint sample_index) {
    PathState p;
    p.rng = hash_combine(pixel_key, sample_index);
    vec2 jitter = vec2(random_float(p.rng), random_float(p.rng));
    vec2 ndc = (vec2(pixel) + jitter) / vec2(frame.width, frame.height) * 2.0 - 1.0;
    p.direction = normalize(frame.forward.xyz + ndc.x * frame.right.xyz - ndc.y * frame.up.xyz);
    p.origin = frame.eye.xyz;
    p.radiance = vec3(0.0);
    p.throughput = vec3(1.0);
    p.specular = true;
    p.bsdf_pdf = 1.0;
    p.depth = 0;
    return p;
}

// One bounce of path p; false when the path has ended.
bool path_bounce(inout PathState p, inout uint rays) {
    rays++;
    Hit hit;
    if (!trace_closest(p.origin, p.direction, 3.0e38, hit)) {
        return false;  // black background
    }
    uint material = primitives[hit.prim].material;
    uint face = primitives[hit.prim].face;
    vec3 x = p.origin + hit.t * p.direction;
    vec3 n_geo = primitive_normal(primitives[hit.prim], x);
    bool front = dot(n_geo, p.direction) < 0.0;
    vec3 n = front ? n_geo : -n_geo;

    vec3 emission = materials[material].emission.rgb;
    if (front && any(greaterThan(emission, vec3(0.0)))) {
        int s = p.specular ? -1 : source_of_face(face);
        float weight = 1.0;
        if (s >= 0) {
            float pl = light_pdf(uint(s), hit.t * hit.t, -dot(n_geo, p.direction));
            weight = p.bsdf_pdf * p.bsdf_pdf / (p.bsdf_pdf * p.bsdf_pdf + pl * pl);
        }
        p.radiance += p.throughput * emission * weight;
    }

    vec3 kd = diffuse_reflectance(primitives[hit.prim], materials[material], x);
    vec3 ks = has_mirrors() ? materials[material].mirror.rgb : vec3(0.0);
    vec3 kt = has_refraction() ? materials[material].transmission.rgb : vec3(0.0);
    float pd = dot(kd, LUMINANCE);
    float ps = dot(ks, LUMINANCE);
    float pt = dot(kt, LUMINANCE);
    float total = pd + ps + pt;
    if (!(total > 0.0)) {
        return false;
    }
    float pick = random_float(p.rng) * total;
    if (pick < pd) {
        vec3 weight = kd * (total / pd);  // the lobe's reflectance over its choice probability
        vec3 from = offset_ray_origin(x, n);
        if (has_area_lights() && frame.source_count > 0u) {
            uint s = min(uint(random_float(p.rng) * float(frame.source_count)), frame.source_count - 1u);
            vec3 y = sample_source_at(s, vec2(random_float(p.rng), random_float(p.rng)));
            vec3 w = y - x;
            float r2 = dot(w, w);
            w *= inversesqrt(r2);
            vec3 n_s = sources[s].normal_area.xyz;
            float cos_x = dot(n, w);
            float cos_l = -dot(n_s, w);
            if (cos_x > 0.0 && cos_l > 0.0) {
                rays++;
                if (!trace_any(from, offset_ray_origin(y, n_s))) {
                    float pl = light_pdf(s, r2, cos_l);
                    float pb = cos_x / PI;
                    float mis = pl * pl / (pl * pl + pb * pb);
                    vec3 le = sources[s].radiosity.rgb / PI;
                    p.radiance += p.throughput * weight / PI * le * cos_x / pl * mis;
                }
            }
        }
        if (has_point_lights()) {
            for (uint l = 0u; l < frame.point_light_count; ++l) {
                vec3 to_light = point_lights[l].position.xyz - x;
                float r2 = dot(to_light, to_light);
                float cos_x = dot(n, to_light) * inversesqrt(r2);
                if (cos_x > 0.0) {
                    rays++;
                    if (!trace_any(from, point_lights[l].position.xyz)) {
                        p.radiance += p.throughput * weight / PI * point_lights[l].intensity.rgb * cos_x / r2;
                    }
                }
            }
        }
        p.direction = sample_cosine_hemisphere(n, vec2(random_float(p.rng), random_float(p.rng)));
        p.origin = from;
        p.throughput *= weight;
        p.bsdf_pdf = max(dot(n, p.direction), 1e-20) / PI;
        p.specular = false;
    } else if (pick < pd + ps) {
        p.direction = reflect(p.direction, n);
        p.origin = offset_ray_origin(x, n);
        p.throughput *= ks * (total / ps);
        p.specular = true;
    } else {
        float ior = materials[material].transmission.w;
        float eta = front ? 1.0 / ior : ior;
        if (dielectric_scatter(p.direction, n, eta, random_float(p.rng))) {
            p.origin = offset_ray_origin(x, n);
        } else {
            p.origin = offset_ray_origin(x, -n);
            // Radiance scales by eta^2 across the boundary (see pass2_whitted.comp).
            p.throughput *= eta * eta;
        }
        p.throughput *= kt * (total / pt);
        p.specular = true;
    }
    if (p.depth >= RR_DEPTH) {
        float keep = min(max(p.throughput.r, max(p.throughput.g, p.throughput.b)), 0.95);
        if (random_float(p.rng) >= keep) {
            return false;
        }
        p.throughput /= keep;
    }
    p.depth++;
    return p.depth < MAX_BOUNCES;
}

// Path regeneration: a lane whose path ends starts its pixel's next sample in the same loop,
// so the SIMD lanes of a workgroup stay busy until the last lane's last sample, instead of
// every sample waiting for the longest path of its chunk. Each pixel still adds its samples
// in order, so the sum's bits do not depend on how the lanes interleave.
void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= params.width || local.y >= params.height) {
        return;
    }
    uvec2 pixel = uvec2(params.x0, params.y0) + local;
    uint index = pixel.y * frame.width + pixel.x;
    uint pixel_key = hash_combine(seed_stream(frame.seed, STREAM_PATH_PIXELS), index);
    uint rays = 0u;
    vec3 sum = vec3(0.0);
    if (params.sample_count > 0u) {
        uint started = 1u;
        PathState p = start_path(pixel, pixel_key, params.first_sample);
        while (true) {
            if (!path_bounce(p, rays)) {
                sum += p.radiance;
                if (started == params.sample_count) {
                    break;
                }
                p = start_path(pixel, pixel_key, params.first_sample + started);
                ++started;
            }
        }
    }
    vec4 a = accumulation[index];
    accumulation[index] = vec4(a.rgb + sum, uintBitsToFloat(floatBitsToUint(a.w) + rays));
}
