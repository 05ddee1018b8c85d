// Spawning secondary rays. Rust twin: offset_ray_origin in src/bvh/reference.rs.
#ifndef RADIORAY_RAY_GLSL
#define RADIORAY_RAY_GLSL

#define RAY_OFFSET_ORIGIN      (1.0 / 32.0)
#define RAY_OFFSET_FLOAT_SCALE (1.0 / 65536.0)
#define RAY_OFFSET_INT_SCALE   256.0

// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray Tracing
// Gems ch. 6). Moves the hit point p off its surface along n, the geometric normal flipped by
// the caller to the side the new ray leaves on (towards the light, the reflected or the
// refracted direction). The step is a fixed number of ulps of each coordinate, so it grows
// with the distance from the origin exactly as the rounding error of p does; near the origin,
// where ulps vanish, it is a fixed distance instead.
float offset_ray_coordinate(float p, float n) {
    if (abs(p) < RAY_OFFSET_ORIGIN) {
        return p + RAY_OFFSET_FLOAT_SCALE * n;
    }
    int of = int(RAY_OFFSET_INT_SCALE * n);  // truncates toward zero
    return intBitsToFloat(floatBitsToInt(p) + (p < 0.0 ? -of : of));
}

vec3 offset_ray_origin(vec3 p, vec3 n) {
    return vec3(offset_ray_coordinate(p.x, n.x),
                offset_ray_coordinate(p.y, n.y),
                offset_ray_coordinate(p.z, n.z));
}

#endif
