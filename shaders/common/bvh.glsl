// Ray–primitive intersection and BVH traversal. Rust twin, line for line: src/bvh/reference.rs
// (the CPU tests check it against brute force; the GPU probe checks this file against it).
//
// Semantics: a hit is a t strictly inside (tmin, tmax). Triangles, parallelograms and discs
// are two-sided; spheres and cylinder sides give the nearest root in range, so a ray from
// inside hits the far side. Comparisons are written so that NaN rejects.
//
// Traversal stack: BVH_STACK_SIZE entries. At most one entry is pushed per tree level above
// the current node, and the build (src/bvh/build.rs) keeps every leaf at depth <= 31
// (MAX_DEPTH = BVH_STACK_SIZE - 1), so the stack never overflows; a push beyond it would be
// dropped rather than written out of bounds.
//
// Empty scene: nodes[0] has count == 0 and index == 0 (no interior node has its second child
// at 0) and a box at +inf that no ray hits; both traces return at once.
#ifndef RADIORAY_BVH_GLSL
#define RADIORAY_BVH_GLSL
#include "scene_buffers.glsl"
#include "ray.glsl"

#define BVH_STACK_SIZE 32
// Segment parameter margins of shadow rays (SHADOW_EPSILON, SHADOW_ORIGIN_EPSILON in
// reference.rs). The far end keeps pbrt's 1e-4: the end point sits on the light. The origin
// is already offset off its surface (ray.glsl), so its margin is only 1e-6: enough for the
// rounding of the receiver's own plane where the ulp offset is smallest (coordinates near
// zero), small enough that a blocker close to the receiver (a box's inner edge) still counts.
#define BVH_SHADOW_EPSILON 1e-4
#define BVH_SHADOW_ORIGIN_EPSILON 1e-6
// Relative difference of two hit distances below which trace_closest calls them a tie.
#define BVH_TIE 1e-6
#define BVH_NO_HIT 0xffffffffu
#define BVH_FLT_MAX 3.402823466e+38
// The box test's "missed": larger than any entry t of a hit (tmax is clamped to FLT_MAX).
// Not +inf: glslang folds an inf constant into the SPIR-V, which naga (the layout test's
// reader) rejects.
#define BVH_MISS BVH_FLT_MAX

struct Hit {
    float t;
    uint prim;  // index into primitives[], BVH_NO_HIT if none
};

// Möller–Trumbore for the triangle (a, a + e1, a + e2), or the parallelogram spanned by e1, e2
// from a (barycentrics each in [0, 1]). Two-sided. t is the plane's t, not range-checked.
bool intersect_planar(vec3 a, vec3 e1, vec3 e2, bool parallelogram, vec3 o, vec3 d, out float t) {
    t = 0.0;
    vec3 pvec = cross(d, e2);
    float det = dot(e1, pvec);
    if (det == 0.0) {
        return false;
    }
    float inv_det = 1.0 / det;
    vec3 s = o - a;
    float u = dot(s, pvec) * inv_det;
    vec3 q = cross(s, e1);
    float v = dot(d, q) * inv_det;
    t = dot(e2, q) * inv_det;
    return u >= 0.0 && v >= 0.0 && (parallelogram ? (u <= 1.0 && v <= 1.0) : (u + v <= 1.0));
}

// Ordered roots of a t^2 - 2 b t + c = 0 from disc = (b^2 - a c) / a, which the caller computes
// as r^2 - |l|^2 (l the closest approach) to avoid cancellation (Ray Tracing Gems ch. 7).
bool quadratic_roots(float a, float b, float c, float disc, out float t0, out float t1) {
    t0 = 0.0;
    t1 = 0.0;
    if (!(disc >= 0.0)) {
        return false;
    }
    float q = b + (b >= 0.0 ? 1.0 : -1.0) * sqrt(a * disc);
    float r0 = c / q;
    float r1 = q / a;
    // Compare-and-swap: min/max are undefined for NaN on the GPU.
    bool swap = r0 > r1;
    t0 = swap ? r1 : r0;
    t1 = swap ? r0 : r1;
    return true;
}

bool intersect_sphere(vec3 centre, float radius, vec3 o, vec3 d, float tmin, float tmax, out float t) {
    t = 0.0;
    vec3 f = o - centre;
    float a = dot(d, d);
    float b = -dot(f, d);
    vec3 l = f + (b / a) * d;
    float r2 = radius * radius;
    float t0, t1;
    if (!quadratic_roots(a, b, dot(f, f) - r2, r2 - dot(l, l), t0, t1)) {
        return false;
    }
    if (t0 > tmin && t0 < tmax) {
        t = t0;
        return true;
    }
    t = t1;
    return t1 > tmin && t1 < tmax;
}

// A sphere cut by a plane: each root in order kept if (x - centre) . n <= offset.
bool intersect_clipped_sphere(vec3 centre, float radius, vec3 n, float offset, vec3 o, vec3 d, float tmin, float tmax, out float t) {
    t = 0.0;
    vec3 f = o - centre;
    float a = dot(d, d);
    float b = -dot(f, d);
    vec3 l = f + (b / a) * d;
    float r2 = radius * radius;
    float t0, t1;
    if (!quadratic_roots(a, b, dot(f, f) - r2, r2 - dot(l, l), t0, t1)) {
        return false;
    }
    for (int k = 0; k < 2; ++k) {
        float tk = k == 0 ? t0 : t1;
        if (tk > tmin && tk < tmax && dot(f + tk * d, n) <= offset) {
            t = tk;
            return true;
        }
    }
    return false;
}

// Open cylinder side from base to base + axis: the sphere's quadratic perpendicular to the
// axis, each root in order kept if its height along the axis is in [0, 1].
bool intersect_cylinder(vec3 base, float radius, vec3 axis, vec3 o, vec3 d, float tmin, float tmax, out float t) {
    t = 0.0;
    float hh = dot(axis, axis);
    if (!(hh > 0.0)) {
        return false;
    }
    vec3 f = o - base;
    vec3 dp = d - axis * (dot(d, axis) / hh);
    vec3 fp = f - axis * (dot(f, axis) / hh);
    float a = dot(dp, dp);
    if (!(a > 0.0)) {
        return false;
    }
    float b = -dot(fp, dp);
    vec3 l = fp + (b / a) * dp;
    float r2 = radius * radius;
    float t0, t1;
    if (!quadratic_roots(a, b, dot(fp, fp) - r2, r2 - dot(l, l), t0, t1)) {
        return false;
    }
    for (int k = 0; k < 2; ++k) {
        float tk = k == 0 ? t0 : t1;
        if (tk > tmin && tk < tmax) {
            float h = dot(f + tk * d, axis) / hh;
            if (h >= 0.0 && h <= 1.0) {
                t = tk;
                return true;
            }
        }
    }
    return false;
}

// Disc around centre in the plane of normal, two-sided. t is the plane's t.
bool intersect_disc(vec3 centre, float radius, vec3 normal, vec3 o, vec3 d, out float t) {
    t = 0.0;
    float denom = dot(normal, d);
    if (denom == 0.0) {
        return false;
    }
    vec3 oc = centre - o;
    t = dot(normal, oc) / denom;
    vec3 x = t * d - oc;
    return dot(x, x) <= radius * radius;
}

// Nearest t in (tmin, tmax) where o + t d meets p.
bool intersect_primitive(Primitive p, vec3 o, vec3 d, float tmin, float tmax, out float t) {
    bool hit = false;
    t = 0.0;
    if (p.kind == PRIM_TRIANGLE) {
        hit = intersect_planar(p.p0.xyz, p.p1.xyz, p.p2.xyz, false, o, d, t);
    } else if (p.kind == PRIM_PARALLELOGRAM) {
        hit = intersect_planar(p.p0.xyz, p.p1.xyz, p.p2.xyz, true, o, d, t);
    } else if (p.kind == PRIM_SPHERE) {
        return intersect_sphere(p.p0.xyz, p.p0.w, o, d, tmin, tmax, t);
    } else if (p.kind == PRIM_CLIPPED_SPHERE) {
        return intersect_clipped_sphere(p.p0.xyz, p.p0.w, p.p1.xyz, p.p1.w, o, d, tmin, tmax, t);
    } else if (p.kind == PRIM_CYLINDER) {
        return intersect_cylinder(p.p0.xyz, p.p0.w, p.p1.xyz, o, d, tmin, tmax, t);
    } else if (p.kind == PRIM_DISC) {
        hit = intersect_disc(p.p0.xyz, p.p0.w, p.p1.xyz, o, d, t);
    }
    return hit && t > tmin && t < tmax;
}

// Unit geometric front normal at a point on p: triangle and parallelogram e1 x e2, sphere and
// cylinder outward, disc its normal.
vec3 primitive_normal(Primitive p, vec3 hit_point) {
    if (p.kind == PRIM_TRIANGLE || p.kind == PRIM_PARALLELOGRAM) {
        return normalize(cross(p.p1.xyz, p.p2.xyz));
    } else if (p.kind == PRIM_SPHERE || p.kind == PRIM_CLIPPED_SPHERE) {
        return normalize(hit_point - p.p0.xyz);
    } else if (p.kind == PRIM_CYLINDER) {
        vec3 v = hit_point - p.p0.xyz;
        vec3 axis = p.p1.xyz;
        return normalize(v - axis * (dot(v, axis) / dot(axis, axis)));
    } else if (p.kind == PRIM_DISC) {
        return normalize(p.p1.xyz);
    }
    return vec3(0.0, 0.0, 1.0);
}

// Entry t of the ray into the node's box clipped to [tmin, tmax], or BVH_MISS on a miss.
// inv_d is 1/d, +-inf for a zero component. The only NaN left, 0 * inf (origin on a slab plane
// of a ray parallel to it), either rejects through <= or is dropped by min/max: both are
// right, since boxes are padded strictly around their primitives.
float bvh_box_entry(uint node, vec3 o, vec3 inv_d, float tmin, float tmax) {
    vec3 t0 = (nodes[node].min_corner - o) * inv_d;
    vec3 t1 = (nodes[node].max_corner - o) * inv_d;
    vec3 t_small = min(t0, t1);
    vec3 t_big = max(t0, t1);
    float t_near = max(max(t_small.x, t_small.y), max(t_small.z, tmin));
    float t_far = min(min(t_big.x, t_big.y), min(t_big.z, tmax));
    return t_near <= t_far ? t_near : BVH_MISS;
}

bool bvh_is_empty() {
    return nodes[0].count == 0u && nodes[0].index == 0u;
}

// Closest hit with t in (0, tmax); hit.prim indexes primitives[]. Visits the nearer child
// first and pushes the farther with its entry t; popped entries beyond the best hit so far
// are skipped. Two hits within BVH_TIE of each other are a tie (coplanar surfaces, such as a
// light set into the ceiling's plane): an emitter wins it, so rounding never decides what
// is seen. (The CPU twin in reference.rs has no materials and keeps the nearer.)
bool is_emitter(uint prim) {
    return any(greaterThan(materials[primitives[prim].material].emission.rgb, vec3(0.0)));
}

bool trace_closest(vec3 o, vec3 d, float tmax, out Hit hit) {
    float best = min(tmax, BVH_FLT_MAX);  // a finite tmax keeps the empty box at +inf missed
    hit.t = best;
    hit.prim = BVH_NO_HIT;
    vec3 inv_d = 1.0 / d;
    if (bvh_is_empty() || bvh_box_entry(0u, o, inv_d, 0.0, best) == BVH_MISS) {
        return false;
    }
    uint stack_node[BVH_STACK_SIZE];
    float stack_t[BVH_STACK_SIZE];
    int sp = 0;
    uint current = 0u;
    while (true) {
        BvhNode node = nodes[current];
        if (node.count > 0u) {
            for (uint i = node.index; i < node.index + node.count; ++i) {
                float t;
                if (intersect_primitive(primitives[i], o, d, 0.0, best * (1.0 + BVH_TIE), t)) {
                    bool tie = hit.prim != BVH_NO_HIT && abs(t - best) <= BVH_TIE * best;
                    if (tie ? (is_emitter(i) && !is_emitter(hit.prim)) : t < best) {
                        best = t;
                        hit.prim = i;
                    }
                }
            }
        } else {
            uint near_child = current + 1u;
            uint far_child = node.index;
            float reach = best * (1.0 + BVH_TIE);
            float t_near = bvh_box_entry(near_child, o, inv_d, 0.0, reach);
            float t_far = bvh_box_entry(far_child, o, inv_d, 0.0, reach);
            if (t_near > t_far) {
                uint c = near_child; near_child = far_child; far_child = c;
                float tn = t_near; t_near = t_far; t_far = tn;
            }
            if (t_near < BVH_MISS) {
                if (t_far < BVH_MISS && sp < BVH_STACK_SIZE) {
                    stack_node[sp] = far_child;
                    stack_t[sp] = t_far;
                    ++sp;
                }
                current = near_child;
                continue;
            }
        }
        // Pop the nearest pending node still in front of the best hit.
        bool found = false;
        while (sp > 0) {
            --sp;
            if (stack_t[sp] <= best * (1.0 + BVH_TIE)) {
                current = stack_node[sp];
                found = true;
                break;
            }
        }
        if (!found) {
            break;
        }
    }
    hit.t = best;
    return hit.prim != BVH_NO_HIT;
}

// Whether anything blocks the segment o -> end, i.e. meets it at a parameter in
// (BVH_SHADOW_ORIGIN_EPSILON, 1 - BVH_SHADOW_EPSILON) of d = end - o. Stops at the first blocker.
bool trace_any(vec3 o, vec3 end) {
    vec3 d = end - o;
    float tmin = BVH_SHADOW_ORIGIN_EPSILON;
    float tmax = 1.0 - BVH_SHADOW_EPSILON;  // far below BVH_MISS
    vec3 inv_d = 1.0 / d;
    if (bvh_is_empty() || bvh_box_entry(0u, o, inv_d, tmin, tmax) == BVH_MISS) {
        return false;
    }
    uint stack_node[BVH_STACK_SIZE];
    float stack_t[BVH_STACK_SIZE];
    int sp = 0;
    uint current = 0u;
    while (true) {
        BvhNode node = nodes[current];
        if (node.count > 0u) {
            for (uint i = node.index; i < node.index + node.count; ++i) {
                float t;
                if (intersect_primitive(primitives[i], o, d, tmin, tmax, t)) {
                    return true;
                }
            }
        } else {
            uint near_child = current + 1u;
            uint far_child = node.index;
            float t_near = bvh_box_entry(near_child, o, inv_d, tmin, tmax);
            float t_far = bvh_box_entry(far_child, o, inv_d, tmin, tmax);
            if (t_near > t_far) {
                uint c = near_child; near_child = far_child; far_child = c;
                float tn = t_near; t_near = t_far; t_far = tn;
            }
            if (t_near < BVH_MISS) {
                if (t_far < BVH_MISS && sp < BVH_STACK_SIZE) {
                    stack_node[sp] = far_child;
                    stack_t[sp] = t_far;
                    ++sp;
                }
                current = near_child;
                continue;
            }
        }
        bool found = false;
        while (sp > 0) {
            --sp;
            if (stack_t[sp] < tmax) {
                current = stack_node[sp];
                found = true;
                break;
            }
        }
        if (!found) {
            break;
        }
    }
    return false;
}

#endif
