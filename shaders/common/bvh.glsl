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
// Nodes: 64 bytes holding both children's boxes (Aila & Laine 2009), so one record per step
// tests both children; node 0 is the root. Empty scene: node 0's children are BVH_REF_EMPTY
// with boxes at +inf that no ray enters; both traces end at the root.
//
// llvmpipe (lavapipe) runs a workgroup as 8-lane SIMD chunks: both sides of a branch run for
// every lane, and a buffer read at per-lane addresses is a scalar loop over the lanes. So
// the traversal is one loop shaped as Aila & Laine's while-while (descend to a leaf, then
// test it), reads only what it uses, and the leaf test holds code for the primitive kinds
// the scene has only (PRIMITIVE_KINDS, features.glsl).
#ifndef RADIORAY_BVH_GLSL
#define RADIORAY_BVH_GLSL
#include "features.glsl"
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

bool has_primitive_kind(uint kind) {
    return (primitive_kinds() & (1u << kind)) != 0u;
}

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

// The kind of primitive i, read only where the scene has more than one.
uint primitive_kind_at(uint i) {
    uint kinds = primitive_kinds();
    if ((kinds & (kinds - 1u)) == 0u) {
        return uint(findLSB(kinds));
    }
    return primitives[i].kind;
}

// Nearest t in (tmin, tmax) where o + t d meets primitives[i]. One block per group of kinds
// that share their math (triangle and parallelogram; sphere and clipped sphere), each
// compiled only if the scene has such a primitive, and each reading only what it needs.
bool intersect_primitive_at(uint i, vec3 o, vec3 d, float tmin, float tmax, out float t) {
    uint kind = primitive_kind_at(i);
    bool hit = false;
    t = 0.0;
    float tk;
    if ((has_primitive_kind(PRIM_TRIANGLE) || has_primitive_kind(PRIM_PARALLELOGRAM)) && kind <= PRIM_PARALLELOGRAM) {
        bool parallelogram = has_primitive_kind(PRIM_PARALLELOGRAM) && (!has_primitive_kind(PRIM_TRIANGLE) || kind == PRIM_PARALLELOGRAM);
        bool h = intersect_planar(primitives[i].p0.xyz, primitives[i].p1.xyz, primitives[i].p2.xyz, parallelogram, o, d, tk);
        hit = h && tk > tmin && tk < tmax;
        t = tk;
    }
    if ((has_primitive_kind(PRIM_SPHERE) || has_primitive_kind(PRIM_CLIPPED_SPHERE)) && (kind == PRIM_SPHERE || kind == PRIM_CLIPPED_SPHERE)) {
        bool clipped = has_primitive_kind(PRIM_CLIPPED_SPHERE) && (!has_primitive_kind(PRIM_SPHERE) || kind == PRIM_CLIPPED_SPHERE);
        vec4 s = primitives[i].p0;
        if (clipped) {
            vec4 plane = primitives[i].p1;
            hit = intersect_clipped_sphere(s.xyz, s.w, plane.xyz, plane.w, o, d, tmin, tmax, tk);
        } else {
            hit = intersect_sphere(s.xyz, s.w, o, d, tmin, tmax, tk);
        }
        t = tk;
    }
    if (has_primitive_kind(PRIM_CYLINDER) && kind == PRIM_CYLINDER) {
        vec4 base = primitives[i].p0;
        hit = intersect_cylinder(base.xyz, base.w, primitives[i].p1.xyz, o, d, tmin, tmax, tk);
        t = tk;
    }
    if (has_primitive_kind(PRIM_DISC) && kind == PRIM_DISC) {
        vec4 c = primitives[i].p0;
        bool h = intersect_disc(c.xyz, c.w, primitives[i].p1.xyz, o, d, tk);
        hit = h && tk > tmin && tk < tmax;
        t = tk;
    }
    return hit;
}

// Nearest t in (tmin, tmax) where o + t d meets p (any kind; for callers holding a record).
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

// Entry t of the ray into a child's box (xy = (min.x, max.x, min.y, max.y), z = (min.z,
// max.z)) clipped to [tmin, tmax], or BVH_MISS on a miss. inv_d is 1/d, +-inf for a zero
// component. The only NaN left, 0 * inf (origin on a slab plane of a ray parallel to it),
// either rejects through <= or is dropped by min/max: both are right, since boxes are padded
// strictly around their primitives.
float bvh_child_entry(vec4 xy, vec2 z, vec3 o, vec3 inv_d, float tmin, float tmax) {
    vec3 t0 = (vec3(xy.x, xy.z, z.x) - o) * inv_d;
    vec3 t1 = (vec3(xy.y, xy.w, z.y) - o) * inv_d;
    vec3 t_small = min(t0, t1);
    vec3 t_big = max(t0, t1);
    float t_near = max(max(t_small.x, t_small.y), max(t_small.z, tmin));
    float t_far = min(min(t_big.x, t_big.y), min(t_big.z, tmax));
    return t_near <= t_far ? t_near : BVH_MISS;
}

#ifdef ACCEL_RAYQUERY
// `--accel rayquery`: the same two queries through VK_KHR_ray_query (build.rs compiles every
// tracing kernel a second time with ACCEL_RAYQUERY defined).
#include "rayquery.glsl"
#else

// The one traversal of both queries; any_hit is a constant at every call, so the driver
// keeps only its policy's code.
// - Closest hit (any_hit false): hits in (tmin, tmax); the nearer child first, the farther
//   pushed with its entry t and skipped at the pop if beyond the nearest hit so far. The tie
//   rule, order-independent: let n be the nearest hit (lowest index among equal t); an
//   emitter's primitive (p2.w = 1) within BVH_TIE of n, relative, wins over it (the nearest
//   such, lowest index among equal t), so a light set into the ceiling's plane shows whatever
//   order the BVH or the driver tests them in.
// - Any hit (any_hit true): stops at the first hit in (tmin, tmax); the range never shrinks,
//   so the stack holds no entry t.
// Stack: BVH_STACK_SIZE entries, one push per level at most (the build bounds the depth).
bool bvh_traverse(vec3 o, vec3 d, float tmin, float tmax, bool any_hit, out Hit hit) {
    float limit = min(tmax, BVH_FLT_MAX);  // a finite limit keeps boxes at +inf missed
    float nearest = limit;
    uint nearest_prim = BVH_NO_HIT;
    float emitter_t = limit;
    uint emitter_prim = BVH_NO_HIT;
    hit.t = limit;
    hit.prim = BVH_NO_HIT;
    vec3 inv_d = 1.0 / d;
    uint stack_ref[BVH_STACK_SIZE];
    float stack_t[BVH_STACK_SIZE];
    int sp = 0;
    uint ref = 0u;
    while (true) {
        // Descend through interior nodes to a leaf; BVH_REF_EMPTY when nothing is left.
        while ((ref & BVH_REF_LEAF) == 0u) {
            float reach = any_hit ? limit : nearest * (1.0 + BVH_TIE);
            vec4 z = nodes[ref].z01;
            float t0 = bvh_child_entry(nodes[ref].xy0, z.xy, o, inv_d, tmin, reach);
            float t1 = bvh_child_entry(nodes[ref].xy1, z.zw, o, inv_d, tmin, reach);
            uvec2 children = nodes[ref].children;
            if (t0 < BVH_MISS && t1 < BVH_MISS) {
                bool swap = t1 < t0;
                if (sp < BVH_STACK_SIZE) {
                    stack_ref[sp] = swap ? children.x : children.y;
                    stack_t[sp] = swap ? t0 : t1;
                    ++sp;
                }
                ref = swap ? children.y : children.x;
            } else if (t0 < BVH_MISS || t1 < BVH_MISS) {
                ref = t0 < BVH_MISS ? children.x : children.y;
            } else {
                // Pop the nearest pending node still in range.
                ref = BVH_REF_EMPTY;
                while (sp > 0) {
                    --sp;
                    if (any_hit || stack_t[sp] <= reach) {
                        ref = stack_ref[sp];
                        break;
                    }
                }
            }
        }
        if (ref == BVH_REF_EMPTY) {
            break;
        }
        uint first = ref & BVH_REF_FIRST_MASK;
        uint end = first + ((ref >> BVH_REF_COUNT_SHIFT) & BVH_REF_COUNT_MASK) + 1u;
        for (uint i = first; i < end; ++i) {
            float reach = any_hit ? limit : nearest * (1.0 + BVH_TIE);
            float t;
            if (intersect_primitive_at(i, o, d, tmin, reach, t)) {
                if (any_hit) {
                    hit.t = t;
                    hit.prim = i;
                    return true;
                }
                if (t < nearest || (t == nearest && i < nearest_prim)) {
                    nearest = t;
                    nearest_prim = i;
                }
                if (primitives[i].p2.w != 0.0 && (t < emitter_t || (t == emitter_t && i < emitter_prim))) {
                    emitter_t = t;
                    emitter_prim = i;
                }
            }
        }
        float reach = any_hit ? limit : nearest * (1.0 + BVH_TIE);
        ref = BVH_REF_EMPTY;
        while (sp > 0) {
            --sp;
            if (any_hit || stack_t[sp] <= reach) {
                ref = stack_ref[sp];
                break;
            }
        }
    }
    if (any_hit) {
        return false;
    }
    bool emitter_wins = emitter_prim != BVH_NO_HIT && emitter_t - nearest <= BVH_TIE * nearest;
    hit.prim = emitter_wins ? emitter_prim : nearest_prim;
    hit.t = emitter_wins ? emitter_t : nearest;
    return hit.prim != BVH_NO_HIT;
}

bool bvh_is_empty() {
    return nodes[0].children == uvec2(BVH_REF_EMPTY);
}

// Closest hit with t in (0, tmax); hit.prim indexes primitives[].
bool trace_closest(vec3 o, vec3 d, float tmax, out Hit hit) {
    return bvh_traverse(o, d, 0.0, tmax, false, hit);
}

// Whether anything blocks the segment o -> end, i.e. meets it at a parameter in
// (BVH_SHADOW_ORIGIN_EPSILON, 1 - BVH_SHADOW_EPSILON) of d = end - o. Stops at the first blocker.
bool trace_any(vec3 o, vec3 end) {
    Hit hit;
    return bvh_traverse(o, end - o, BVH_SHADOW_ORIGIN_EPSILON, 1.0 - BVH_SHADOW_EPSILON, true, hit);
}

#endif  // ACCEL_RAYQUERY

#endif
