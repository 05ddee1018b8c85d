// The shader side of every struct the host uploads: one definition each, mirrored by
// src/gpu/layout.rs and checked against it by tests/layout.rs (naga reflection).
// std430: vectors are vec4 so no member depends on vec3 padding rules.
#ifndef RADIORAY_LAYOUT_GLSL
#define RADIORAY_LAYOUT_GLSL

// GpuPrimitive.kind
#define PRIM_TRIANGLE      0u  // p0 = a, p1 = b - a, p2 = c - a
#define PRIM_PARALLELOGRAM 1u  // p0 = origin, p1 = edge u, p2 = edge v
#define PRIM_SPHERE        2u  // p0.xyz = centre, p0.w = radius
#define PRIM_CYLINDER      3u  // p0.xyz = base, p0.w = radius, p1.xyz = top - base (open side)
#define PRIM_DISC          4u  // p0.xyz = centre, p0.w = radius, p1.xyz = unit normal
#define PRIM_CLIPPED_SPHERE 5u // p0 = sphere, p1.xyz = unit clip normal n, p1.w = offset h:
                               // the part with (x - centre) . n <= h

#define MAX_SOURCE_VERTICES 8

// 64 bytes, both children's boxes (Aila & Laine): xy0 / xy1 = child 0's / 1's
// (min.x, max.x, min.y, max.y), z01 = (min.z0, max.z0, min.z1, max.z1); children[c]: an
// interior node's index, or with BVH_REF_LEAF a leaf (first primitive, count - 1 << 26).
struct BvhNode {
    vec4 xy0;
    vec4 xy1;
    vec4 z01;
    uvec2 children;
    uint _pad0;
    uint _pad1;
};
#define BVH_REF_LEAF 0x80000000u
#define BVH_REF_FIRST_MASK 0x03ffffffu
#define BVH_REF_COUNT_SHIFT 26
#define BVH_REF_COUNT_MASK 0x1fu
#define BVH_REF_EMPTY 0xffffffffu

// p2.w = 1.0 for an emitter's primitive (the closest-hit tie rule), else 0.
struct Primitive {
    vec4 p0;
    vec4 p1;
    vec4 p2;
    uint kind;
    uint material;
    uint face;
    uint object;
};

struct Material {
    vec4 diffuse;       // rho (rgb), w = base-colour texture index + 1 (0: none)
    vec4 emission;      // L_e radiance (rgb), front side only
    vec4 mirror;        // mirror weight (rgb)
    vec4 transmission;  // dielectric weight (rgb), w = ior
    vec4 albedo;        // mean rho (texture included): pass 1 and the reduction
};

struct Texture {
    uint offset;  // first texel in texels[]
    uint width;
    uint height;
    uint _pad;
};

// A triangle's texture coordinates; primitives[i].p0.w holds the bits of index + 1.
struct TriangleUv {
    vec4 ab;  // (u_a, v_a, u_b, v_b)
    vec4 c;   // (u_c, v_c, -, -)
};

struct Source {
    vec4 vertices[MAX_SOURCE_VERTICES];  // ccw seen from the front
    vec4 normal_area;                    // unit front normal, w = area
    vec4 radiosity;                      // B the source shoots (rgb)
    uint vertex_count;
    uint face;
    uint object;
    uint _pad;
};

struct PointLight {
    vec4 position;
    vec4 intensity;  // W/sr (rgb)
};

struct Frame {
    vec4 eye;
    vec4 forward;
    vec4 right;   // half image width at unit distance
    vec4 up;      // half image height at unit distance
    uint width;
    uint height;
    uint spp;
    uint max_depth;
    uint seed;
    uint shadow_rays;
    uint shadow_grid_m;
    uint shadow_grid_n;
    uint pixel_grid_m;
    uint pixel_grid_n;
    uint source_count;
    uint point_light_count;
    uint gather_rays;
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

struct Tile {
    uint x0;
    uint y0;
    uint width;
    uint height;
};

struct PathParams {
    uint x0;
    uint y0;
    uint width;
    uint height;
    uint first_sample;
    uint sample_count;
    uint _pad0;
    uint _pad1;
};

struct BenchRay {
    vec4 origin;     // w = tmax (closest hit)
    vec4 direction;  // unit; w = any-hit segment length
};

struct RayBenchParams {
    uint count;
    uint row;
    uint _pad0;
    uint _pad1;
};

struct ProbeQuery {
    vec4 a;
    vec4 b;
};

struct ProbeParams {
    uint mode;
    uint count;
    uint source;
    uint seed;
};

// Descriptor bindings of set 0, shared by every kernel that traces rays.
#define BINDING_FRAME       0
#define BINDING_NODES       1
#define BINDING_PRIMITIVES  2
#define BINDING_MATERIALS   3
#define BINDING_SOURCES     4
#define BINDING_POINT_LIGHTS 5
#define BINDING_INDIRECT    6
#define BINDING_OUTPUT      7
#define BINDING_PROBE       8
#define BINDING_TEXELS      16
#define BINDING_TEXTURES    17
#define BINDING_UVS         18

#endif

#ifndef RADIORAY_LAYOUT_PASS1_GLSL
#define RADIORAY_LAYOUT_PASS1_GLSL
// Received radiosity is per side: index 2 * point + side, side 0 the front.
struct SamplePoint {
    vec4 position;
    vec4 normal;  // front normal
    uint face;
    uint material;
    uint _pad0;
    uint _pad1;
};

struct Face {
    vec4 rho_area;  // rgb = rho_i, w = A_i
    vec4 shot;      // front radiosity already shot as a source
    uint first_sample;
    uint sample_count;
    uint shoot_step;  // the step it shot at, NEVER_SHOT if none
    uint shoot_side;  // the side it shot from (0 front, 1 back)
};
#define NEVER_SHOT 0xffffffffu

// Per side (0 front, 1 back): indirect irradiance, W/m^2.
struct FaceIndirect {
    vec4 total[2];         // every bounce after the direct light
    vec4 beyond_first[2];  // less the first bounce off directly lit diffuse surfaces
};

struct EnergySums {
    vec4 rho_area;        // rgb = sum rho_i A_i, w = sum A_i
    vec4 value_area;      // rgb = sum U_i A_i
    vec4 rho_value_area;  // rgb = sum rho_i U_i A_i
};

struct Pass1Params {
    uint shooter;
    uint sample_count;
    uint step;
    uint seed;
};

struct PhotonParams {
    vec4 fixed_scale;  // rgb: 2^48 / total shot power
    uint shooter;
    uint step;
    uint seed;
    uint photon_count;
    uint flags;
    uint first_photon;  // this dispatch's first photon (dispatches split to the group-count limit)
    uint _pad1;
    uint _pad2;
};

struct ReduceParams {
    vec4 ambient;      // INDIRECT: ambient radiosity; PHOTON_INDIRECT: tail factor q/(1-q)
    vec4 photon_unit;  // PHOTON_INDIRECT: W per fixed-point unit
    uint mode;
    uint count;
    uint in_offset;
    uint out_offset;
};

#define POINT_LIGHT_BIT 0x80000000u

// The photons' bins (src/gpu/layout.rs, mod photon): per face and side PHOTON_CLASSES
// classes, then PHOTON_SPECIALS totals, each 3 channels of (low, high) u32 words.
#define PHOTON_DIRECT 0u
#define PHOTON_FIRST_BOUNCE 1u
#define PHOTON_LATER 2u
#define PHOTON_LAST_FLIGHT 3u
#define PHOTON_CLASSES 4u
#define PHOTON_EMITTED 0u
#define PHOTON_ESCAPED 1u
#define PHOTON_ABSORBED 2u
#define PHOTON_PASSED 3u
#define PHOTON_IN_FLIGHT 4u
#define PHOTON_CAPPED 5u
#define PHOTON_FLIGHT_BEFORE_LAST 6u
#define PHOTON_FLIGHT_LAST 7u
#define PHOTON_ROULETTE_LOST 8u
#define PHOTON_ROULETTE_GAINED 9u
#define PHOTON_SPECIALS 10u
#define PHOTON_FLIGHTS 4u
#define PHOTON_MAX_FLIGHTS 32u
#define PHOTON_MAX_SEGMENTS 48u
#define PHOTON_FLAG_VERTEX_STEP 1u
#define PHOTON_FLAG_DROP_ONE 2u

#define REDUCE_FACES 0u
#define REDUCE_PARTIALS 1u
#define REDUCE_INDIRECT 2u
#define REDUCE_PHOTON_INDIRECT 3u
#define REDUCE_WORKGROUP 256

// Bindings of pass 1 and the reduction (after the scene's 0..8).
#define BINDING_SAMPLES          9
#define BINDING_SAMPLE_RADIOSITY 10
#define BINDING_SAMPLE_GATHERED  11
#define BINDING_FACES            13
#define BINDING_PARTIALS         14
#define BINDING_PHOTON_BINS      15
#endif
