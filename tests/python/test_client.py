"""The Python client against a real shape-server: every method, every input form, label
files, the error codes of the contract, and that a stored shape finds itself first."""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
import types
from pathlib import Path
from typing import Any, List

import grpc
import numpy as np
import pytest

import meshgen
from conftest import TOKEN, Collection
from shape_retrieval import (Client, FailedPreconditionError, IngestError,
                             InvalidArgumentError, Match, NotFoundError, ShapeInfo,
                             ShapeRetrievalError, UnauthenticatedError, ply_bytes, read_labels)

BROKEN_OFF = b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"  # a face index out of range


class DuckMesh:
    """The part of a trimesh.Trimesh the client uses: .vertices and .faces."""

    def __init__(self, mesh: meshgen.Mesh, file_name: str = "") -> None:
        self.vertices, self.faces = mesh
        self.metadata = {"file_name": file_name} if file_name else {}


# -- ingest: every input form -------------------------------------------------------------


def test_ingest_folder_uses_its_labels_tsv(client: Client, collection: Collection) -> None:
    results = client.ingest(collection.folder)  # already stored by the fixture
    assert [r.name for r in results] == sorted(meshgen.COLLECTION)
    for r in results:
        assert r.ok and r.duplicate and r.id == collection.ids[r.name]
        assert r.label == meshgen.COLLECTION[r.name][0]
        assert client.get(r.id).label == r.label
        assert r.source == str(collection.folder / r.name)


def test_ingest_path_str_and_pathlike(client: Client, tmp_path: Path) -> None:
    path = meshgen.write_off(tmp_path / "single.off", meshgen.torus(1, 0.25, 20, 10))
    [first] = client.ingest(path)
    assert first.ok and not first.duplicate and first.id > 0
    assert (first.vertices, first.faces) == (200, 400)
    assert first.repairs.components == 1
    [again] = client.ingest(str(path))
    assert again.duplicate and again.id == first.id
    info = client.get(first.id)
    assert info.name == "single.off" and info.format == "off"


def test_ingest_bytes_arrays_and_mesh_objects(client: Client) -> None:
    sphere = meshgen.ellipsoid(1, 0.7, 0.6)
    results = client.ingest([
        meshgen.off_bytes(meshgen.ellipsoid(1, 0.6, 0.6)),  # bytes
        bytearray(meshgen.off_bytes(meshgen.ellipsoid(1, 0.65, 0.6))),
        sphere,  # a (vertices, faces) tuple of numpy arrays
        (sphere[0].tolist(), sphere[1].tolist()),  # the same as nested lists: a duplicate
        DuckMesh(meshgen.ellipsoid(1, 0.75, 0.6), "duck.obj"),  # trimesh-like
    ])
    assert all(r.ok for r in results)
    assert [r.name for r in results] == ["shape-0", "shape-1", "shape-2.ply", "shape-3.ply",
                                         "duck.obj"]
    assert results[3].duplicate and results[3].id == results[2].id
    assert not any(r.duplicate for r in results[:3])
    assert client.get(results[2].id).format == "ply"
    assert client.get(results[2].id).vertices == len(sphere[0])
    assert client.get(results[0].id).format == "off"  # detected from the content


def test_ingest_mapping_names_labels_and_metadata(client: Client) -> None:
    mesh = meshgen.torus(1, 0.2, 18, 9)
    [r] = client.ingest({"named.ply": mesh}, labels={"named": "ring"},
                        metadata={"origin": "pytest"})
    info = client.get(r.id)
    assert (info.name, info.label, info.metadata) == ("named.ply", "ring", {"origin": "pytest"})


def test_ply_bytes_is_exact() -> None:
    v, f = meshgen.icosphere(1)
    data = ply_bytes(v, f)
    header, body = data.split(b"end_header\n", 1)
    assert b"element vertex 42" in header and b"element face 80" in header
    assert np.array_equal(np.frombuffer(body[:42 * 24], dtype="<f8").reshape(-1, 3), v)
    with pytest.raises(ValueError):
        ply_bytes(v[:, :2], f)
    with pytest.raises(ValueError):
        ply_bytes(v, f.astype(float))


def test_ingest_rejects_non_meshes_locally(client: Client, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        client.ingest(tmp_path / "missing.off")
    with pytest.raises(TypeError):
        client.ingest([3.5])
    with pytest.raises(ValueError):
        client.ingest(tmp_path)  # an empty folder


def test_progress_bar_when_tqdm_is_installed(client: Client,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    bars: List[Any] = []

    class FakeTqdm:
        def __init__(self, total: int, **kwargs: Any) -> None:
            self.total, self.n, self.closed = total, 0, False
            bars.append(self)

        def update(self, n: int) -> None:
            self.n += n

        def close(self) -> None:
            self.closed = True

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=FakeTqdm))
    client.ingest([meshgen.ellipsoid(1, 0.5, 0.3), meshgen.ellipsoid(1, 0.5, 0.35)])
    assert len(bars) == 1 and (bars[0].total, bars[0].n, bars[0].closed) == (2, 2, True)
    client.ingest([meshgen.ellipsoid(1, 0.5, 0.3), meshgen.ellipsoid(1, 0.5, 0.35)],
                  progress=False)
    assert len(bars) == 1


# -- label files --------------------------------------------------------------------------


def test_labels_tsv_and_cla_files(client: Client, tmp_path: Path) -> None:
    meshes = {"T3.off": meshgen.torus(1, 0.28, 21, 11), "T7.off": meshgen.torus(1, 0.31, 21, 11)}
    for name, mesh in meshes.items():
        meshgen.write_off(tmp_path / name, mesh)
    (tmp_path / "x.cla").write_text("PSB 1\n2 2\n\nthin 0 1\n3\n\nthick 0 1\n7\n")
    results = client.ingest([tmp_path / "T3.off", tmp_path / "T7.off"], labels=tmp_path / "x.cla")
    assert [client.get(r.id).label for r in results] == ["thin", "thick"]
    assert read_labels(tmp_path / "x.cla") == {"3": "thin", "T3": "thin",
                                               "7": "thick", "T7": "thick"}
    # A folder's own .cla labels its meshes when no labels are given.
    assert [r.label for r in client.ingest(tmp_path)] == ["thin", "thick"]
    tsv = tmp_path / "labels.tsv"
    tsv.write_text("# comment\n\nT3.off\tA\r\nT7.off\tB\n")
    assert read_labels(tsv) == {"T3.off": "A", "T7.off": "B"}


def test_broken_label_files(tmp_path: Path) -> None:
    (tmp_path / "bad.tsv").write_text("T0.off thin\n")
    with pytest.raises(ValueError, match="line 1"):
        read_labels(tmp_path / "bad.tsv")
    (tmp_path / "bad.cla").write_text("PSB 1\n1 3\nthin 0 2\n1\n2\n")
    with pytest.raises(ValueError, match="announces 3 models but lists 2"):
        read_labels(tmp_path / "bad.cla")
    with pytest.raises(FileNotFoundError):
        read_labels(tmp_path / "none.tsv")


# -- query --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["flat1.off", "long2.off", "torus0.off", "torus3.off"])
def test_stored_shape_is_its_own_best_match(client: Client, collection: Collection,
                                            name: str) -> None:
    label, mesh = meshgen.COLLECTION[name]
    expected = collection.ids[name]
    path = collection.folder / name
    for form in (path, str(path), path.read_bytes(), mesh, DuckMesh(mesh)):
        matches = client.query(form, k=5)
        assert len(matches) == 5
        assert matches[0].id == expected, (type(form), matches)
        assert matches[0].name == name and matches[0].label == label
        assert matches[0].distance == pytest.approx(0, abs=1e-9)
        assert [m.distance for m in matches] == sorted(m.distance for m in matches)


def test_a_much_finer_mesh_is_compared_at_the_collections_size(client: Client) -> None:
    # The collection's meshes have 320-672 faces (other tests add and delete some); this
    # torus has 9,216.
    stats = client.stats()
    assert stats.median_faces == 320 and stats.median_vertices == 162
    assert 528 <= stats.faces_90th <= 672
    fine = meshgen.torus(nu=96, nv=48)
    met = client.query(fine, k=3)
    assert met.query_simplified_from == 9216
    assert 280 <= met.query_faces <= 320  # the median
    assert met[0].label == "torus"
    sent = client.query(fine, k=3, as_sent=True)
    assert sent.query_simplified_from == 0 and sent.query_faces == 9216


def test_query_by_id(client: Client, collection: Collection) -> None:
    stats = client.stats()
    matches = client.query(collection.ids["torus1.off"], k=3)
    assert isinstance(matches, list) and all(isinstance(m, Match) for m in matches)
    assert len(matches) == 3 and collection.ids["torus1.off"] not in [m.id for m in matches]
    assert matches.vocabulary_id == stats.active.id and matches.candidates >= 3
    # Per-level distances: one per ISPM level (B_0 .. B_L).
    assert all(len(m.level_distances) >= 1 for m in matches)
    assert any(m.spectrum_distance > 0 for m in matches)  # the default spectrum channel
    assert stats.active.spectrum > 0 and stats.active.spectrum_weight > 0
    # The geodesic channel, calibrated apart from the spectrum channel.
    assert stats.active.geodesic == 80 and stats.active.geodesic_weight > 0
    assert stats.active.geodesic_weight != stats.active.spectrum_weight
    exact = client.query(np.int64(collection.ids["torus1.off"]), k=3, exact=True)
    assert [m.id for m in exact] == [m.id for m in matches]


# -- records ------------------------------------------------------------------------------


def test_get(client: Client, collection: Collection) -> None:
    info = client.get(collection.ids["long0.off"], include_mesh=True)
    assert isinstance(info, ShapeInfo)
    assert info.mesh == (collection.folder / "long0.off").read_bytes()
    assert info.mesh_bytes == len(info.mesh) and info.label == "long"
    assert info.vertices == 162 and info.faces == 320 and info.has_histogram
    assert len(info.content_hash) == 16 and info.eigenpairs > 0
    assert client.get(collection.ids["long0.off"]).mesh is None


def test_list_pages(client: Client, collection: Collection) -> None:
    pages = list(client.list(page_size=5))
    ids = [s.id for p in pages for s in p]
    assert len(pages) >= 3 and all(len(p) <= 5 for p in pages)
    assert ids == sorted(ids) and set(collection.ids.values()) <= set(ids)
    assert pages[-1].next_after_id == 0 and pages[0].total == len(ids)
    tori = [s for p in client.list(label="torus") for s in p]
    assert {s.name for s in tori} == {n for n in collection.ids if n.startswith("torus")}
    assert [s.id for s in client.shapes()] == ids
    assert [s.id for p in client.list(after_id=ids[-2]) for s in p] == ids[-1:]


def test_delete(client: Client) -> None:
    [r] = client.ingest(meshgen.torus(1, 0.22, 19, 10))
    assert client.delete(r.id) == r.id
    with pytest.raises(NotFoundError) as e:
        client.get(r.id)
    assert e.value.code == grpc.StatusCode.NOT_FOUND
    with pytest.raises(NotFoundError):
        client.delete(r.id)


def test_train_stats_and_activate(server_factory: Any) -> None:
    server = server_factory()
    with Client(server.address) as client:
        client.ingest({n: m for n, (_, m) in list(meshgen.COLLECTION.items())[::2]})
        before = client.stats()
        assert before.active is None and before.shapes == 6 and before.vocabularies == 0
        first = client.train(vocabulary_size=6, levels=0, seed=3)
        assert first.active and first.size == 6 and first.histograms == 6
        assert set(first.seconds) >= {"vocabulary", "histograms"}
        second = client.train(vocabulary_size=4)
        stats = client.stats()
        assert stats.vocabularies == 2 and stats.active.id == second.id != first.id
        assert stats.shapes == 6 and stats.indexed == 6 and stats.features
        # levels=0: no partitions, so one level distance.
        again = client.activate(first.id)
        assert again.id == first.id and client.stats().active.id == first.id
        m = client.query(next(iter(client.shapes())).id, k=2)
        assert all(len(x.level_distances) == 1 for x in m)


def test_evaluate(client: Client, collection: Collection) -> None:
    e = client.evaluate()
    assert e.vocabulary_id == client.stats().active.id
    assert e.shapes == client.stats().labelled
    assert {"flat", "long", "torus"} <= {c.name for c in e.per_class}
    for c in e.per_class + [e.overall]:
        for value in (c.nn, c.ft, c.st, c.e, c.dcg):
            assert 0 <= value <= 1
    assert len(e.recall) == len(e.precision) > 0


def test_evaluate_a_data_set(server_factory: Any, collection: Collection) -> None:
    server = server_factory()
    with Client(server.address) as client:
        e = client.evaluate(collection.folder, vocabulary_size=8, seed=1)
        assert e.shapes == len(meshgen.COLLECTION)
        assert client.stats().shapes == len(meshgen.COLLECTION)
        assert sorted(c.name for c in e.per_class) == ["flat", "long", "torus"]
        assert e.overall.nn >= 0.5


# -- error codes --------------------------------------------------------------------------


def test_not_found(client: Client) -> None:
    for call in (lambda: client.get(10 ** 9), lambda: client.query(10 ** 9),
                 lambda: client.delete(10 ** 9)):
        with pytest.raises(NotFoundError) as e:
            call()
        assert e.value.code == grpc.StatusCode.NOT_FOUND and e.value.message


def test_failed_precondition_before_training(server_factory: Any) -> None:
    server = server_factory()
    with Client(server.address) as client:
        with pytest.raises(FailedPreconditionError) as e:
            client.train()  # an empty collection
        assert e.value.code == grpc.StatusCode.FAILED_PRECONDITION
        [r] = client.ingest(meshgen.torus())
        for call in (lambda: client.query(r.id), lambda: client.query(meshgen.torus()),
                     client.evaluate):
            with pytest.raises(FailedPreconditionError) as e:
                call()
            assert e.value.code == grpc.StatusCode.FAILED_PRECONDITION


def test_unauthenticated_without_the_token(collection: Collection) -> None:
    for token in (None, "wrong-token"):
        with Client(collection.server.address, token=token) as client:
            with pytest.raises(UnauthenticatedError) as e:
                client.ingest(meshgen.torus(1, 0.26, 17, 9))
            assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
            with pytest.raises(UnauthenticatedError):
                client.train()
            with pytest.raises(UnauthenticatedError):
                client.query(collection.folder / "torus0.off")
            with pytest.raises(UnauthenticatedError):
                client.delete(collection.ids["torus0.off"])
            # --auth writes (the default): the cheap calls need no token.
            assert client.stats().shapes >= len(meshgen.COLLECTION)
            assert len(client.query(collection.ids["torus0.off"], k=2)) == 2


def test_auth_all_guards_every_call(server_factory: Any) -> None:
    server = server_factory(token=TOKEN, extra=["--auth", "all"])
    with Client(server.address) as client:
        for call in (client.stats, lambda: client.get(1), lambda: next(client.list())):
            with pytest.raises(UnauthenticatedError):
                call()
    with Client(server.address, token=TOKEN) as client:
        assert client.stats().shapes == 0 and list(client.shapes()) == []


def test_invalid_argument_for_a_broken_mesh(client: Client) -> None:
    with pytest.raises(IngestError) as e:
        client.ingest(BROKEN_OFF)
    assert e.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "range" in e.value.message
    [r] = e.value.results
    assert not r.ok and r.code == grpc.StatusCode.INVALID_ARGUMENT and r.error
    with pytest.raises(InvalidArgumentError) as q:
        client.query(BROKEN_OFF)
    assert q.value.code == grpc.StatusCode.INVALID_ARGUMENT


def test_one_broken_mesh_does_not_stop_a_batch(client: Client) -> None:
    good = meshgen.off_bytes(meshgen.ellipsoid(1, 0.55, 0.5))
    results = client.ingest({"good.off": good, "bad.off": BROKEN_OFF, "zero.off": b""},
                            raise_on_error=False)
    assert [r.ok for r in results] == [True, False, False]
    assert all(r.code == grpc.StatusCode.INVALID_ARGUMENT for r in results[1:])
    assert client.get(results[0].id).name == "good.off"


def test_invalid_argument_for_fields_out_of_bounds(client: Client,
                                                   collection: Collection) -> None:
    with pytest.raises(InvalidArgumentError, match="top_k"):
        client.query(collection.ids["torus0.off"], k=10001)
    with pytest.raises(InvalidArgumentError):
        next(client.list(page_size=1001))
    with pytest.raises(InvalidArgumentError):
        client.get(-1)
    with pytest.raises(InvalidArgumentError):
        client.train(vocabulary_size=1)
    with pytest.raises(InvalidArgumentError):
        client.train(coding="nonsense")


def test_unavailable_and_deadline(tmp_path: Path) -> None:
    with Client("127.0.0.1:1", timeout=2) as client:
        with pytest.raises(ShapeRetrievalError) as e:
            client.stats()
        assert e.value.code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)


def test_busy_server_is_retried(server_factory: Any) -> None:
    server = server_factory(extra=["--heavy-calls", "1", "--heavy-queue", "0"])
    release = threading.Event()
    with Client(server.address) as client:
        pb = client._pb

        def held() -> Any:  # a batch that holds the only heavy slot until released
            yield pb.IngestChunk(header=pb.ShapeHeader(name="held.off"),
                                 data=meshgen.off_bytes(meshgen.torus(1, 0.3, 15, 8)))
            release.wait(30)

        replies = client._stub.IngestBatch(held(), timeout=60)
        deadline = time.monotonic() + 10
        while client.stats().heavy_running < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        outcome: List[Any] = []
        worker = threading.Thread(
            target=lambda: outcome.append(client.ingest(meshgen.ellipsoid(1, 0.5, 0.45))))
        worker.start()
        while client.stats().heavy_refused < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert client.stats().heavy_refused >= 1  # refused as busy at least once
        release.set()
        assert [r.code for r in replies] == [0]
        worker.join(30)
        [[r]] = outcome
        assert r.ok and client.get(r.id).vertices == 162


def test_tls(server_factory: Any, tmp_path: Path) -> None:
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (scripts/install-deps.sh installs it)")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                    "-subj", "/CN=localhost", "-addext",
                    "subjectAltName=IP:127.0.0.1,DNS:localhost", "-keyout", str(key),
                    "-out", str(cert)], check=True, capture_output=True)
    server = server_factory(token=TOKEN, extra=["--tls-cert", str(cert), "--tls-key", str(key)])
    with Client(server.address, token=TOKEN, tls_ca=cert) as client:
        [r] = client.ingest(meshgen.torus(1, 0.3, 16, 8))
        assert client.get(r.id).vertices == 128
    with Client(server.address, token=TOKEN, tls_ca=cert.read_bytes(), timeout=5) as client:
        assert client.stats().shapes == 1
    with Client(server.address, token=TOKEN, timeout=5) as plain:  # no TLS: no connection
        with pytest.raises(ShapeRetrievalError) as e:
            plain.stats()
        assert e.value.code == grpc.StatusCode.UNAVAILABLE


# -- SHREC'11 (when the shared data is there) ---------------------------------------------


def test_shrec11_labels_and_self_match(server_factory: Any, shrec11: Path) -> None:
    by_tsv = read_labels(shrec11 / "labels.tsv")
    by_cla = read_labels(shrec11 / "test.cla")  # model numbers, as "12" and "T12"
    assert len(by_tsv) == 600 and len(by_cla) == 1200
    server = server_factory(token=TOKEN)
    with Client(server.address, token=TOKEN) as client:
        tsv_files = [shrec11 / "meshes" / f"T{i}.obj" for i in range(0, 600, 100)]
        cla_files = [shrec11 / "meshes" / f"T{i}.obj" for i in range(50, 600, 100)]
        by_file = client.ingest(tsv_files, labels=shrec11 / "labels.tsv")
        by_model = client.ingest(cla_files, labels=shrec11 / "test.cla")
        assert [client.get(r.id).label for r in by_file] == [by_tsv[f.name] for f in tsv_files]
        assert [client.get(r.id).label for r in by_model] == [by_cla[f.stem] for f in cla_files]
        client.train(vocabulary_size=8)
        for f, r in zip(tsv_files + cla_files, by_file + by_model):
            assert client.query(f, k=3)[0].id == r.id
