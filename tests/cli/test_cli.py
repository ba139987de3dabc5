#!/usr/bin/env python3
"""The command-line contract of one example tool (docs/fuzz.md, "The command lines").

- Every bounded flag its --help lists (">= 0", "> 0", "in [a - b]", "{a,b}") given a value
  outside its range: exit status 2 and one short line that starts with the flag's name.
- Every input file it reads given as missing, empty, truncated and of the wrong kind: exit
  status 1 and a message naming the file.
- --help: exit status 0, ending with the exit statuses.

Usage: test_cli.py BIN_DIR TOOL. The inputs are written into a temporary directory; no data set
is needed.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

bin_dir, tool = sys.argv[1], sys.argv[2]
exe = os.path.join(bin_dir, tool)
work = tempfile.mkdtemp(prefix=f"posekit_cli_{tool}_")
failures = []


def path(name):
    return os.path.join(work, name)


def write(name, data):
    with open(path(name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
    return path(name)


# Valid inputs: a cube (OBJ and PLY), an 8-bit PGM frame (stb reads it as grey, colour or depth),
# a TUM folder, a pose file.
CUBE_OBJ = ("".join(f"v {x} {y} {z}\n" for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (-0.05, 0.05)) +
            "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")
write("cube.obj", CUBE_OBJ)
write("cloud.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
write("frame_0000.pgm", b"P5\n64 48\n255\n" + bytes(100 + (i % 64) for i in range(64 * 48)))
# A colour frame: a red block on grey (track_color's start window holds it).
write("color_0000.ppm", b"P6\n64 48\n255\n" + b"".join(
    bytes((200, 30, 30)) if 16 <= x < 40 and 12 <= y < 32 else bytes((120, 120, 120)) for y in range(48) for x in range(64)))
write("pose.txt", "0 0 0.5 0 0 0 1\n")
os.makedirs(path("tum"))
write("tum/depth.txt", "1.0 ../frame_0000.pgm\n")
write("tum/rgb.txt", "1.0 ../frame_0000.pgm\n")

# Bad inputs, by kind of file: (description, path) for missing, empty, truncated, wrong kind.
write("empty.obj", "")
write("truncated.ply", "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 6\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n")
write("wrong.ply", CUBE_OBJ)  # OBJ text in a .ply
write("empty_0000.pgm", "")
write("truncated_0000.pgm", b"P5\n64 48\n255\n" + bytes(10))
write("wrong_0000.png", CUBE_OBJ)
write("empty.txt", "")
write("truncated.json", "[[1, 0, 0, 0], [0, 1")
write("wrong.pos", CUBE_OBJ)
write("empty.pcd", "")
write("truncated.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 8\nHEIGHT 1\nDATA binary\n0123")
write("wrong.pcd", CUBE_OBJ)
os.makedirs(path("tum_empty"))
write("tum_empty/depth.txt", "")
write("tum_empty/rgb.txt", "")
os.makedirs(path("tum_truncated"))
write("tum_truncated/depth.txt", "1.0\n")
write("tum_truncated/rgb.txt", "1.0 a.png\n")
os.makedirs(path("tum_wrong"))
write("tum_wrong/depth.txt", CUBE_OBJ)
write("tum_wrong/rgb.txt", CUBE_OBJ)

BAD = {
    "model": [("missing", path("absent.obj")), ("empty", path("empty.obj")), ("truncated", path("truncated.ply")),
              ("wrong kind", path("wrong.ply"))],
    "frames": [("missing", path("absent_%04d.png")), ("empty", path("empty_%04d.pgm")),
               ("truncated", path("truncated_%04d.pgm")), ("wrong kind", path("wrong_%04d.png"))],
    "pose": [("missing", path("absent.pos")), ("empty", path("empty.txt")), ("truncated", path("truncated.json")),
             ("wrong kind", path("wrong.pos"))],
    "cloud": [("missing", path("absent.ply")), ("empty", path("empty.pcd")), ("truncated", path("truncated.pcd")),
              ("wrong kind", path("wrong.pcd"))],
    "tum": [("missing", path("absent_dir")), ("empty", path("tum_empty")), ("truncated", path("tum_truncated")),
            ("wrong kind", path("tum_wrong"))],
}

FRAME = path("frame_%04d.pgm")
INTR = "60 60 32 24"
POSES = path("poses.txt")
# Each tool: arguments that parse and load (each input valid), its input files by flag (an int
# for a positional), and the flags a flag needs beside it.
TOOLS = {
    "icp_register": dict(base=[path("cloud.ply"), path("cloud.ply")], files={0: "cloud", 1: "cloud"}),
    "track_edges": dict(base=["--model", path("cube.obj"), "--frames", FRAME, "--intrinsics", INTR, "--init",
                              path("pose.txt"), "--poses", POSES, "--last", "0"],
                        files={"--model": "model", "--frames": "frames", "--init": "pose"}),
    "track_depth": dict(base=["--model", path("cube.obj"), "--depth", FRAME, "--intrinsics", INTR, "--init",
                              path("pose.txt"), "--poses", POSES, "--last", "0"],
                        files={"--model": "model", "--depth": "frames", "--init": "pose", "--depth-M-color": "pose",
                               "--tum": "tum"}),
    "track_rgbd": dict(base=["--model", path("cube.obj"), "--color", FRAME, "--depth", FRAME, "--intrinsics", INTR,
                             "--init", path("pose.txt"), "--poses", POSES, "--last", "0"],
                       files={"--model": "model", "--color": "frames", "--depth": "frames", "--init": "pose",
                              "--depth-M-color": "pose"},
                       needs={"--depth-M-color": ["--depth-intrinsics", INTR]}),
    "track_color": dict(base=["--frames", path("color_%04d.ppm"), "--window", "16 12 24 20", "--windows", POSES, "--last", "0"],
                        files={"--frames": "frames"}),
    "depth_demo": dict(base=["--frames", "2", "--quiet"], files={}),
    "pnp_demo": dict(base=["--frames", "1", "--quiet"], files={}),
}
spec = TOOLS[tool]


def run(args):
    p = subprocess.run([exe] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120)
    return p.returncode, (p.stderr + p.stdout).decode(errors="replace")


def expect(what, args, status, check):
    code, out = run(args)
    if code != status or not check(out):
        failures.append(f"{what}: exit {code} (expected {status}), output:\n    " + out.strip().replace("\n", "\n    "))


def with_flag(base, flag, value):
    """base with flag set to value (replacing it, or the positional at index flag)."""
    args = list(base)
    if isinstance(flag, int):
        positional = [i for i, a in enumerate(args) if not a.startswith("--") and (i == 0 or not args[i - 1].startswith("--"))]
        args[positional[flag]] = value
    elif flag in args:
        args[args.index(flag) + 1] = value
    else:
        args += [flag, value]
    if flag == "--tum":  # --tum excludes --depth
        i = args.index("--depth")
        del args[i:i + 2]
    return args + spec.get("needs", {}).get(flag, [])


# --help
code, out = run(["--help"])
if code != 0 or not re.search(r"Exit status: 0 .*, 2 for a usage error", out):
    failures.append(f"--help: exit {code}, output without the exit statuses")
help_text = out

# Every bounded flag, out of range: status 2, one short line naming the flag.
bounded = 0
for m in re.finditer(r"^\s+(--[\w-]+) (INT|UINT|FLOAT|TEXT):(>= \S+|> \S+|(?:INT|FLOAT) in \[\S+ - \S+\]|\{[^}]*\})",
                     help_text, re.M):
    flag, kind, bound = m.group(1), m.group(2), m.group(3)
    if bound.startswith(">= "):
        values = [str(float(bound[3:]) - 1)]
    elif bound.startswith("> "):
        values = [bound[2:]]
    elif bound.startswith("{"):
        values = ["none_such"]
    else:
        lo, hi = (float(x) for x in re.match(r"\S+ in \[(\S+) - (\S+)\]", bound).groups())
        step = 1 if kind in ("INT", "UINT") else max(0.5, 0.01 * (hi - lo))
        fmt = (lambda v: str(int(v))) if kind in ("INT", "UINT") else str
        values = [fmt(lo - step), fmt(hi + step)]
    for v in values:
        bounded += 1
        expect(f"{flag} {v}", with_flag(spec["base"], flag, v), 2,
               lambda out, flag=flag: out.startswith(flag + ":") and len(out.splitlines()[0]) <= 120 and
               len(out.splitlines()) <= 2)

# Every input file: missing, empty, truncated, wrong kind: status 1, the file named.
files = 0
for flag, kind in spec["files"].items():
    for case, bad in BAD[kind]:
        files += 1
        named = bad.replace("%04d", "0000")
        expect(f"{flag if isinstance(flag, str) else 'positional %d' % flag} {case} ({bad})",
               with_flag(spec["base"], flag, bad), 1, lambda out, named=named: os.path.basename(named) in out)

print(f"{tool}: {bounded} out-of-range values, {files} bad files checked")
for f in failures:
    print("FAILED", f)
shutil.rmtree(work)
sys.exit(1 if failures else 0)
