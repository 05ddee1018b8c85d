// Direct light at a diffuse point: the sources through ray-traced form factors and the
// point lights with hard shadows. Shared by pass 2 and the probe kernel.
#ifndef RADIORAY_DIRECT_LIGHT_GLSL
#define RADIORAY_DIRECT_LIGHT_GLSL
#include "form_factor.glsl"

// Irradiance from the source surfaces, H(x) = sum_s B_s F(x -> s). The receiver's own
// face is skipped (a source does not light itself). `pattern` seeds the sample points.
vec3 source_irradiance(vec3 x, vec3 n_x, uint own_face, uint pattern, inout uint rays) {
    vec3 sum = vec3(0.0);
    if (!has_area_lights()) {
        return sum;
    }
    for (uint s = 0u; s < frame.source_count; ++s) {
        if (sources[s].face == own_face) {
            continue;
        }
        vec2 f = form_factor(x, n_x, s, hash_combine(pattern, s + 1u), rays);
        sum += sources[s].radiosity.rgb * f.x;
    }
    return sum;
}

// Irradiance from the point lights, sum_l I_l cos(theta) / r^2 * V (hard shadows).
vec3 point_light_irradiance(vec3 x, vec3 n_x, inout uint rays) {
    vec3 sum = vec3(0.0);
    if (!has_point_lights()) {
        return sum;
    }
    vec3 origin = offset_ray_origin(x, n_x);
    for (uint l = 0u; l < frame.point_light_count; ++l) {
        vec3 to_light = point_lights[l].position.xyz - x;
        float r2 = dot(to_light, to_light);
        float cos_x = dot(n_x, to_light) * inversesqrt(r2);
        if (cos_x <= 0.0) {
            continue;
        }
        rays++;
        if (!trace_any(origin, point_lights[l].position.xyz)) {
            sum += point_lights[l].intensity.rgb * cos_x / r2;
        }
    }
    return sum;
}

#endif
