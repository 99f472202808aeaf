#!/usr/bin/env python3
"""Writes the glTF test models of tests/cli/gltf_input.rs (run from this folder).

room.gltf + room.bin + checker.png, and room.glb (the same, self-contained):
a floor with a half-white checker texture, a lamp (a triangle fan) above it
with an emissive strength, a mirrored wall (a triangle strip, and a line
primitive) whose texture is missing, a perspective camera, a point light and
a spot light (a child of the lamp node).
"""
import json, struct, zlib

def png(width, height, rows):
    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + bytes(r) for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))

checker = png(2, 2, [[255, 255, 255, 0, 0, 0], [0, 0, 0, 255, 255, 255]])

bin_ = bytearray()
views = []
accessors = []
def add(data, target=None):
    while len(bin_) % 4:
        bin_.append(0)
    views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data), **({"target": target} if target else {})})
    bin_.extend(data)
    return len(views) - 1
def positions(points):
    v = add(b"".join(struct.pack("<3f", *p) for p in points), 34962)
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    accessors.append({"bufferView": v, "componentType": 5126, "count": len(points), "type": "VEC3", "min": lo, "max": hi})
    return len(accessors) - 1
def indices(ix):
    v = add(b"".join(struct.pack("<H", i) for i in ix), 34963)
    accessors.append({"bufferView": v, "componentType": 5123, "count": len(ix), "type": "SCALAR"})
    return len(accessors) - 1

floor = positions([(0, 0, 0), (1, 0, 0), (1, 0, -1), (0, 0, -1)])
floor_ix = indices([0, 1, 2, 0, 2, 3])
# The lamp faces down: a fan 0 1 2 3 in local y = 0, counter-clockwise from below.
lamp = positions([(0.25, 0, -0.25), (0.25, 0, -0.75), (0.75, 0, -0.75), (0.75, 0, -0.25)])
# The wall, drawn facing +z as a strip, is mirrored in x by its node.
wall = positions([(0, 0, -1), (1, 0, -1), (0, 1, -1), (1, 1, -1)])
line = positions([(0, 0, -1), (0, 1, -1)])

def document(image):
    return {
        "asset": {"version": "2.0", "generator": "tests/corpus/gltf/make_corpus.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4]}],
        "nodes": [
            {"name": "Floor", "mesh": 0},
            {"name": "Lamp", "mesh": 1, "translation": [0, 1, 0], "children": [5]},
            {"name": "Wall", "mesh": 2, "scale": [-1, 1, 1], "translation": [1, 0, 0]},
            {"name": "Camera", "camera": 0, "translation": [0.5, 0.5, 3]},
            {"name": "Bulb", "translation": [0.5, 0.5, -0.5], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "Spot", "translation": [0, -0.1, 0], "extensions": {"KHR_lights_punctual": {"light": 1}}},
        ],
        "meshes": [
            {"name": "FloorMesh", "primitives": [{"attributes": {"POSITION": floor}, "indices": floor_ix, "material": 0}]},
            {"name": "LampMesh", "primitives": [{"attributes": {"POSITION": lamp}, "mode": 6, "material": 1}]},
            {"name": "WallMesh", "primitives": [
                {"attributes": {"POSITION": wall}, "mode": 5, "material": 2},
                {"attributes": {"POSITION": line}, "mode": 1, "material": 2},
            ]},
        ],
        "materials": [
            {"name": "checker", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "baseColorTexture": {"index": 0}}},
            {"name": "lamp", "emissiveFactor": [1, 0.5, 0.25], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8}}},
            {"name": "painted white", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "baseColorTexture": {"index": 1}}},
        ],
        "textures": [{"source": 0}, {"source": 1}],
        "images": [image, {"uri": "missing.png"}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.01}}],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "bulb", "type": "point", "color": [1, 0.5, 0.5], "intensity": 100},
            {"type": "spot", "intensity": 20, "range": 5, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
        ]}},
        "accessors": accessors,
        "bufferViews": views,
    }

external = document({"uri": "checker.png"})
external["buffers"] = [{"uri": "room.bin", "byteLength": len(bin_)}]
with open("room.gltf", "w") as f:
    json.dump(external, f, indent=1)
with open("room.bin", "wb") as f:
    f.write(bin_)
with open("checker.png", "wb") as f:
    f.write(checker)

image_view = add(checker)
embedded = document({"bufferView": image_view, "mimeType": "image/png"})
embedded["buffers"] = [{"byteLength": len(bin_)}]
text = json.dumps(embedded).encode()
text += b" " * (-len(text) % 4)
while len(bin_) % 4:
    bin_.append(0)
glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(bin_))
glb += struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(bin_), b"BIN\0") + bytes(bin_)
with open("room.glb", "wb") as f:
    f.write(glb)
