#!/usr/bin/env python3
"""Lists the functions in include/ whose body is longer than a limit (default 80 lines).

    python3 scripts/check_function_length.py [--limit 80] [paths...]

A function is a line that opens a brace after a parameter list and is not a control
statement, a class, a namespace, a lambda or an initialiser; its length runs from that line
to the matching closing brace. Exit status 1 when any function is over the limit.
"""
import argparse
import pathlib
import re
import sys

CONTROL = re.compile(r"^\s*(if|for|while|switch|else|do|try|catch|namespace|struct|class|union|enum)\b")
LAMBDA = re.compile(r"\[[^\]]*\]\s*(\([^)]*\))?\s*(mutable\s*)?(->\s*[^{]*)?\{\s*$")


def strip(line):
    """The line without comments and string or character literals."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])*'", "''", line)
    return line.split("//")[0]


def functions(path):
    lines = [strip(l) for l in path.read_text().splitlines()]
    out = []
    i = 0
    while i < len(lines):
        code = lines[i].rstrip()
        head = code
        # A signature may span lines: join back to the line that opened its parameter list.
        j = i
        while j > 0 and head.count("(") < head.count(")"):
            j -= 1
            head = lines[j].rstrip() + " " + head
        is_function = (code.endswith("{") and ")" in head and not CONTROL.match(head) and not LAMBDA.search(code)
                       and not code.rstrip("{ ").endswith("=") and "= [" not in code)
        if is_function:
            depth = 0
            for k in range(i, len(lines)):
                depth += lines[k].count("{") - lines[k].count("}")
                if depth <= 0:
                    break
            name = re.findall(r"([A-Za-z_][A-Za-z_0-9:~]*)\s*\(", head)
            out.append((j + 1, k - j + 1, name[0] if name else "?"))
            i = k + 1 if k > i else i + 1
            continue
        i += 1
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--limit", type=int, default=80)
    parser.add_argument("paths", nargs="*", default=["include"])
    args = parser.parse_args()
    over = 0
    for root in args.paths:
        root = pathlib.Path(root)
        for path in sorted(root.rglob("*.hpp") if root.is_dir() else [root]):
            for line, length, name in functions(path):
                if length > args.limit:
                    print(f"{path}:{line}: {name} is {length} lines (limit {args.limit})")
                    over += 1
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
