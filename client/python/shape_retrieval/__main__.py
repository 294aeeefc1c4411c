"""``python3 -m shape_retrieval``: ingest, query, evaluate and stats from the shell.

    python3 -m shape_retrieval [--server HOST:PORT] [--token T | --token-file F]
        [--tls-ca ca.pem] [--timeout 60] COMMAND
    ingest PATH... [--labels labels.tsv|test.cla] [--json]
    query MESH | --id ID [-k 10] [--exact] [--json]
    evaluate [DATASET] [--labels F] [--vocab N] [--coding C] [--levels L] [--combine C]
        [--distance D] [--seed S] [--json]
    stats [--json]

``SHAPE_SERVER`` and ``SHAPE_TOKEN`` are read as ``shape-client`` reads them. A failed call
prints ``error: CODE (n): message`` and exits 1, as ``shape-client`` does.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional

from .client import Client
from .errors import ShapeRetrievalError


def _json(value: Any) -> str:
    def default(o: Any) -> Any:
        if dataclasses.is_dataclass(o):
            return dataclasses.asdict(o)
        if hasattr(o, "name") and hasattr(o, "value"):  # grpc.StatusCode
            return o.name
        raise TypeError(type(o).__name__)
    return json.dumps(value, indent=2, default=default)


def _ingest(client: Client, a: argparse.Namespace) -> int:
    results = client.ingest(a.paths, labels=a.labels, progress=None if not a.json else False,
                            raise_on_error=False)
    stored = sum(r.ok and not r.duplicate for r in results)
    duplicates = sum(r.ok and r.duplicate for r in results)
    failed = [r for r in results if not r.ok]
    if a.json:
        print(_json({"shapes": [dataclasses.asdict(r) for r in results if r.ok],
                     "failed": [{"file": r.source or r.name, "code": r.code.name,
                                 "error": r.error} for r in failed],
                     "stored": stored, "duplicates": duplicates}))
    else:
        print(f"stored {stored}, already stored {duplicates}, failed {len(failed)} of "
              f"{len(results)} files")
        for r in failed:
            print(f"  failed {r.source or r.name}: {r.code.name}: {r.error}")
    return 1 if failed else 0


def _query(client: Client, a: argparse.Namespace) -> int:
    if (a.mesh is None) == (a.id is None):
        print("error: query takes a MESH file or --id ID (one of them)", file=sys.stderr)
        return 2
    matches = client.query(a.id if a.id is not None else a.mesh, k=a.k, exact=a.exact)
    if a.json:
        print(_json({"matches": list(matches), "vocabulary_id": matches.vocabulary_id,
                     "candidates": matches.candidates, "seconds": matches.seconds}))
        return 0
    print(f"{'rank':<6}{'id':<8}{'name':<24}{'label':<16}{'distance':>12}  levels")
    for rank, m in enumerate(matches, 1):
        levels = " ".join(f"{d:.4f}" for d in m.level_distances)
        print(f"{rank:<6}{m.id:<8}{m.name:<24}{m.label:<16}{m.distance:>12.6f}  {levels}")
    print(f"{len(matches)} matches, {matches.candidates} scored exactly, "
          f"{matches.seconds * 1000:.1f} ms (vocabulary {matches.vocabulary_id})")
    return 0


def _evaluate(client: Client, a: argparse.Namespace) -> int:
    options: Dict[str, Any] = {k: v for k, v in (
        ("vocabulary_size", a.vocab), ("coding", a.coding), ("levels", a.levels),
        ("combine", a.combine), ("distance", a.distance), ("seed", a.seed)) if v is not None}
    e = client.evaluate(a.dataset, labels=a.labels, **options)
    if a.json:
        print(_json(e))
        return 0
    print(f"{'class':<20}{'NN':>8}{'FT':>8}{'ST':>8}{'E':>8}{'DCG':>8}")
    for c in e.per_class + [e.overall]:
        print(f"{c.name or 'overall':<20}{c.nn:>8.4f}{c.ft:>8.4f}{c.st:>8.4f}{c.e:>8.4f}"
              f"{c.dcg:>8.4f}")
    print(f"{e.shapes} shapes, vocabulary {e.vocabulary_id}, {e.seconds:.2f} s")
    return 0


def _stats(client: Client, a: argparse.Namespace) -> int:
    s = client.stats()
    if a.json:
        print(_json(s))
        return 0
    active = f"{s.active.id} ({s.active.options})" if s.active else "none (run train)"
    print(f"{s.shapes} shapes ({s.labelled} labelled), {s.vocabularies} vocabularies, "
          f"{s.database_bytes} bytes on disk\nactive vocabulary: {active}\n"
          f"index: {s.index} over {s.indexed} shapes\ndefaults: {s.defaults}\n"
          f"server {s.version}, schema {s.schema_version}")
    return 0


def parser() -> argparse.ArgumentParser:
    """The command line's parser."""
    p = argparse.ArgumentParser(prog="python3 -m shape_retrieval",
                                description="Client of the shape retrieval service.")
    p.add_argument("--server", default=os.environ.get("SHAPE_SERVER", "127.0.0.1:50051"),
                   help="HOST:PORT (default: $SHAPE_SERVER or 127.0.0.1:50051)")
    p.add_argument("--token", default=os.environ.get("SHAPE_TOKEN"),
                   help="the server's token (default: $SHAPE_TOKEN)")
    p.add_argument("--token-file", type=Path, help="read the token from this file")
    p.add_argument("--tls-ca", type=Path, help="PEM roots: connect with TLS")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per call")
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("ingest", help="store meshes (files or folders)")
    c.add_argument("paths", nargs="+", metavar="PATH")
    c.add_argument("--labels", help="labels.tsv or .cla (default: a folder's own)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(run=_ingest)

    c = sub.add_parser("query", help="rank stored shapes against a mesh or a stored id")
    c.add_argument("mesh", nargs="?", metavar="MESH")
    c.add_argument("--id", type=int, help="query with a stored shape instead")
    c.add_argument("-k", "--top", dest="k", type=int, default=10, help="number of matches")
    c.add_argument("--exact", action="store_true", help="rank every stored shape")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(run=_query)

    c = sub.add_parser("evaluate", help="SHREC measures of the stored labelled shapes")
    c.add_argument("dataset", nargs="?", metavar="DATASET",
                   help="ingest this data set and train first")
    c.add_argument("--labels", help="labels.tsv or .cla (default: the data set's own)")
    c.add_argument("--vocab", type=int, help="words per channel")
    c.add_argument("--coding", help="hard, soft, uncertainty")
    c.add_argument("--levels", type=int, help="ISPM levels 0..7")
    c.add_argument("--combine", help="single, sum, spm")
    c.add_argument("--distance", help="l1, l2, chi2")
    c.add_argument("--seed", type=int, help="k-means seed")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(run=_evaluate)

    c = sub.add_parser("stats", help="what the server stores")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(run=_stats)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    """Run one command; the exit status (0 ok, 1 a failed call, 2 bad usage)."""
    a = parser().parse_args(argv)
    token = a.token_file.read_text().strip() if a.token_file else a.token
    try:
        with Client(a.server, token=token, tls_ca=a.tls_ca, timeout=a.timeout) as client:
            return a.run(client, a)
    except ShapeRetrievalError as e:
        print(f"error: {e.code.name} ({e.code.value[0]}): {e.message}", file=sys.stderr)
        return 1
    except (OSError, ValueError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
