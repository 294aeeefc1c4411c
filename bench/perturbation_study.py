#!/usr/bin/env python3
"""Retrieval of shapes sent as a real client might: SHREC'11-simplified with the first mesh of
each class (30 of 600) changed, then `shape-client evaluate FOLDER --local [flags]`
(docs/benchmarks.md, "Perturbed meshes").

Each variant is a copy of the data set in a temporary folder (deleted at the end); the
script prints the overall NN, FT, ST, E and DCG of each. The variants:
- debris: one or more icospheres (12 vertices each) 0.2 diagonals beyond the bounding box,
  2 % of its diagonal in radius (three: 2 %, 2.6 %, 3.2 %), or one ball 10 % (a second object);
- resolution: every triangle split in four, once (2,000 faces) or twice (8,000 faces), the
  same surface;
- noise: each coordinate moved by a Gaussian of 0.1 or 0.3 mean edge lengths (seed 1);
- a hole: the faces nearest to one vertex removed, 2 % or 10 % of them (seed 2).

    python3 bench/perturbation_study.py [--client build/client/shape-client] [--flags="..."]
        [--only "NAME;NAME..."]

Needs only Python 3 and a build; all ten take about 72 s on two cores.
"""
import argparse
import math
import os
import random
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


def subdivided(V, F, times):
    """Every triangle split in four at its edges' midpoints, `times` times."""
    for _ in range(times):
        V, out, mid = list(V), [], {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                mid[key] = len(V)
                V.append(tuple((x + y) / 2 for x, y in zip(V[a], V[b])))
            return mid[key]

        for a, b, c in F:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        F = out
    return V, F


def noisy(V, F, sigma):
    rng = random.Random(1)
    h = sum(math.dist(V[f[0]], V[f[1]]) for f in F) / len(F)
    return [tuple(x + rng.gauss(0, sigma * h) for x in v) for v in V], F


def holed(V, F, share):
    rng = random.Random(2)
    c = V[rng.randrange(len(V))]
    d = [math.dist([sum(V[i][k] for i in f) / 3 for k in range(3)], c) for f in F]
    drop = set(sorted(range(len(F)), key=d.__getitem__)[:int(share * len(F))])
    return V, [f for i, f in enumerate(F) if i not in drop]


VARIANTS = [
    ("as it is", None),
    ("debris: one piece 2 % across", lambda V, F: with_debris(V, F, [0.02])),
    ("debris: three pieces 2-3.2 % across", lambda V, F: with_debris(V, F, [0.02, 0.026, 0.032])),
    ("debris: one ball 10 % across", lambda V, F: with_debris(V, F, [0.1])),
    ("resolution: subdivided once", lambda V, F: subdivided(V, F, 1)),
    ("resolution: subdivided twice", lambda V, F: subdivided(V, F, 2)),
    ("noise 0.1 edge", lambda V, F: noisy(V, F, 0.1)),
    ("noise 0.3 edge", lambda V, F: noisy(V, F, 0.3)),
    ("a hole of 2 % of the faces", lambda V, F: holed(V, F, 0.02)),
    ("a hole of 10 % of the faces", lambda V, F: holed(V, F, 0.10)),
]


def read_labels(folder):
    """The (file name, class) rows of the folder's labels.tsv, in order."""
    with open(os.path.join(folder, "labels.tsv")) as f:
        return [tuple(line.rstrip("\n").split("\t")[:2]) for line in f if line.strip()]


def make_variant(folder, change):
    os.makedirs(os.path.join(folder, "meshes"))
    seen, rows = set(), []
    for name, label in read_labels(SHREC):
        src = os.path.join(SHREC, "meshes", name)
        if change and label not in seen:
            seen.add(label)
            name = os.path.splitext(name)[0] + "_changed.off"
            write_off(os.path.join(folder, "meshes", name), *change(*read_obj(src)))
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
    ap.add_argument("--only", default="", help="substrings of the variants to run, separated by ;")
    a = ap.parse_args()
    if not os.path.isdir(SHREC):
        sys.exit(f"no SHREC'11 data at {SHREC}: nothing to measure")
    if not os.access(a.client, os.X_OK):
        sys.exit(f"no shape-client at {a.client}: build the project first")
    wanted = [w for w in a.only.split(";") if w]
    print("variant | NN | FT | ST | E | DCG")
    with tempfile.TemporaryDirectory(prefix="perturbation-study-") as tmp:
        for i, (name, change) in enumerate(VARIANTS):
            if wanted and not any(w in name for w in wanted):
                continue
            folder = os.path.join(tmp, str(i))
            make_variant(folder, change)
            out = subprocess.run([a.client, "evaluate", folder, "--local"] + a.flags.split(),
                                 capture_output=True, text=True, check=True).stdout
            overall = next(line for line in out.splitlines() if line.startswith("overall"))
            print(f"{name} | " + " | ".join(overall.split()[1:]), flush=True)


if __name__ == "__main__":
    main()
