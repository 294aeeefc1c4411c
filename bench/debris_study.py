#!/usr/bin/env python3
"""Retrieval of shapes that come with debris: SHREC'11-simplified with one mesh of each class
given extra disconnected pieces (docs/design.md, "Spectrum channel").

For each variant the script writes a copy of the data set to a temporary folder (deleted at
the end) in which the first mesh of every class (30 of 600) carries one or more small
icospheres (12 vertices each) beside its bounding box, then runs `shape-client evaluate
FOLDER --local [flags]` and prints the overall NN, FT, ST, E and DCG. The variants: the data
as it is, one piece 2 % of the bounding box's diagonal across, three such pieces (2 %, 2.6 %,
3.2 %), and one ball 10 % across (a second object more than a speck).

    python3 bench/debris_study.py [--client build/client/shape-client] [--flags="..."]

Needs only Python 3 and a build; about 10 s per variant.
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHREC = os.path.join(HERE, "..", "shared", "data", "shrec11-simplified")


def read_obj(path):
    V, F = [], []
    with open(path) as f:
        for line in f:
            t = line.split()
            if t and t[0] == "v":
                V.append(tuple(map(float, t[1:4])))
            elif t and t[0] == "f":
                F.append(tuple(int(x.split("/")[0]) - 1 for x in t[1:]))
    return V, F


def icosahedron(centre, radius):
    p = (1 + 5 ** 0.5) / 2
    V = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p), (0, -1, -p),
         (0, 1, -p), (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
    F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    s = radius / math.sqrt(1 + p * p)
    return [tuple(c + s * x for c, x in zip(centre, v)) for v in V], F


def with_debris(V, F, fractions):
    """The mesh with one icosahedron per fraction, each `fraction` of the current bounding
    box's diagonal in radius, 0.2 diagonals beyond its largest x."""
    V, F = list(V), list(F)
    for frac in fractions:
        lo = [min(v[i] for v in V) for i in range(3)]
        hi = [max(v[i] for v in V) for i in range(3)]
        diag = math.dist(lo, hi)
        SV, SF = icosahedron((hi[0] + 0.2 * diag, hi[1], hi[2]), frac * diag)
        n = len(V)
        V += SV
        F += [tuple(a + n for a in f) for f in SF]
    return V, F


def write_off(path, V, F):
    with open(path, "w") as f:
        f.write(f"OFF\n{len(V)} {len(F)} 0\n")
        f.writelines("%.9g %.9g %.9g\n" % v for v in V)
        f.writelines(f"{len(c)} {' '.join(map(str, c))}\n" for c in F)


def make_variant(folder, fractions):
    os.makedirs(os.path.join(folder, "meshes"))
    seen, rows = set(), []
    with open(os.path.join(SHREC, "labels.tsv")) as f:
        labels = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    for name, label in labels:
        src = os.path.join(SHREC, "meshes", name)
        if fractions and label not in seen:
            seen.add(label)
            name = os.path.splitext(name)[0] + "_debris.off"
            write_off(os.path.join(folder, "meshes", name), *with_debris(*read_obj(src), fractions))
        else:
            shutil.copy(src, os.path.join(folder, "meshes", name))
        rows.append(f"{name}\t{label}\n")
    with open(os.path.join(folder, "labels.tsv"), "w") as f:
        f.writelines(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--client", default=os.path.join(HERE, "build", "client", "shape-client"))
    ap.add_argument("--flags", default="",
                    help="more flags for evaluate, e.g. --flags=\"--spectrum 0\"")
    a = ap.parse_args()
    if not os.path.isdir(SHREC):
        sys.exit(f"no SHREC'11 data at {SHREC}: nothing to measure")
    if not os.access(a.client, os.X_OK):
        sys.exit(f"no shape-client at {a.client}: build the project first")
    variants = [("as it is", []), ("one piece 2 % across", [0.02]),
                ("three pieces 2-3.2 % across", [0.02, 0.026, 0.032]),
                ("one ball 10 % across", [0.1])]
    print("variant | NN | FT | ST | E | DCG")
    with tempfile.TemporaryDirectory(prefix="debris-study-") as tmp:
        for i, (name, fractions) in enumerate(variants):
            folder = os.path.join(tmp, str(i))
            make_variant(folder, fractions)
            out = subprocess.run([a.client, "evaluate", folder, "--local"] + a.flags.split(),
                                 capture_output=True, text=True, check=True).stdout
            overall = next(line for line in out.splitlines() if line.startswith("overall"))
            print(f"{name} | " + " | ".join(overall.split()[1:]), flush=True)


if __name__ == "__main__":
    main()
