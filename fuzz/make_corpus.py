#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpus (fuzz.md): one small file per format and layout each
reader accepts, made up here (no data set is copied). Usage: make_corpus.py OUT_DIR"""
import os
import struct
import sys
import zlib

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

w("fuzz_obj", "quads.obj", "# a unit square and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\n"
  "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ng square\nf 1/1/1 2/2/1 3/3/1 4/1/1\no tri\nf -1 -2 -3\nf 1//1 2//1 5//1\n")


def png(width, height, depth, colour, rows):
    """A PNG (no filter on each row) of the given bit depth and colour type."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)
    raw = b"".join(b"\x00" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


# fuzz_image: the first byte picks the decoder (0 depth, 1 colour, 2 grey).
JPEG_4x4 = bytes.fromhex(
    "ffd8ffe000104a46494600010100000100010000ffdb008400100b0c0e0c0a100e0d0e1211101318281a181616183123"
    "251d283a333d3c3933383740485c4e404457453738506d51575f626768673e4d71797064785c65676301111212181518"
    "2f1a1a2f6342384263636363636363636363636363636363636363636363636363636363636363636363636363636363"
    "63636363636363636363ffc00011080004000403012200021101031101ffc401a2000001050101010101010000000000"
    "0000000102030405060708090a0b100002010303020403050504040000017d0102030004110512213141061351610722"
    "7114328191a1082342b1c11552d1f02433627282090a161718191a25262728292a3435363738393a434445464748494a"
    "535455565758595a636465666768696a737475767778797a838485868788898a92939495969798999aa2a3a4a5a6a7a8"
    "a9aab2b3b4b5b6b7b8b9bac2c3c4c5c6c7c8c9cad2d3d4d5d6d7d8d9dae1e2e3e4e5e6e7e8e9eaf1f2f3f4f5f6f7f8f9"
    "fa0100030101010101010101010000000000000102030405060708090a0b110002010204040304070504040001027700"
    "0102031104052131061241510761711322328108144291a1b1c109233352f0156272d10a162434e125f11718191a2627"
    "28292a35363738393a434445464748494a535455565758595a636465666768696a737475767778797a82838485868788"
    "898a92939495969798999aa2a3a4a5a6a7a8a9aab2b3b4b5b6b7b8b9bac2c3c4c5c6c7c8c9cad2d3d4d5d6d7d8d9dae2"
    "e3e4e5e6e7e8e9eaf2f3f4f5f6f7f8f9faffda000c03010002110311003f005b6b68260c64881c6dc6d665c028ad8c29"
    "1d37103db03b54df60b4ff009e2dff007fa4ff00e2a92c7eebff00c03ff45255aae8f66bfa6ce6bb67ffd9")
w("fuzz_image", "depth16.png", b"\x00" + png(3, 2, 16, 0, [struct.pack(">HHH", 0, 1000, 65535)] * 2))
w("fuzz_image", "grey8.png", b"\x02" + png(2, 2, 8, 0, [b"\x00\xff", b"\x80\x10"]))
w("fuzz_image", "rgb.png", b"\x01" + png(2, 1, 8, 2, [b"\x01\x02\x03\x04\x05\x06"]))
w("fuzz_image", "colour.jpg", b"\x01" + JPEG_4x4)
w("fuzz_image", "grey.pgm", b"\x02P5\n3 2\n255\n" + bytes(range(6)))
w("fuzz_image", "rgb.ppm", b"\x01P6\n1 2\n255\n" + bytes(range(6)))

# fuzz_keyframes: keyframe files as --save-keyframes writes them.
w("fuzz_keyframes", "two.txt", "posekit-keyframes 1\nkeyframes 2\n"
  "keyframe 0.01 -0.02 0.5 0 0 0 1 2\n0.01 0.02 -0.03 " + "0f" * 32 + "\n-0.01 0 0.02 " + "a5" * 32 + "\n"
  "keyframe 0 0 0.6 0.2 0.1 0 0.9746794 1\n0 0 0 " + "00" * 32 + "\n")
w("fuzz_keyframes", "bad_hex.txt", "posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 1\n0 0 0 zz\n")

# fuzz_tum: depth.txt, a NUL, rgb.txt; the first line is also tried as a frame pattern.
w("fuzz_tum", "lists.txt", "# depth maps\n1305031102.160407 depth/1305031102.160407.png\n"
  "1305031102.194330 depth/1305031102.194330.png\n\0# color images\n1305031102.175304 rgb/1305031102.175304.png\n"
  "1305031102.211214 rgb/1305031102.211214.png\n")
w("fuzz_tum", "pattern.txt", "frames/frame_%04d.png\n")
