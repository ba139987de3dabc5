#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpus (fuzz.md): one small file per format and layout each
reader accepts, made up here (no data set is copied). Usage: make_corpus.py OUT_DIR"""
import os
import struct
import sys

out = sys.argv[1]


def w(target, name, data):
    os.makedirs(f"{out}/{target}", exist_ok=True)
    with open(f"{out}/{target}/{name}", "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


hdr = ("ply\nformat {fmt} 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
       "property list uchar int idx\nelement face 1\nproperty list uchar int vertex_indices\n"
       "element range_grid 2\nproperty list uchar int vertex_indices\nend_header\n")
w("fuzz_ply_cloud", "ascii.ply", hdr.format(fmt="ascii") + "1 2 3 1 7\nnan nan nan 0\n3 0 1 1\n1 0\n0\n")
for fmt, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    body = (struct.pack(e + "fffBi", 1, 2, 3, 1, 7) + struct.pack(e + "fffB", 4, 5, 6, 0) +
            struct.pack(e + "Biii", 3, 0, 1, 1) + struct.pack(e + "Bi", 1, 0) + struct.pack(e + "B", 0))
    w("fuzz_ply_cloud", fmt + ".ply", hdr.format(fmt=fmt).encode() + body)
w("fuzz_ply_cloud", "normals.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
  "property double z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n1 2 3 0 0 1\n")

# PCD: the first byte is the target's keep_invalid switch.
ph = ("VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z rgb\nSIZE 4 4 4 4 4 4 4\nTYPE F F F F F F U\n"
      "COUNT 1 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA {d}\n")
w("fuzz_pcd", "ascii.pcd", "\x01" + ph.format(d="ascii") + "1 2 3 0 0 1 7\nnan nan nan 0 0 1 7\n")
w("fuzz_pcd", "binary.pcd", b"\x00" + ph.format(d="binary").encode() + struct.pack("<ffffffI", 1, 2, 3, 0, 0, 1, 7) +
  struct.pack("<ffffffI", 4, 5, 6, 1, 0, 0, 7))
raw = struct.pack("<ff", 1, 4) + struct.pack("<ff", 2, 5) + struct.pack("<ff", 3, 6)  # field-major
packed = bytes([len(raw) - 1]) + raw  # one LZF literal run
pc = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n"
w("fuzz_pcd", "compressed.pcd", b"\x00" + pc.encode() + struct.pack("<II", len(packed), len(raw)) + packed)
w("fuzz_pcd", "organised.pcd", "\x01VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\n"
  "DATA ascii\n1 2 3\nnan nan nan\n4 5 6\n7 8 9\n")

mh = ("ply\nformat {fmt} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n")
w("fuzz_ply_mesh", "ascii.ply", mh.format(fmt="ascii") + "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n4 0 1 2 3\n")
for fmt, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    body = (b"".join(struct.pack(e + "fff", *v) for v in ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1))) +
            struct.pack(e + "Biii", 3, 0, 1, 2) + struct.pack(e + "Biiii", 4, 0, 1, 2, 3))
    w("fuzz_ply_mesh", fmt + ".ply", mh.format(fmt=fmt).encode() + body)

w("fuzz_pose", "quaternion.txt", "0.1 -0.2 0.5 0 0 0.7071068 0.7071068")
w("fuzz_pose", "visp.pos", "0.05 0.1 0.3 -2.5 0.1 -0.6\n")
w("fuzz_pose", "matrix.txt", "1 0 0 0.1\n0 1 0 0.2\n0 0 1 0.5\n0 0 0 1\n")
w("fuzz_pose", "json.txt", "[[1,0,0,0.1],[0,1,0,0.2],[0,0,1,0.5],[0,0,0,1]]")
w("fuzz_pose", "intrinsics.txt", "600 600 319.5 239.5")

w("fuzz_cao", "box.cao", "V1\n# a box\n8\n0 0 0\n0.1 0 0\n0.1 0.1 0\n0 0.1 0\n0 0 0.1\n0.1 0 0.1\n0.1 0.1 0.1\n"
  "0 0.1 0.1\n3\n0 1\n1 2\n2 3\n1\n3 0 1 2\n2\n4 4 5 6 7\n4 0 4 7 3\n1\n0 1 0.02\n1\n0.03 0 1 2\n")
w("fuzz_cao", "load.cao", 'V1\nload("box.cao")\n0\n0\n0\n0\n0\n0\n')
