// Specialization constants: features a scene does not use are compiled out by the
// driver (the host sets these from the scene when it creates the pipeline).
#ifndef RADIORAY_FEATURES_GLSL
#define RADIORAY_FEATURES_GLSL

layout(constant_id = 0) const bool HAS_AREA_LIGHTS = true;
layout(constant_id = 1) const bool HAS_POINT_LIGHTS = true;
layout(constant_id = 2) const bool HAS_REFRACTION = true;
layout(constant_id = 3) const bool HAS_MIRRORS = true;
// 0 = area sampling, 1 = Wallace 89 disc, 2 = analytic (Lambert) x visibility
layout(constant_id = 4) const uint FORM_FACTOR = 0u;
// 0 = per face (the paper's; also `none`, with the buffer zeroed), 1 = vertex, 2 = gather
layout(constant_id = 5) const uint INDIRECT_MODE = 0u;
// --shadow-rays auto: 4 rays first, the full count only in a penumbra
layout(constant_id = 6) const bool ADAPTIVE_SHADOW_RAYS = false;

// Primitive kinds the scene has, bit (1 << PRIM_*): the BVH's leaf test holds code for
// these only (bvh.glsl).
layout(constant_id = 7) const uint PRIMITIVE_KINDS = 63u;
// Whether any material has a base-colour texture (texture.glsl samples only then).
layout(constant_id = 8) const bool HAS_TEXTURES = true;

// Read the constants through these functions only. An expression built directly on a
// specialization constant becomes OpSpecConstantOp, which naga (the layout test's SPIR-V
// reader) does not parse; a plain load keeps the SPIR-V simple, and the driver still
// folds the branches away after specialization.
bool has_area_lights() { bool v = HAS_AREA_LIGHTS; return v; }
bool has_point_lights() { bool v = HAS_POINT_LIGHTS; return v; }
bool has_refraction() { bool v = HAS_REFRACTION; return v; }
bool has_mirrors() { bool v = HAS_MIRRORS; return v; }
uint form_factor_mode() { uint v = FORM_FACTOR; return v; }
uint indirect_mode() { uint v = INDIRECT_MODE; return v; }
bool adaptive_shadow_rays() { bool v = ADAPTIVE_SHADOW_RAYS; return v; }
uint primitive_kinds() { uint v = PRIMITIVE_KINDS; return v; }
bool has_textures() { bool v = HAS_TEXTURES; return v; }

#define INDIRECT_FACE 0u
#define INDIRECT_VERTEX 1u
#define INDIRECT_GATHER 2u

#define FORM_FACTOR_AREA 0u
#define FORM_FACTOR_DISC 1u
#define FORM_FACTOR_ANALYTIC 2u

#endif
