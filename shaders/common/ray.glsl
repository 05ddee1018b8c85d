// Spawning secondary rays. Rust twin: offset_ray_origin in src/bvh/reference.rs.
#ifndef RADIORAY_RAY_GLSL
#define RADIORAY_RAY_GLSL

// The origin moves a fixed number of ulps of the point's largest coordinate along n, the
// same step in every component, and never less than 2^-16.
#define RAY_OFFSET_MIN_MAGNITUDE 0.5
#define RAY_OFFSET_ULP_SCALE (256.0 / 8388608.0)

// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray Tracing
// Gems ch. 6), with one change. Moves the hit point p off its surface along n, the geometric
// normal flipped by the caller to the side the new ray leaves on (towards the light, the
// reflected or the refracted direction). Their per-component step (ulps of each coordinate,
// a fixed 2^-16 below 1/32) is too small where a coordinate is near zero but the others are
// not: the hit point o + t d and the next intersection carry rounding errors of the order of
// the ulps of the *largest* coordinates, so on the Cornell box's floor (y = 0, x and z up to
// 559 mm) bounce rays from the floor hit it again and left the box downwards (2.6 % of the
// path tracer's light was lost). The step is therefore 256 ulps of max |p_i| in every
// component, which grows with the distance from the origin as the rounding error does.
float offset_ray_step(vec3 p) {
    float m = max(max(abs(p.x), abs(p.y)), max(abs(p.z), RAY_OFFSET_MIN_MAGNITUDE));
    // The float's exponent alone is 2^floor(log2 m); 256 ulps of m are that times 2^-15.
    return intBitsToFloat(floatBitsToInt(m) & 0x7f800000) * RAY_OFFSET_ULP_SCALE;
}

vec3 offset_ray_origin(vec3 p, vec3 n) {
    return p + offset_ray_step(p) * n;
}

#endif
