// The scene's storage buffers (set 0), shared by every kernel that traces rays.
#ifndef RADIORAY_SCENE_BUFFERS_GLSL
#define RADIORAY_SCENE_BUFFERS_GLSL
#include "layout.glsl"

layout(std430, set = 0, binding = BINDING_FRAME) readonly buffer FrameBuffer { Frame frame; };
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer MaterialBuffer { Material materials[]; };
layout(std430, set = 0, binding = BINDING_SOURCES) readonly buffer SourceBuffer { Source sources[]; };
layout(std430, set = 0, binding = BINDING_POINT_LIGHTS) readonly buffer PointLightBuffer { PointLight point_lights[]; };
// The indirect component of every face per side (an irradiance); zero until pass 1 fills it.
layout(std430, set = 0, binding = BINDING_INDIRECT) readonly buffer IndirectBuffer { FaceIndirect face_indirect[]; };

// Base-colour textures: RGBA8 sRGB texels packed in uints, and each texture's place.
layout(std430, set = 0, binding = BINDING_TEXTURES) readonly buffer TextureBuffer { Texture textures[]; };

// The arrays that grow with the scene: nodes[], primitives[], triangle_uvs[], texels[]
// here, triangle_nodes[] and node_indirect[] (indirect.glsl) through SCENE_ARRAY.
#ifdef SCENE_ADDRESSES
// Read through buffer device addresses (build.rs's default variant, where the device has
// bufferDeviceAddress): no descriptor binds them, so maxStorageBufferRange (128 MiB on
// lavapipe) does not bound a scene; device memory does.
layout(std430, set = 0, binding = BINDING_SCENE_ADDRESSES) restrict readonly buffer SceneAddressBuffer { SceneAddresses scene_addresses; };
#define SCENE_ARRAY(Type, name, binding_number, align) \
    layout(buffer_reference, std430, buffer_reference_align = align) restrict readonly buffer Type##Array { Type v[]; };
#define SCENE_ARRAY_AT(Type, address) (Type##Array(scene_addresses.address).v)
#else
// Bound as storage buffers (devices without bufferDeviceAddress): each up to
// maxStorageBufferRange.
#define SCENE_ARRAY(Type, name, binding_number, align) \
    layout(std430, set = 0, binding = binding_number) readonly buffer Type##Buffer { Type name[]; };
#endif

SCENE_ARRAY(BvhNode, nodes, BINDING_NODES, 16)
SCENE_ARRAY(Primitive, primitives, BINDING_PRIMITIVES, 16)
SCENE_ARRAY(TriangleUv, triangle_uvs, BINDING_UVS, 16)
SCENE_ARRAY(uint, texels, BINDING_TEXELS, 4)
#ifdef SCENE_ADDRESSES
#define nodes SCENE_ARRAY_AT(BvhNode, nodes)
#define primitives SCENE_ARRAY_AT(Primitive, primitives)
#define triangle_uvs SCENE_ARRAY_AT(TriangleUv, uvs)
#define texels SCENE_ARRAY_AT(uint, texels)
#endif

#endif
