"""Python client of the shape retrieval service (``proto/shape_retrieval.proto``).

>>> from shape_retrieval import Client
>>> with Client("127.0.0.1:50051", token="...") as client:
...     client.ingest("../shared/data/shrec11-simplified")   # its labels.tsv labels it
...     client.train()
...     for match in client.query("../shared/data/shrec11-simplified/meshes/T0.obj", k=5):
...         print(match.id, match.name, match.label, match.distance, match.level_distances)

The gRPC stubs are generated at build time (CMake, or ``shape_retrieval/build.py``).
"""

from .client import Client
from .errors import (DeadlineExceededError, FailedPreconditionError, IngestError,
                     InvalidArgumentError, NotFoundError, ResourceExhaustedError,
                     ShapeRetrievalError, UnauthenticatedError, UnavailableError)
from .meshes import ply_bytes, read_labels
from .results import (ClassScores, Evaluation, IngestResult, Match, Matches, Page, Repairs,
                      ShapeInfo, Stats, Vocabulary, VocabularyChannel)

__version__ = "0.1.0"

__all__ = [
    "Client", "ShapeRetrievalError", "InvalidArgumentError", "NotFoundError",
    "FailedPreconditionError", "ResourceExhaustedError", "UnauthenticatedError",
    "DeadlineExceededError", "UnavailableError", "IngestError", "ClassScores", "Evaluation",
    "IngestResult", "Match", "Matches", "Page", "Repairs", "ShapeInfo", "Stats",
    "Vocabulary", "VocabularyChannel", "ply_bytes", "read_labels",
]
