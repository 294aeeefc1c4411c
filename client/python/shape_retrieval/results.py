"""The results of the calls, as dataclasses built from the server's replies.

Field names and meanings are those of ``proto/shape_retrieval.proto``; distances are the
dimensionless ISPM distance (0 = identical histograms, smaller = more similar).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, List, Optional, Tuple

import grpc


@dataclass(frozen=True)
class Repairs:
    """What the server's reader and repair changed in a mesh."""

    duplicate_vertices: int = 0
    unreferenced_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    components: int = 0
    triangulated: int = 0

    @classmethod
    def from_proto(cls, m: Any) -> "Repairs":
        """From a ``shape.v1.Repairs`` message."""
        return cls(m.duplicate_vertices, m.unreferenced_vertices, m.degenerate_faces,
                   m.duplicate_faces, m.components, m.triangulated)


@dataclass(frozen=True)
class IngestResult:
    """The outcome of one ingested item (``ok`` false when the server refused it)."""

    name: str
    id: int = 0
    duplicate: bool = False
    label: str = ""
    vertices: int = 0
    faces: int = 0
    repairs: Repairs = field(default_factory=Repairs)
    seconds: Dict[str, float] = field(default_factory=dict)
    code: grpc.StatusCode = grpc.StatusCode.OK
    error: str = ""
    source: str = ""  # the path the item came from, when it came from a file

    @property
    def ok(self) -> bool:
        """Whether the shape is stored (newly or already)."""
        return self.code == grpc.StatusCode.OK


@dataclass(frozen=True)
class Match:
    """One ranked stored shape: the combined distance, the per-level ones (B_0 .. B_L) and
    the global channels' part (spectrum and geodesic; 0 without them)."""

    id: int
    name: str
    label: str
    distance: float
    level_distances: Tuple[float, ...]
    spectrum_distance: float = 0.0

    @classmethod
    def from_proto(cls, m: Any) -> "Match":
        """From a ``shape.v1.Match`` message."""
        return cls(m.id, m.name, m.label, m.distance, tuple(m.level_distances),
                   m.spectrum_distance)


class Matches(List[Match]):
    """A query's matches, best first (a ``list``), with the reply's other fields.

    Attributes:
        vocabulary_id: the vocabulary that ranked them.
        candidates: shapes scored exactly after the index search.
        seconds: time spent in the server.
        query_faces: a query by mesh: the faces it was compared with.
        query_simplified_from: a query by mesh simplified to the collection's size first:
            its faces before (0: compared as sent).
    """

    def __init__(self, matches: List[Match], vocabulary_id: int = 0, candidates: int = 0,
                 seconds: float = 0.0, query_faces: int = 0,
                 query_simplified_from: int = 0) -> None:
        super().__init__(matches)
        self.vocabulary_id = vocabulary_id
        self.candidates = candidates
        self.seconds = seconds
        self.query_faces = query_faces
        self.query_simplified_from = query_simplified_from

    @classmethod
    def from_proto(cls, r: Any) -> "Matches":
        """From a ``shape.v1.QueryReply`` message."""
        return cls([Match.from_proto(m) for m in r.matches], r.vocabulary_id, r.candidates,
                   r.seconds, r.query_faces, r.query_simplified_from)


@dataclass(frozen=True)
class ShapeInfo:
    """A stored shape's record (``mesh`` holds the file's bytes only when asked for)."""

    id: int
    name: str
    label: str
    metadata: Dict[str, str]
    format: str
    content_hash: str
    vertices: int
    faces: int
    repairs: Repairs
    mesh_bytes: int
    created_at: str
    eigenpairs: int
    max_residual: float
    has_histogram: bool
    mesh: Optional[bytes] = None

    @classmethod
    def from_proto(cls, s: Any, with_mesh: bool = False) -> "ShapeInfo":
        """From a ``shape.v1.ShapeInfo`` message."""
        return cls(s.id, s.name, s.label, dict(s.metadata), s.format, s.content_hash,
                   s.vertices, s.faces, Repairs.from_proto(s.repairs), s.mesh_bytes,
                   s.created_at, s.eigenpairs, s.max_residual, s.has_histogram,
                   bytes(s.mesh) if with_mesh else None)


@dataclass(frozen=True)
class Page:
    """One page of :meth:`Client.list`: iterate it for its shapes."""

    shapes: List[ShapeInfo]
    next_after_id: int  # 0 = this is the last page
    total: int  # shapes matching the filter

    def __iter__(self) -> Iterator[ShapeInfo]:
        return iter(self.shapes)

    def __len__(self) -> int:
        return len(self.shapes)


@dataclass(frozen=True)
class VocabularyChannel:
    """One descriptor channel of a fused vocabulary."""

    words: int
    dimension: int
    s: float
    weight: float


@dataclass(frozen=True)
class Vocabulary:
    """A stored vocabulary; ``seconds`` (per stage) is set on the reply of ``train``."""

    id: int
    size: int
    dimension: int
    s: float
    samples: int
    inertia: float
    options: str
    created_at: str
    active: bool
    histograms: int
    channels: Tuple[VocabularyChannel, ...] = ()
    seconds: Dict[str, float] = field(default_factory=dict)
    spectrum: int = 0  # spectrum channel terms (0: none)
    spectrum_weight: float = 1.0
    geodesic: int = 0  # geodesic channel terms (0: none)
    geodesic_weight: float = 1.0

    @classmethod
    def from_proto(cls, v: Any, seconds: Optional[Dict[str, float]] = None) -> "Vocabulary":
        """From a ``shape.v1.VocabularyInfo`` message."""
        return cls(v.id, v.size, v.dimension, v.s, v.samples, v.inertia, v.options,
                   v.created_at, v.active, v.histograms,
                   tuple(VocabularyChannel(c.words, c.dimension, c.s, c.weight)
                         for c in v.channels),
                   dict(seconds or {}), v.spectrum, v.spectrum_weight, v.geodesic,
                   v.geodesic_weight)


@dataclass(frozen=True)
class Stats:
    """What is stored and how the server is configured (``active`` None before training)."""

    shapes: int
    labelled: int
    vocabularies: int
    active: Optional[Vocabulary]
    index: str
    indexed: int
    database_bytes: int
    defaults: str
    version: str
    schema_version: int
    features: str
    heavy_running: int
    heavy_waiting: int
    heavy_refused: int
    heap_releases: int
    median_vertices: int = 0  # the indexed shapes' sizes: a query by mesh with more than
    median_faces: int = 0     # twice faces_90th faces is simplified to median_faces first
    faces_90th: int = 0

    @classmethod
    def from_proto(cls, r: Any) -> "Stats":
        """From a ``shape.v1.StatsReply`` message."""
        return cls(r.shapes, r.labelled, r.vocabularies,
                   Vocabulary.from_proto(r.active) if r.HasField("active") else None,
                   r.index, r.indexed, r.database_bytes, r.defaults, r.version,
                   r.schema_version, r.features, r.heavy_running, r.heavy_waiting,
                   r.heavy_refused, r.heap_releases, r.median_vertices, r.median_faces,
                   r.faces_90th)


@dataclass(frozen=True)
class ClassScores:
    """The SHREC measures of one class (or of all, ``overall``), each in [0, 1]."""

    name: str
    nn: float
    ft: float
    st: float
    e: float
    dcg: float

    @classmethod
    def from_proto(cls, c: Any) -> "ClassScores":
        """From a ``shape.v1.ClassScores`` message."""
        return cls(c.name, c.nn, c.ft, c.st, c.e, c.dcg)


@dataclass(frozen=True)
class Evaluation:
    """The server's evaluation of its labelled shapes under the active vocabulary."""

    overall: ClassScores
    per_class: List[ClassScores]
    recall: List[float]
    precision: List[float]
    shapes: int
    vocabulary_id: int
    seconds: float

    @classmethod
    def from_proto(cls, r: Any) -> "Evaluation":
        """From a ``shape.v1.EvaluateReply`` message."""
        return cls(ClassScores.from_proto(r.overall),
                   [ClassScores.from_proto(c) for c in r.per_class], list(r.recall),
                   list(r.precision), r.shapes, r.vocabulary_id, r.seconds)
