"""Mesh inputs and label files, as the C++ client reads them.

A mesh item is any of:

- a path (``str`` or ``os.PathLike``) to an OFF, OBJ, PLY or STL file, or to a folder,
  searched recursively for such files (sorted by path);
- the bytes of a whole mesh file (``bytes``, ``bytearray``, ``memoryview``);
- a ``(vertices, faces)`` tuple of arrays (numpy or nested lists), #V x 3 and #F x 3 (or
  wider polygons);
- any object with ``.vertices`` and ``.faces`` (a trimesh mesh, ...).

Arrays and objects travel as a binary little-endian PLY (coordinates as doubles, so they
arrive exactly). Label files are ``labels.tsv`` (``name<TAB>class``; blank lines and ``#``
comments skipped) or a Princeton ``.cla`` file, keyed as ``core/retrieval/dataset.cpp``
keys them: a shape's label is looked up by its file name, then by its stem (``T12`` for
``T12.obj``; a ``.cla`` lists models by number, which stands for both ``12`` and ``T12``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Tuple, Union

MESH_EXTENSIONS = (".off", ".obj", ".ply", ".stl")

PathLike = Union[str, "os.PathLike[str]"]
MeshInput = Any  # a path, bytes, a (vertices, faces) tuple, or an object with both
Labels = Union[None, Mapping[str, str], PathLike]


@dataclass
class MeshItem:
    """One mesh to send: its name, format ("" = let the server detect) and bytes."""

    name: str
    format: str
    read: Callable[[], bytes]  # called when the item is sent (files are read lazily)
    source: str = ""  # the file it came from, if any


def format_of(name: str) -> str:
    """The format named by a file name's extension ("off", ...), or "" when unknown."""
    ext = Path(name).suffix.lower()
    return ext[1:] if ext in MESH_EXTENSIONS else ""


def mesh_files(folder: PathLike) -> List[Path]:
    """The mesh files under a folder, recursively, sorted by path."""
    return sorted(p for p in Path(folder).rglob("*")
                  if p.is_file() and p.suffix.lower() in MESH_EXTENSIONS)


def _is_pathlike(x: Any) -> bool:
    return isinstance(x, (str, os.PathLike))


def _is_bytes(x: Any) -> bool:
    return isinstance(x, (bytes, bytearray, memoryview))


def _is_mesh_object(x: Any) -> bool:
    return hasattr(x, "vertices") and hasattr(x, "faces")


def _is_array_pair(x: Any) -> bool:
    if not (isinstance(x, tuple) and len(x) == 2):
        return False
    if any(_is_pathlike(e) or _is_bytes(e) or _is_mesh_object(e) for e in x):
        return False
    try:
        import numpy as np
    except ImportError as e:  # pragma: no cover - numpy is a dependency of array input
        raise ImportError("(vertices, faces) arrays need numpy (python3-numpy)") from e
    try:
        return all(np.asarray(e).ndim == 2 for e in x)
    except ValueError:  # ragged lists
        return False


def is_single_mesh(x: Any) -> bool:
    """Whether ``x`` is one mesh item (or a folder path) rather than a collection of them."""
    return _is_pathlike(x) or _is_bytes(x) or _is_mesh_object(x) or _is_array_pair(x)


def ply_bytes(vertices: Any, faces: Any) -> bytes:
    """A binary little-endian PLY of the vertices (#V x 3) and faces (#F x k, k >= 3).

    Raises ValueError for arrays of the wrong shape or type; the geometry itself (finite
    coordinates, indices in range, ...) is the server's to check.
    """
    import numpy as np

    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or v.dtype.kind not in "fiu":
        raise ValueError(f"vertices must be a #V x 3 array of numbers, not {v.shape} {v.dtype}")
    if f.ndim != 2 or f.shape[1] < 3 or f.shape[1] > 255 or f.dtype.kind not in "iu":
        raise ValueError(f"faces must be a #F x k integer array (3 <= k <= 255), "
                         f"not {f.shape} {f.dtype}")
    if f.size and (f.max() > np.iinfo(np.int32).max or f.min() < np.iinfo(np.int32).min):
        raise ValueError("face indices do not fit in 32 bits")
    k = f.shape[1]
    header = ("ply\nformat binary_little_endian 1.0\ncomment shape_retrieval python client\n"
              f"element vertex {v.shape[0]}\n"
              "property double x\nproperty double y\nproperty double z\n"
              f"element face {f.shape[0]}\n"
              "property list uchar int vertex_indices\nend_header\n").encode("ascii")
    rows = np.empty(f.shape[0], dtype=[("n", "u1"), ("i", "<i4", (k,))])
    rows["n"] = k
    rows["i"] = f
    return header + np.ascontiguousarray(v, dtype="<f8").tobytes() + rows.tobytes()


def _object_name(obj: Any, default: str) -> str:
    meta = getattr(obj, "metadata", None)
    if isinstance(meta, Mapping):
        for key in ("file_name", "name"):
            if isinstance(meta.get(key), str) and meta[key]:
                return meta[key]
    return default


def to_item(x: MeshInput, index: int, name: Optional[str] = None) -> MeshItem:
    """One mesh item (not a folder) as a :class:`MeshItem`; ``index`` makes default names."""
    if _is_pathlike(x):
        path = Path(x)
        if path.is_dir():
            raise ValueError(f"'{path}' is a folder, not a mesh")
        if not path.is_file():
            raise FileNotFoundError(f"'{path}' does not exist")
        return MeshItem(name or path.name, format_of(path.name), path.read_bytes, str(path))
    if _is_bytes(x):
        data = bytes(x)
        n = name or f"shape-{index}"
        return MeshItem(n, format_of(n), lambda: data)
    if _is_mesh_object(x):
        return MeshItem(name or _object_name(x, f"shape-{index}.ply"), "ply",
                        lambda: ply_bytes(x.vertices, x.faces))
    if _is_array_pair(x):
        return MeshItem(name or f"shape-{index}.ply", "ply", lambda: ply_bytes(*x))
    raise TypeError(f"not a mesh: {type(x).__name__} (expected a path, bytes, a "
                    "(vertices, faces) tuple or an object with .vertices and .faces)")


def expand(items: Any) -> Tuple[List[MeshItem], List[Path]]:
    """The mesh items of ``ingest``'s argument, and the folders it named.

    ``items`` is one item, a folder, an iterable of them, or a mapping name -> item (the
    name is then what the server stores and what labels are looked up by).
    """
    if isinstance(items, Mapping):
        pairs: Iterable[Tuple[Optional[str], Any]] = list(items.items())
    elif is_single_mesh(items):
        pairs = [(None, items)]
    else:
        pairs = [(None, x) for x in items]
    out: List[MeshItem] = []
    folders: List[Path] = []
    for name, x in pairs:
        if _is_pathlike(x) and Path(x).is_dir():
            folders.append(Path(x))
            out.extend(to_item(p, len(out)) for p in mesh_files(x))
        else:
            out.append(to_item(x, len(out), name))
    return out, folders


def read_cla(path: PathLike) -> List[Tuple[str, str]]:
    """The (model id, class) pairs of a Princeton ``.cla`` file, in file order."""
    tokens = Path(path).read_text(encoding="utf-8", errors="replace").split()

    def bad(why: str) -> ValueError:
        return ValueError(f"'{path}' is not a valid .cla file: {why}")

    if len(tokens) < 2 or tokens[0] != "PSB":
        raise bad("no 'PSB 1' header")
    try:
        classes, models = int(tokens[2]), int(tokens[3])
    except (IndexError, ValueError):
        raise bad("no class/model counts") from None
    if classes < 0 or models < 0:
        raise bad("no class/model counts")
    pos, out = 4, []
    for c in range(classes):
        try:
            name, count = tokens[pos], int(tokens[pos + 2])
        except (IndexError, ValueError):
            raise bad(f"class {c + 1} header is truncated") from None
        pos += 3
        if count < 0 or pos + count > len(tokens):
            raise bad(f"class '{name}' lists fewer models than it announces")
        out.extend((model, name) for model in tokens[pos:pos + count])
        pos += count
    if len(out) != models:
        raise bad(f"announces {models} models but lists {len(out)}")
    return out


def read_tsv(path: PathLike) -> List[Tuple[str, str]]:
    """The (file name, class) rows of a ``labels.tsv``."""
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip("\n").rstrip("\r")
            if not line or line.startswith("#"):
                continue
            name, tab, label = line.partition("\t")
            if not tab or not name or not label:
                raise ValueError(f"'{path}' line {number}: expected '<file name> TAB <class>'")
            rows.append((name, label))
    return rows


def read_labels(path: PathLike) -> Dict[str, str]:
    """A label file as a mapping name -> class (``.cla``: both ``12`` and ``T12``)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"label file '{path}' does not exist")
    if Path(path).suffix.lower() == ".cla":
        out: Dict[str, str] = {}
        for model, cls in read_cla(path):
            out["T" + model] = cls
            out[model] = cls
        return out
    return dict(read_tsv(path))


def folder_label_file(folder: PathLike) -> Optional[Path]:
    """A folder's own label file: its ``labels.tsv``, else a ``.cla`` in it, else None."""
    tsv = Path(folder) / "labels.tsv"
    if tsv.is_file():
        return tsv
    cla = sorted(Path(folder).glob("*.cla"))
    return cla[-1] if cla else None


def label_of(labels: Mapping[str, str], name: str) -> str:
    """The label of a shape by its name, then by its stem; "" when it has none."""
    base = Path(name).name
    for key in (name, base, Path(base).stem):
        if key in labels:
            return labels[key]
    return ""


def resolve_labels(labels: Labels, folders: List[Path]) -> Dict[str, str]:
    """The name -> class mapping for ``ingest``: the given mapping or file, else the named
    folders' own label files (the first folder's label wins for a name in several)."""
    if labels is None:
        out: Dict[str, str] = {}
        for folder in folders:
            found = folder_label_file(folder)
            if found is not None:
                for k, v in read_labels(found).items():
                    out.setdefault(k, v)
        return out
    if isinstance(labels, Mapping):
        return dict(labels)
    return read_labels(labels)
