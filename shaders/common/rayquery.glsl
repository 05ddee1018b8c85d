// trace_closest and trace_any through VK_KHR_ray_query (`--accel rayquery`), with the
// semantics of the compute traversal in bvh.glsl. Included by bvh.glsl in the `_rq` variants
// of the kernels (build.rs adds `#extension GL_EXT_ray_query` and ACCEL_RAYQUERY); the host
// side is src/gpu/accel.rs, which builds the acceleration structures from the same
// BVH-ordered primitive records, so hit.prim indexes primitives[] as in the compute path and
// shading is the same code.
//
// The TLAS holds up to three instances, each one BLAS of one geometry:
// - surfaces' triangles (mask RQ_MASK_SURFACES): the non-emitting triangles and
//   parallelograms (two triangles each), opaque, so the driver tests and commits them;
// - surfaces' boxes (RQ_MASK_SURFACES): the non-emitting spheres, clipped spheres,
//   cylinders and discs as AABBs, each candidate run through our exact test;
// - emitters' boxes (RQ_MASK_EMITTERS): every emitting primitive of any kind as an AABB,
//   exact test. They are apart so the emitter tie rule can see an emitter just behind the
//   nearest surface, which a committed hit would have culled.
// accel_prims[custom index + primitive index] is the entry's index into primitives[].
//
// Differences from bvh.glsl, all on sets of rays of measure zero: the driver's (watertight)
// triangle test decides which triangle a ray meets where ours (Möller–Trumbore) would be
// undecided, on a shared edge or a parallelogram's diagonal; its range is closed where ours
// is open; and of two non-emitting triangles at exactly the same t it keeps either, not the
// lower index. The t of a triangle hit is recomputed by our test, so hit points, and the
// rays spawned from them, have the same bits as in the compute path.

#ifndef RADIORAY_RAYQUERY_GLSL
#define RADIORAY_RAYQUERY_GLSL

layout(set = 0, binding = BINDING_TLAS) uniform accelerationStructureEXT scene_tlas;
layout(std430, set = 0, binding = BINDING_ACCEL_PRIMS) readonly buffer AccelPrimBuffer { uint accel_prims[]; };

#define RQ_MASK_SURFACES 0x01u
#define RQ_MASK_EMITTERS 0x02u

// Closest hit with t in (0, tmax); hit.prim indexes primitives[]. Tie rule as bvh_traverse:
// the nearest hit n (lowest index among equal t), unless an emitter's primitive lies within
// BVH_TIE of n, relative: then the nearest such emitter (lowest index among equal t).
bool trace_closest(vec3 o, vec3 d, float tmax, out Hit hit) {
    float limit = min(tmax, BVH_FLT_MAX);
    // 1. The nearest surface that does not emit.
    float nearest = limit;
    uint nearest_prim = BVH_NO_HIT;
    rayQueryEXT q;
    rayQueryInitializeEXT(q, scene_tlas, gl_RayFlagsNoneEXT, RQ_MASK_SURFACES, o, 0.0, d, limit);
    while (rayQueryProceedEXT(q)) {
        // Only boxes come here: the opaque triangles the driver commits itself.
        if (rayQueryGetIntersectionTypeEXT(q, false) == gl_RayQueryCandidateIntersectionAABBEXT) {
            uint i = accel_prims[rayQueryGetIntersectionInstanceCustomIndexEXT(q, false)
                                 + rayQueryGetIntersectionPrimitiveIndexEXT(q, false)];
            bool committed = rayQueryGetIntersectionTypeEXT(q, true) != gl_RayQueryCommittedIntersectionNoneEXT;
            float reach = committed ? rayQueryGetIntersectionTEXT(q, true) : limit;
            float t;
            // The range (0, limit) gives the same root as (0, reach) wherever it is nearer.
            if (intersect_primitive_at(i, o, d, 0.0, limit, t)) {
                // At exactly the committed t, the lower index wins, as in bvh_traverse.
                bool nearer = t < reach
                    || (t == reach && i < accel_prims[rayQueryGetIntersectionInstanceCustomIndexEXT(q, true)
                                                      + rayQueryGetIntersectionPrimitiveIndexEXT(q, true)]);
                if (nearer) {
                    rayQueryGenerateIntersectionEXT(q, t);
                }
            }
        }
    }
    uint kind = rayQueryGetIntersectionTypeEXT(q, true);
    if (kind != gl_RayQueryCommittedIntersectionNoneEXT) {
        nearest_prim = accel_prims[rayQueryGetIntersectionInstanceCustomIndexEXT(q, true)
                                   + rayQueryGetIntersectionPrimitiveIndexEXT(q, true)];
        nearest = rayQueryGetIntersectionTEXT(q, true);
        float t;
        // The driver's t of a triangle, replaced by ours (same bits as the compute path). Where
        // our test misses (the ray grazes an edge) the driver's stands.
        if (kind == gl_RayQueryCommittedIntersectionTriangleEXT && intersect_primitive_at(nearest_prim, o, d, 0.0, limit, t)) {
            nearest = t;
        }
    }

    // 2. The nearest emitter up to BVH_TIE beyond it (only emitters are in this query).
    float reach = min(nearest * (1.0 + BVH_TIE), limit);
    float emitter_t = limit;
    uint emitter_prim = BVH_NO_HIT;
    rayQueryEXT e;
    rayQueryInitializeEXT(e, scene_tlas, gl_RayFlagsNoneEXT, RQ_MASK_EMITTERS, o, 0.0, d, reach);
    while (rayQueryProceedEXT(e)) {
        uint i = accel_prims[rayQueryGetIntersectionInstanceCustomIndexEXT(e, false)
                             + rayQueryGetIntersectionPrimitiveIndexEXT(e, false)];
        float t;
        if (intersect_primitive_at(i, o, d, 0.0, reach, t)) {
            if (t < emitter_t) {
                emitter_t = t;
                emitter_prim = i;
                // Committing shrinks the query to t: emitters whose box starts beyond are culled.
                rayQueryGenerateIntersectionEXT(e, t);
            } else if (t == emitter_t && i < emitter_prim) {
                emitter_prim = i;
            }
        }
    }
    bool emitter_wins = emitter_prim != BVH_NO_HIT && emitter_t - nearest <= BVH_TIE * nearest;
    hit.prim = emitter_wins ? emitter_prim : nearest_prim;
    hit.t = emitter_wins ? emitter_t : nearest;
    return hit.prim != BVH_NO_HIT;
}

// Whether anything blocks the segment o -> end (parameters in (BVH_SHADOW_ORIGIN_EPSILON,
// 1 - BVH_SHADOW_EPSILON) of d = end - o), as bvh.glsl's. Stops at the first blocker.
bool trace_any(vec3 o, vec3 end) {
    vec3 d = end - o;
    float tmin = BVH_SHADOW_ORIGIN_EPSILON;
    float tmax = 1.0 - BVH_SHADOW_EPSILON;
    rayQueryEXT q;
    rayQueryInitializeEXT(q, scene_tlas, gl_RayFlagsTerminateOnFirstHitEXT, RQ_MASK_SURFACES | RQ_MASK_EMITTERS, o, tmin, d, tmax);
    while (rayQueryProceedEXT(q)) {
        if (rayQueryGetIntersectionTypeEXT(q, false) == gl_RayQueryCandidateIntersectionAABBEXT) {
            uint i = accel_prims[rayQueryGetIntersectionInstanceCustomIndexEXT(q, false)
                                 + rayQueryGetIntersectionPrimitiveIndexEXT(q, false)];
            float t;
            if (intersect_primitive_at(i, o, d, tmin, tmax, t)) {
                rayQueryGenerateIntersectionEXT(q, t);
            }
        }
    }
    return rayQueryGetIntersectionTypeEXT(q, true) != gl_RayQueryCommittedIntersectionNoneEXT;
}

#endif
