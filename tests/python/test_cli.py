"""``python3 -m shape_retrieval``: ingest, query, evaluate and stats against the shared
server, and its error line and exit status."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import List

from conftest import TOKEN, Collection


def run(collection: Collection, args: List[str], token: bool = True):
    """Run the command line; the completed process (text output)."""
    env = dict(os.environ)
    env.pop("SHAPE_TOKEN", None)
    if token:
        env["SHAPE_TOKEN"] = TOKEN
    return subprocess.run(
        [sys.executable, "-m", "shape_retrieval", "--server", collection.server.address, *args],
        capture_output=True, text=True, env=env, timeout=120)


def test_cli_ingest(collection: Collection) -> None:
    p = run(collection, ["ingest", str(collection.folder), "--json"])
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["stored"] == 0 and out["duplicates"] == len(collection.ids) and not out["failed"]
    assert {s["name"]: s["id"] for s in out["shapes"]} == collection.ids
    p = run(collection, ["ingest", str(collection.folder / "torus0.off")])
    assert p.returncode == 0 and "already stored 1" in p.stdout


def test_cli_ingest_failure_exits_1(collection: Collection, tmp_path) -> None:
    (tmp_path / "bad.off").write_bytes(b"OFF\n1 0 0\n")
    p = run(collection, ["ingest", str(tmp_path / "bad.off")])
    assert p.returncode == 1 and "failed 1 of 1" in p.stdout and "INVALID_ARGUMENT" in p.stdout


def test_cli_query(collection: Collection) -> None:
    path = collection.folder / "long3.off"
    p = run(collection, ["query", str(path), "-k", "4", "--json"])
    assert p.returncode == 0, p.stderr
    matches = json.loads(p.stdout)["matches"]
    assert len(matches) == 4 and matches[0]["id"] == collection.ids["long3.off"]
    assert matches[0]["level_distances"]
    p = run(collection, ["query", "--id", str(collection.ids["long3.off"])], token=False)
    assert p.returncode == 0 and "10 matches" in p.stdout


def test_cli_evaluate_and_stats(collection: Collection) -> None:
    p = run(collection, ["evaluate", "--json"])
    assert p.returncode == 0, p.stderr
    assert 0 <= json.loads(p.stdout)["overall"]["dcg"] <= 1
    p = run(collection, ["evaluate"])
    assert p.returncode == 0 and "overall" in p.stdout
    p = run(collection, ["stats", "--json"], token=False)
    assert p.returncode == 0 and json.loads(p.stdout)["active"]["id"] > 0


def test_cli_errors(collection: Collection) -> None:
    p = run(collection, ["query", "--id", "999999999"])
    assert p.returncode == 1 and p.stderr.startswith("error: NOT_FOUND (5): ")
    p = run(collection, ["ingest", str(collection.folder / "flat0.off")], token=False)
    assert p.returncode == 1 and p.stderr.startswith("error: UNAUTHENTICATED (16): ")
    p = run(collection, ["query"])
    assert p.returncode == 2
