"""Writes a subset of scenes/city.glb: the terrain, the sun, the camera and every n-th of the
358 buildings, spread evenly over the city's grid. The geometry (the BIN chunk) is copied
unchanged; only the `buildings` node's children change, so kiln draws fewer instances.

    python3 benches/scaling/city_subset.py BUILDINGS OUT.glb

BUILDINGS is how many buildings to keep, 0 (the terrain alone: 8,192 triangles) to 358 (the
whole city: 1,219,620 triangles).
"""

import json
import struct
import sys

GLB_MAGIC = 0x46546C67
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942


def read_glb(path):
    """The JSON document and the BIN chunk's bytes of a binary glTF file."""
    data = open(path, "rb").read()
    magic, _version, _length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
        raise SystemExit(f"{path}: not a binary glTF file")
    json_len, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == CHUNK_JSON
    doc = json.loads(data[20 : 20 + json_len])
    at = 20 + json_len
    bin_len, bin_type = struct.unpack_from("<II", data, at)
    assert bin_type == CHUNK_BIN
    return doc, data[at + 8 : at + 8 + bin_len]


def write_glb(path, doc, binary):
    """A binary glTF file of `doc` and `binary`, each chunk padded to 4 bytes."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", GLB_MAGIC, 2, total))
        f.write(struct.pack("<II", len(text), CHUNK_JSON) + text)
        f.write(struct.pack("<II", len(binary), CHUNK_BIN) + binary)


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    keep = int(sys.argv[1])
    doc, binary = read_glb("scenes/city.glb")
    group = next(n for n in doc["nodes"] if n.get("name") == "buildings")
    all_children = group["children"]
    if not 0 <= keep <= len(all_children):
        raise SystemExit(f"BUILDINGS must be 0 to {len(all_children)}")
    # Evenly spaced picks, so a subset spans the whole grid rather than its first rows.
    group["children"] = [all_children[i * len(all_children) // keep] for i in range(keep)]
    if keep == 0:
        del group["children"]
    write_glb(sys.argv[2], doc, binary)


if __name__ == "__main__":
    main()
