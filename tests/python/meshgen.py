"""Small meshes for the tests: icospheres, ellipsoids and tori as arrays or OFF bytes."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Tuple

import numpy as np

Mesh = Tuple[np.ndarray, np.ndarray]


def icosphere(subdivisions: int = 2) -> Mesh:
    """A unit icosphere: 12 vertices, 4x more faces per subdivision."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    for _ in range(subdivisions):
        midpoint: Dict[Tuple[int, int], int] = {}

        def mid(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                midpoint[key] = len(verts) - 1
            return midpoint[key]

        f = [tri for a, b, c in f
             for tri in ((a, mid(a, b), mid(c, a)), (b, mid(b, c), mid(a, b)),
                         (c, mid(c, a), mid(b, c)), (mid(a, b), mid(b, c), mid(c, a)))]
    return np.array(verts), np.array(f, dtype=np.int64)


def ellipsoid(a: float, b: float, c: float, subdivisions: int = 2) -> Mesh:
    """An icosphere scaled by (a, b, c)."""
    v, f = icosphere(subdivisions)
    return v * np.array([a, b, c]), f


def torus(major: float = 1.0, minor: float = 0.35, nu: int = 24, nv: int = 12) -> Mesh:
    """A torus of nu x nv vertices."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    w = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    v = np.stack([(major + minor * np.cos(ww)) * np.cos(uu),
                  (major + minor * np.cos(ww)) * np.sin(uu),
                  minor * np.sin(ww)], axis=-1).reshape(-1, 3)
    f = []
    for i in range(nu):
        for j in range(nv):
            a, b = i * nv + j, ((i + 1) % nu) * nv + j
            c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
            f += [(a, b, c), (a, c, d)]
    return v, np.array(f, dtype=np.int64)


def off_bytes(mesh: Mesh) -> bytes:
    """An ASCII OFF file of the mesh, coordinates with every digit (exact round trip)."""
    v, f = mesh
    lines = ["OFF", f"{len(v)} {len(f)} 0"]
    lines += [" ".join(repr(float(x)) for x in p) for p in v]
    lines += [f"{len(t)} " + " ".join(str(int(i)) for i in t) for t in f]
    return ("\n".join(lines) + "\n").encode("ascii")


def write_off(path: Path, mesh: Mesh) -> Path:
    """Write the mesh as OFF; returns the path."""
    path.write_bytes(off_bytes(mesh))
    return path


# A small labelled collection: three classes of four distinct shapes each.
COLLECTION: Dict[str, Tuple[str, Mesh]] = {}
for _i, (_a, _b, _c) in enumerate([(1, 1, 0.5), (1, 0.8, 0.45), (1, 0.9, 0.55), (1, 1, 0.4)]):
    COLLECTION[f"flat{_i}.off"] = ("flat", ellipsoid(_a, _b, _c))
for _i, (_a, _b) in enumerate([(0.45, 0.4), (0.4, 0.35), (0.5, 0.45), (0.42, 0.42)]):
    COLLECTION[f"long{_i}.off"] = ("long", ellipsoid(1, _a, _b))
for _i, (_r, _nu, _nv) in enumerate([(0.35, 24, 12), (0.3, 26, 12), (0.4, 22, 12),
                                     (0.33, 24, 14)]):
    COLLECTION[f"torus{_i}.off"] = ("torus", torus(1.0, _r, _nu, _nv))
