#!/usr/bin/env python3
"""Writes the glTF seeds of the fuzzer (tests/fuzz/corpus/gltf): small files that between
them use every part of the importer (indexed and plain triangles, strips, a hierarchy with
matrix and TRS transforms, cameras, punctual lights, emissive, transmissive and textured
materials with an embedded PNG, an external .bin, a .glb). Run once; the files are committed."""
import base64, json, struct, zlib, os

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "gltf")

def png(w, h, rgba):
    raw = b"".join(b"\0" + bytes(rgba[y * w * 4:(y + 1) * w * 4]) for y in range(h))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")

class G:
    def __init__(self):
        self.root = {"asset": {"version": "2.0", "generator": "radioray fuzz corpus"}}
        self.bin = bytearray()
    def push(self, key, item):
        self.root.setdefault(key, []).append(item)
        return len(self.root[key]) - 1
    def view(self, data):
        while len(self.bin) % 4:
            self.bin.append(0)
        off = len(self.bin)
        self.bin += data
        return self.push("bufferViews", {"buffer": 0, "byteOffset": off, "byteLength": len(data)})
    def positions(self, p):
        v = self.view(b"".join(struct.pack("<3f", *x) for x in p))
        lo = [min(x[i] for x in p) for i in range(3)]
        hi = [max(x[i] for x in p) for i in range(3)]
        return self.push("accessors", {"bufferView": v, "componentType": 5126, "count": len(p), "type": "VEC3", "min": lo, "max": hi})
    def uvs(self, uv):
        v = self.view(b"".join(struct.pack("<2f", *x) for x in uv))
        return self.push("accessors", {"bufferView": v, "componentType": 5126, "count": len(uv), "type": "VEC2"})
    def indices(self, i, short=False):
        v = self.view(b"".join(struct.pack("<H" if short else "<I", x) for x in i))
        return self.push("accessors", {"bufferView": v, "componentType": 5123 if short else 5125, "count": len(i), "type": "SCALAR"})
    def with_buffer(self, uri):
        r = json.loads(json.dumps(self.root))
        b = {"byteLength": len(self.bin)}
        if uri is not None:
            b["uri"] = uri
        r["buffers"] = [b]
        return r
    def embedded(self, name):
        uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()
        open(os.path.join(HERE, name), "w").write(json.dumps(self.with_buffer(uri), indent=1))
    def external(self, name, bin_name):
        open(os.path.join(HERE, bin_name), "wb").write(bytes(self.bin))
        open(os.path.join(HERE, name), "w").write(json.dumps(self.with_buffer(bin_name), indent=1))
    def glb(self, name):
        j = json.dumps(self.with_buffer(None)).encode()
        j += b" " * (-len(j) % 4)
        b = bytes(self.bin) + b"\0" * (-len(self.bin) % 4)
        out = b"glTF" + struct.pack("<II", 2, 0) + struct.pack("<I", len(j)) + b"JSON" + j + struct.pack("<I", len(b)) + b"BIN\0" + b
        out = out[:8] + struct.pack("<I", len(out)) + out[12:]
        open(os.path.join(HERE, name), "wb").write(out)

QUAD = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
QI = [0, 1, 2, 0, 2, 3]

def room():
    g = G()
    white = g.push("materials", {"name": "white", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}})
    lamp = g.push("materials", {"name": "lamp", "emissiveFactor": [1, 1, 1], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 20}}})
    glass = g.push("materials", {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0},
                                  "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.5}}})
    mirror = g.push("materials", {"name": "mirror", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 1, "roughnessFactor": 0}})
    p = g.positions(QUAD)
    i = g.indices(QI)
    strip = g.indices([0, 1, 3, 2], short=True)
    floor = g.push("meshes", {"name": "Floor", "primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": white}]})
    light = g.push("meshes", {"name": "Light", "primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": lamp}]})
    pane = g.push("meshes", {"name": "Pane", "primitives": [{"attributes": {"POSITION": p}, "indices": strip, "mode": 5, "material": glass}]})
    plain = g.positions([[0, 0, 0], [1, 0, 0], [0, 0, 1]])
    tri = g.push("meshes", {"name": "Tri", "primitives": [{"attributes": {"POSITION": plain}, "material": mirror}]})
    cam = g.push("cameras", {"name": "main", "type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1, "aspectRatio": 1.333}})
    g.root["extensionsUsed"] = ["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"]
    g.root["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [1, 0.9, 0.8], "intensity": 50}, {"type": "spot", "intensity": 20, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}]}}
    nodes = [
        {"name": "floor", "mesh": floor, "rotation": [-0.7071068, 0, 0, 0.7071068], "scale": [4, 4, 1], "translation": [-2, 0, 2]},
        {"name": "light", "mesh": light, "matrix": [1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, -0.5, 2.9, -0.5, 1]},
        {"name": "group", "children": [3, 4], "translation": [0, 0.5, 0]},
        {"name": "pane", "mesh": pane, "scale": [0.5, 0.5, 0.5]},
        {"name": "tri", "mesh": tri},
        {"name": "bulb", "translation": [0, 2, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "spot", "translation": [1, 2, 0], "rotation": [-0.7071068, 0, 0, 0.7071068], "extensions": {"KHR_lights_punctual": {"light": 1}}},
        {"name": "eye", "camera": cam, "translation": [0, 1, 4]},
    ]
    for n in nodes:
        g.push("nodes", n)
    g.push("scenes", {"nodes": [0, 1, 2, 5, 6, 7]})
    g.root["scene"] = 0
    return g

def textured():
    g = G()
    img = png(2, 2, [255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 128, 128, 128, 255])
    g.push("images", {"uri": "data:image/png;base64," + base64.b64encode(img).decode()})
    g.push("samplers", {"wrapS": 10497, "wrapT": 33648})
    g.push("textures", {"source": 0, "sampler": 0})
    m = g.push("materials", {"name": "checker", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}})
    lamp = g.push("materials", {"name": "lamp", "emissiveFactor": [5, 5, 5]})
    p = g.positions(QUAD)
    uv = g.uvs([[0, 0], [2, 0], [2, 2], [0, 2]])
    i = g.indices(QI)
    mesh = g.push("meshes", {"name": "Board", "primitives": [{"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "indices": i, "material": m}]})
    lmesh = g.push("meshes", {"name": "Lamp", "primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": lamp}]})
    cam = g.push("cameras", {"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.01}})
    g.push("nodes", {"name": "board", "mesh": mesh})
    g.push("nodes", {"name": "lamp", "mesh": lmesh, "translation": [0, 0, 2], "rotation": [1, 0, 0, 0]})
    g.push("nodes", {"name": "eye", "camera": cam, "translation": [0.5, 0.5, 3]})
    g.push("scenes", {"nodes": [0, 1, 2]})
    g.root["scene"] = 0
    return g

os.makedirs(HERE, exist_ok=True)
room().embedded("room.gltf")
room().glb("room.glb")
textured().embedded("textured.gltf")
textured().external("external.gltf", "external.bin")
textured().glb("textured.glb")
