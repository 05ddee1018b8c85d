// The scene's storage buffers (set 0), shared by every kernel that traces rays.
#ifndef RADIORAY_SCENE_BUFFERS_GLSL
#define RADIORAY_SCENE_BUFFERS_GLSL
#include "layout.glsl"

layout(std430, set = 0, binding = BINDING_FRAME) readonly buffer FrameBuffer { Frame frame; };
layout(std430, set = 0, binding = BINDING_NODES) readonly buffer NodeBuffer { BvhNode nodes[]; };
layout(std430, set = 0, binding = BINDING_PRIMITIVES) readonly buffer PrimitiveBuffer { Primitive primitives[]; };
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer MaterialBuffer { Material materials[]; };
layout(std430, set = 0, binding = BINDING_SOURCES) readonly buffer SourceBuffer { Source sources[]; };
layout(std430, set = 0, binding = BINDING_POINT_LIGHTS) readonly buffer PointLightBuffer { PointLight point_lights[]; };
// The indirect component of every face per side (an irradiance); zero until pass 1 fills it.
layout(std430, set = 0, binding = BINDING_INDIRECT) readonly buffer IndirectBuffer { FaceIndirect face_indirect[]; };

// Base-colour textures: RGBA8 sRGB texels packed in uints, and each texture's place.
layout(std430, set = 0, binding = BINDING_TEXELS) readonly buffer TexelBuffer { uint texels[]; };
layout(std430, set = 0, binding = BINDING_TEXTURES) readonly buffer TextureBuffer { Texture textures[]; };
layout(std430, set = 0, binding = BINDING_UVS) readonly buffer UvBuffer { TriangleUv triangle_uvs[]; };

#endif
