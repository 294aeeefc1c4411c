"""Fixtures: real shape-server processes on free loopback ports, as tests/server_util.h
starts them (a temporary database, --port-file, an optional token), and a trained
collection of generated meshes.

ctest passes SHAPE_SERVER_BINARY (the build tree's shape-server) and PYTHONPATH (the build
tree's copy of the package, with its generated stubs).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, Iterator, List, Optional

import pytest

import meshgen

REPO = Path(os.environ.get("SHAPE_SOURCE_DIR", Path(__file__).resolve().parents[2]))
TOKEN = "python-client-test-token"


def _server_binary() -> str:
    path = os.environ.get("SHAPE_SERVER_BINARY") or str(REPO / "build/server/shape-server")
    if not os.access(path, os.X_OK):
        pytest.skip(f"no shape-server at {path} (set SHAPE_SERVER_BINARY)")
    return path


@dataclass
class Server:
    """A running shape-server; ``address`` is host:port, ``token`` its token or None."""

    process: subprocess.Popen
    address: str
    token: Optional[str]
    log: Path

    def stop(self) -> int:
        """SIGTERM and wait; the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode


def start_server(folder: Path, token: Optional[str] = None, extra: List[str] = ()) -> Server:
    """Start shape-server on a fresh database in ``folder`` and wait for its port."""
    folder.mkdir(parents=True, exist_ok=True)
    port_file, log = folder / "port", folder / "server.log"
    args = [_server_binary(), "--db", str(folder / "shapes.db"), "--port-file", str(port_file),
            "--listen", "127.0.0.1:0", "--grace", "5", *extra]
    if token is not None:
        (folder / "token").write_text(token)
        args += ["--token-file", str(folder / "token")]
    with open(log, "ab") as err:
        process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if port_file.exists() and port_file.read_text().strip():
            return Server(process, f"127.0.0.1:{int(port_file.read_text())}", token, log)
        if process.poll() is not None:
            raise RuntimeError(f"shape-server exited at start: {log.read_text()}")
        time.sleep(0.05)
    process.kill()
    raise RuntimeError(f"shape-server did not start: {log.read_text()}")


@pytest.fixture
def server_factory(tmp_path: Path) -> Iterator[Callable[..., Server]]:
    """Starts servers for one test (``factory(token=None, extra=[])``); stops them after."""
    servers: List[Server] = []

    def make(token: Optional[str] = None, extra: List[str] = ()) -> Server:
        servers.append(start_server(tmp_path / f"server{len(servers)}", token, list(extra)))
        return servers[-1]

    yield make
    for s in servers:
        assert s.stop() == 0, s.log.read_text()


@dataclass
class Collection:
    """The shared server with the generated collection ingested and a vocabulary trained."""

    server: Server
    folder: Path  # the collection's OFF files and labels.tsv
    ids: Dict[str, int] = field(default_factory=dict)  # file name -> id
    vocabulary_id: int = 0


@pytest.fixture(scope="session")
def collection(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Collection]:
    """One server (with a token) for the tests that need a trained collection."""
    from shape_retrieval import Client

    root = tmp_path_factory.mktemp("collection")
    folder = root / "data"
    folder.mkdir()
    for name, (label, mesh) in meshgen.COLLECTION.items():
        meshgen.write_off(folder / name, mesh)
    (folder / "labels.tsv").write_text(
        "".join(f"{name}\t{label}\n" for name, (label, _) in meshgen.COLLECTION.items()))
    server = start_server(root / "server", token=TOKEN)
    c = Collection(server, folder)
    with Client(server.address, token=TOKEN) as client:
        for r in client.ingest(folder):
            c.ids[r.name] = r.id
        c.vocabulary_id = client.train(vocabulary_size=8, seed=1).id
    yield c
    assert server.stop() == 0, server.log.read_text()


@pytest.fixture
def client(collection: Collection) -> Iterator["object"]:
    """A client with the token, on the shared collection's server."""
    from shape_retrieval import Client

    with Client(collection.server.address, token=TOKEN) as c:
        yield c


@pytest.fixture(scope="session")
def shrec11() -> Path:
    """../shared/data/shrec11-simplified beside the repository, or the test is skipped."""
    path = REPO.parent / "shared" / "data" / "shrec11-simplified"
    if not (path / "meshes").is_dir():
        pytest.skip(f"SHREC'11 data not found at {path}")
    return path
