"""Reads a tracking tool's --poses file: "frame tx ty tz qx qy qz qw" per line."""


def load(path):
    """{frame: [tx, ty, tz, qx, qy, qz, qw]} (metres; the unit quaternion of cMo)."""
    out = {}
    for line in open(path):
        v = line.split()
        if len(v) == 8:
            out[int(v[0])] = [float(x) for x in v[1:]]
    return out
