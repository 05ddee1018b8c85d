// Ray-traced point-to-polygon form factors F(x -> s) (Wallace, Elmquist & Haines 1989),
// shared by pass 1 and pass 2. The estimator is the FORM_FACTOR specialization constant.
// Receiver x with unit normal n_x; source s with unit normal n_s, area A_s, emitting
// from its front side only.
#ifndef RADIORAY_FORM_FACTOR_GLSL
#define RADIORAY_FORM_FACTOR_GLSL
#include "features.glsl"
#include "sampling.glsl"
#include "bvh.glsl"

// Lambert's contour formula for the unoccluded form factor of a polygon, clipped first
// to the receiver's upper hemisphere:  F = 1/(2 pi) * sum_i gamma_i (n_x . u_i).
float lambert_form_factor(vec3 x, vec3 n_x, Source s) {
    vec3 clipped[MAX_SOURCE_VERTICES + 1];
    uint count = 0u;
    uint n = s.vertex_count;
    // Sutherland-Hodgman against the plane through x with normal n_x.
    for (uint i = 0u; i < n; ++i) {
        vec3 a = s.vertices[i].xyz - x;
        vec3 b = s.vertices[(i + 1u) % n].xyz - x;
        float da = dot(a, n_x);
        float db = dot(b, n_x);
        if (da > 0.0) {
            clipped[count++] = a;
        }
        if ((da > 0.0) != (db > 0.0)) {
            float t = da / (da - db);
            clipped[count++] = a + t * (b - a);
        }
    }
    float sum = 0.0;
    for (uint i = 0u; i < count; ++i) {
        vec3 r0 = clipped[i];
        vec3 r1 = clipped[(i + 1u) % count];
        vec3 c = cross(r0, r1);
        float len = length(c);
        if (len > 0.0) {
            // atan2(|r0 x r1|, r0 . r1) is the angle between them, accurate for short edges.
            sum += atan(len, dot(r0, r1)) * dot(n_x, c) / len;
        }
    }
    return abs(sum) / (2.0 * PI);
}

// The largest m <= sqrt(n) dividing n: an m x (n / m) stratification grid.
uint grid_columns(uint n) {
    uint m = uint(sqrt(float(n)));
    while (m > 1u && n % m != 0u) {
        m--;
    }
    return max(m, 1u);
}

// The estimator on `count` stratified points (an m x count/m pattern p) of source s.
// Returns (F, unblocked rays, rays above both horizons).
vec3 estimate_form_factor(vec3 x, vec3 n_x, Source s, uint count, uint m, uint pattern, inout uint rays) {
    vec3 n_s = s.normal_area.xyz;
    float patch_area = s.normal_area.w / float(count);
    vec3 origin = offset_ray_origin(x, n_x);
    float sum = 0.0;
    uint considered = 0u;
    uint unblocked = 0u;
    for (uint k = 0u; k < count; ++k) {
        vec3 y = sample_source(s, cmj_sample(k, m, count / m, pattern));
        vec3 w = y - x;
        float r2 = dot(w, w);
        w *= inversesqrt(r2);
        float cos_x = dot(n_x, w);
        float cos_y = -dot(n_s, w);
        if (cos_x <= 0.0 || cos_y <= 0.0) {
            continue;
        }
        considered++;
        rays++;
        // End the shadow ray just off the source, on the receiver's side.
        if (trace_any(origin, offset_ray_origin(y, n_s))) {
            continue;
        }
        unblocked++;
        if (form_factor_mode() == FORM_FACTOR_AREA) {
            sum += cos_x * cos_y / (PI * r2);
        } else if (form_factor_mode() == FORM_FACTOR_DISC) {
            sum += cos_x * cos_y / (PI * r2 + patch_area);
        }
    }
    float f;
    if (form_factor_mode() == FORM_FACTOR_ANALYTIC) {
        f = unblocked > 0u ? lambert_form_factor(x, n_x, s) * float(unblocked) / float(considered) : 0.0;
    } else {
        f = sum * patch_area;
    }
    return vec3(f, float(unblocked), float(considered));
}

// Estimates F(x -> s) with frame.shadow_rays shadow rays to stratified points of s
// (--shadow-rays auto: 4 first, the full count only where they disagree). Returns
// (F, unblocked fraction); `rays` counts the shadow rays traced.
vec2 form_factor(vec3 x, vec3 n_x, uint source_index, uint pattern, inout uint rays) {
    Source s = sources[source_index];
    // One-sided emitter: a receiver behind (or on) the source's plane gets nothing.
    if (dot(x - s.vertices[0].xyz, s.normal_area.xyz) <= 0.0) {
        return vec2(0.0);
    }
    uint count = frame.shadow_rays;
    uint m = frame.shadow_grid_m;
    if (adaptive_shadow_rays() && count > 4u) {
        vec3 first = estimate_form_factor(x, n_x, s, 4u, 2u, hash_combine(pattern, 0x4u), rays);
        // All four agree (lit or shadowed): no penumbra here, the four are the estimate.
        if (first.z == 0.0 || first.y == 0.0 || first.y == first.z) {
            return vec2(first.x, first.z > 0.0 ? first.y / first.z : 0.0);
        }
        // A penumbra: rays by the source's solid angle, the full count from 0.01 sr up.
        vec3 centre = vec3(0.0);
        for (uint i = 0u; i < s.vertex_count; ++i) {
            centre += s.vertices[i].xyz;
        }
        vec3 to = centre / float(s.vertex_count) - x;
        float solid_angle = s.normal_area.w * max(-dot(s.normal_area.xyz, normalize(to)), 0.0) / dot(to, to);
        count = clamp(uint(ceil(float(count) * min(solid_angle / 0.01, 1.0))), 4u, count);
        m = grid_columns(count);
    }
    vec3 e = estimate_form_factor(x, n_x, s, count, m, pattern, rays);
    return vec2(e.x, e.z > 0.0 ? e.y / e.z : 0.0);
}

#endif
