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
#include "common/texture.glsl"

// rgb = sum of the samples' radiance so far, w = rays traced as uint bits.
layout(std430, set = 0, binding = BINDING_OUTPUT) buffer AccumulationBuffer { vec4 accumulation[]; };
layout(push_constant) uniform PathConstants { PathParams params; };

#define RR_DEPTH 5
// Russian roulette ends paths long before; this only bounds a pathological loop.
#define MAX_BOUNCES 256

const vec3 LUMINANCE = vec3(0.2126, 0.7152, 0.0722);

float next_random(inout uint state) {
    state = hash_u32(state);
    return float(state >> 8) * (1.0 / 16777216.0);
}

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
float light_pdf(Source s, float r2, float cos_light) {
    return r2 / (cos_light * s.normal_area.w * float(frame.source_count));
}

vec3 trace_path(vec3 origin, vec3 direction, inout uint rng, inout uint rays) {
    vec3 radiance = vec3(0.0);
    vec3 throughput = vec3(1.0);
    bool specular = true;      // the last bounce was a delta lobe (or the camera)
    float bsdf_pdf = 1.0;      // solid-angle density of the last diffuse bounce
    for (int depth = 0; depth < MAX_BOUNCES; ++depth) {
        rays++;
        Hit hit;
        if (!trace_closest(origin, direction, 3.0e38, hit)) {
            break;  // black background
        }
        Primitive prim = primitives[hit.prim];
        Material mat = materials[prim.material];
        vec3 x = origin + hit.t * direction;
        vec3 n_geo = primitive_normal(prim, x);
        bool front = dot(n_geo, direction) < 0.0;
        vec3 n = front ? n_geo : -n_geo;

        if (front && any(greaterThan(mat.emission.rgb, vec3(0.0)))) {
            int s = specular ? -1 : source_of_face(prim.face);
            float weight = 1.0;
            if (s >= 0) {
                float pl = light_pdf(sources[s], hit.t * hit.t, -dot(n_geo, direction));
                weight = bsdf_pdf * bsdf_pdf / (bsdf_pdf * bsdf_pdf + pl * pl);
            }
            radiance += throughput * mat.emission.rgb * weight;
        }

        vec3 kd = diffuse_reflectance(prim, mat, x);
        vec3 ks = has_mirrors() ? mat.mirror.rgb : vec3(0.0);
        vec3 kt = has_refraction() ? mat.transmission.rgb : vec3(0.0);
        float pd = dot(kd, LUMINANCE);
        float ps = dot(ks, LUMINANCE);
        float pt = dot(kt, LUMINANCE);
        float total = pd + ps + pt;
        if (!(total > 0.0)) {
            break;
        }
        float pick = next_random(rng) * total;
        if (pick < pd) {
            vec3 weight = kd * (total / pd);  // the lobe's reflectance over its choice probability
            vec3 from = offset_ray_origin(x, n);
            if (has_area_lights() && frame.source_count > 0u) {
                uint s = min(uint(next_random(rng) * float(frame.source_count)), frame.source_count - 1u);
                Source src = sources[s];
                vec3 y = sample_source(src, vec2(next_random(rng), next_random(rng)));
                vec3 w = y - x;
                float r2 = dot(w, w);
                w *= inversesqrt(r2);
                float cos_x = dot(n, w);
                float cos_l = -dot(src.normal_area.xyz, w);
                if (cos_x > 0.0 && cos_l > 0.0) {
                    rays++;
                    if (!trace_any(from, offset_ray_origin(y, src.normal_area.xyz))) {
                        float pl = light_pdf(src, r2, cos_l);
                        float pb = cos_x / PI;
                        float mis = pl * pl / (pl * pl + pb * pb);
                        vec3 le = src.radiosity.rgb / PI;
                        radiance += throughput * weight / PI * le * cos_x / pl * mis;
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
                            radiance += throughput * weight / PI * point_lights[l].intensity.rgb * cos_x / r2;
                        }
                    }
                }
            }
            direction = sample_cosine_hemisphere(n, vec2(next_random(rng), next_random(rng)));
            origin = from;
            throughput *= weight;
            bsdf_pdf = max(dot(n, direction), 1e-20) / PI;
            specular = false;
        } else if (pick < pd + ps) {
            direction = reflect(direction, n);
            origin = offset_ray_origin(x, n);
            throughput *= ks * (total / ps);
            specular = true;
        } else {
            float eta = front ? 1.0 / mat.transmission.w : mat.transmission.w;
            float cos_t;
            float fresnel = fresnel_dielectric(-dot(direction, n), eta, cos_t);
            if (next_random(rng) < fresnel) {
                direction = reflect(direction, n);
                origin = offset_ray_origin(x, n);
            } else {
                direction = refract_direction(direction, n, eta, cos_t);
                origin = offset_ray_origin(x, -n);
                // Radiance scales by eta^2 across the boundary (see pass2_whitted.comp).
                throughput *= eta * eta;
            }
            throughput *= kt * (total / pt);
            specular = true;
        }
        if (depth >= RR_DEPTH) {
            float keep = min(max(throughput.r, max(throughput.g, throughput.b)), 0.95);
            if (next_random(rng) >= keep) {
                break;
            }
            throughput /= keep;
        }
    }
    return radiance;
}

void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= params.width || local.y >= params.height) {
        return;
    }
    uvec2 pixel = uvec2(params.x0, params.y0) + local;
    uint index = pixel.y * frame.width + pixel.x;
    uint pixel_key = hash_combine(frame.seed ^ 0x1b873593u, index);
    uint rays = 0u;
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < params.sample_count; ++k) {
        uint s = params.first_sample + k;
        uint rng = hash_combine(pixel_key, s);
        vec2 jitter = vec2(next_random(rng), next_random(rng));
        vec2 ndc = (vec2(pixel) + jitter) / vec2(frame.width, frame.height) * 2.0 - 1.0;
        vec3 d = normalize(frame.forward.xyz + ndc.x * frame.right.xyz - ndc.y * frame.up.xyz);
        sum += trace_path(frame.eye.xyz, d, rng, rays);
    }
    vec4 a = accumulation[index];
    accumulation[index] = vec4(a.rgb + sum, uintBitsToFloat(floatBitsToUint(a.w) + rays));
}
