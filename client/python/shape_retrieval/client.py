"""The client: one channel to a shape-server and a method per call of the contract."""

from __future__ import annotations

import numbers
import os
import time
from pathlib import Path
from typing import Any, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import grpc

from .errors import IngestError, code_from_int, error_for, from_rpc_error, is_busy
from .meshes import Labels, MeshInput, MeshItem, expand, label_of, resolve_labels, to_item
from .results import (Evaluation, IngestResult, Matches, Page, Repairs, ShapeInfo, Stats,
                      Vocabulary)

CHUNK_BYTES = 1 << 20  # mesh bytes per stream message, as shape-client sends them
BATCH_SHAPES = 64  # shapes per IngestBatch stream (each stream has its own deadline)
BUSY_RETRIES = 40  # a busy server (RESOURCE_EXHAUSTED "the server is busy") is retried


def _stubs() -> Tuple[Any, Any]:
    """The generated message and service modules, with a hint when they are missing."""
    try:
        from ._generated import shape_retrieval_pb2, shape_retrieval_pb2_grpc
    except ImportError as e:
        raise ImportError(
            "the gRPC stubs of shape_retrieval are not generated: build the project with "
            "CMake (they are then in build/client/python) or run "
            "'python3 client/python/shape_retrieval/build.py' once") from e
    return shape_retrieval_pb2, shape_retrieval_pb2_grpc


def _progress(total: int, enabled: Optional[bool]) -> Any:
    """A tqdm bar when tqdm is installed (``enabled`` None: only for several shapes)."""
    if enabled is False or (enabled is None and total < 2):
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="shape", desc="ingest")


class Client:
    """A connection to a shape-server.

    Args:
        address: ``host:port`` of the server.
        token: sent as ``authorization: Bearer <token>`` on every call, when given (a
            server with a token wants it on the heavy calls, or on all with ``--auth all``).
        tls_ca: a PEM file (path) or PEM bytes: connect with TLS trusting these roots.
            Without it the channel is plaintext.
        timeout: seconds per call; training and evaluation get 20 times as long, an ingest
            stream ``1 + shapes / 10`` times as long.

    Every failed call raises a :class:`~shape_retrieval.errors.ShapeRetrievalError` whose
    ``code`` is the ``grpc.StatusCode``. Use it as a context manager, or call
    :meth:`close`.
    """

    def __init__(self, address: str = "127.0.0.1:50051", token: Optional[str] = None,
                 tls_ca: Union[None, str, "os.PathLike[str]", bytes] = None,
                 timeout: float = 60.0) -> None:
        self._pb, pb_grpc = _stubs()
        self.address = address
        self.timeout = float(timeout)
        # The server enforces its own --max-message-mb; the client adds no lower limit.
        options = [("grpc.max_send_message_length", -1),
                   ("grpc.max_receive_message_length", -1)]
        if tls_ca is not None:
            roots = tls_ca if isinstance(tls_ca, bytes) else Path(tls_ca).read_bytes()
            credentials = grpc.ssl_channel_credentials(root_certificates=roots)
            self._channel = grpc.secure_channel(address, credentials, options)
        else:
            self._channel = grpc.insecure_channel(address, options)
        self._stub = pb_grpc.ShapeRetrievalStub(self._channel)
        self._metadata: Optional[Sequence[Tuple[str, str]]] = (
            (("authorization", f"Bearer {token}"),) if token else None)

    # -- plumbing --------------------------------------------------------------------------

    def close(self) -> None:
        """Close the channel (calls in flight are cancelled)."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Client({self.address!r}, timeout={self.timeout})"

    def wait_until_ready(self, timeout: float = 10.0) -> None:
        """Block until the channel is connected; UnavailableError after ``timeout`` s."""
        try:
            grpc.channel_ready_future(self._channel).result(timeout=timeout)
        except grpc.FutureTimeoutError:
            raise error_for(grpc.StatusCode.UNAVAILABLE,
                            f"no server at {self.address} after {timeout} s") from None

    def _call(self, method: Any, request: Any, factor: float = 1.0) -> Any:
        try:
            return method(request, timeout=self.timeout * factor, metadata=self._metadata)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    # -- ingest ----------------------------------------------------------------------------

    def ingest(self, items: Any, labels: Labels = None, *,
               metadata: Optional[Mapping[str, str]] = None,
               progress: Optional[bool] = None,
               raise_on_error: bool = True) -> List[IngestResult]:
        """Store meshes; returns one :class:`IngestResult` per mesh, in order.

        Args:
            items: one mesh or folder, an iterable of them, or a mapping name -> mesh. A
                mesh is a path, the bytes of a file, a ``(vertices, faces)`` tuple of
                arrays or an object with ``.vertices`` and ``.faces`` (e.g. a trimesh
                mesh); folders are searched recursively for .off/.obj/.ply/.stl files.
            labels: a mapping file name -> class, or the path of a ``labels.tsv`` or
                ``.cla`` file. Unset: each folder's own ``labels.tsv``/``.cla``, if any.
            metadata: stored with every shape as given.
            progress: show a tqdm bar (None: when tqdm is installed and there are several
                meshes).
            raise_on_error: raise :class:`IngestError` (after the batch, which stores
                every good mesh) when any mesh failed; otherwise return the failures as
                results with ``ok`` false.

        A mesh whose bytes are already stored is not stored again: its result has
        ``duplicate`` set and the existing id. A call refused as a whole (no token, ...)
        raises the code's error at once.
        """
        mesh_items, folders = expand(items)
        if not mesh_items:
            raise ValueError("no mesh files (.off .obj .ply .stl) in the given items")
        label_map = resolve_labels(labels, folders)
        bar = _progress(len(mesh_items), progress)
        results: List[IngestResult] = []
        try:
            for start in range(0, len(mesh_items), BATCH_SHAPES):
                batch = mesh_items[start:start + BATCH_SHAPES]
                results.extend(self._ingest_batch(batch, label_map, metadata or {}, bar,
                                                  first=start == 0))
        finally:
            if bar is not None:
                bar.close()
        failed = [r for r in results if not r.ok]
        if failed and raise_on_error:
            one = failed[0]
            raise IngestError(one.code, f"{one.name}: {one.error} ({len(failed)} of "
                              f"{len(results)} meshes failed)", results)
        return results

    def _chunks(self, batch: List[MeshItem], labels: Mapping[str, str],
                metadata: Mapping[str, str]) -> Iterator[Any]:
        pb = self._pb
        for item in batch:
            data = item.read()
            header = pb.ShapeHeader(name=item.name, format=item.format,
                                    label=label_of(labels, item.name), metadata=metadata)
            yield pb.IngestChunk(header=header, data=data[:CHUNK_BYTES])
            for off in range(CHUNK_BYTES, len(data), CHUNK_BYTES):
                yield pb.IngestChunk(data=data[off:off + CHUNK_BYTES])

    def _ingest_batch(self, batch: List[MeshItem], labels: Mapping[str, str],
                      metadata: Mapping[str, str], bar: Any,
                      first: bool) -> List[IngestResult]:
        """One IngestBatch stream, retried while the server is busy and nothing came back.

        A first stream refused before any reply (no token, ...) raises its error; a later
        failure marks the rest of the batch failed with the stream's code.
        """
        results: List[IngestResult] = []
        timeout = self.timeout * (1 + len(batch) / 10)
        for attempt in range(BUSY_RETRIES + 1):
            try:
                replies = self._stub.IngestBatch(self._chunks(batch, labels, metadata),
                                                 timeout=timeout, metadata=self._metadata)
                for reply in replies:
                    item = batch[len(results)]
                    results.append(self._ingest_result(reply, item, labels))
                    if bar is not None:
                        bar.update(1)
                return results
            except grpc.RpcError as e:
                error = from_rpc_error(e)
            if results or not is_busy(error) or attempt == BUSY_RETRIES:
                break
            time.sleep(min(2.0, 0.025 * 2 ** min(attempt, 7)))
        if not results and first:
            raise error
        # The stream failed part-way: the rest of the batch is not stored.
        for item in batch[len(results):]:
            results.append(IngestResult(name=item.name, label=label_of(labels, item.name),
                                        code=error.code, error=error.message,
                                        source=item.source))
        return results

    @staticmethod
    def _ingest_result(reply: Any, item: MeshItem, labels: Mapping[str, str]) -> IngestResult:
        return IngestResult(name=reply.name or item.name, id=reply.id,
                            duplicate=reply.duplicate, label=label_of(labels, item.name),
                            vertices=reply.vertices, faces=reply.faces,
                            repairs=Repairs.from_proto(reply.repairs),
                            seconds=dict(reply.seconds), code=code_from_int(reply.code),
                            error=reply.error, source=item.source)

    # -- records ---------------------------------------------------------------------------

    def query(self, mesh_or_id: Union[int, MeshInput], k: int = 10, *,
              exact: bool = False, as_sent: bool = False) -> Matches:
        """The ``k`` stored shapes nearest a mesh or a stored shape, best first.

        ``mesh_or_id`` is a stored shape's id (excluded from its own list; a cheap call) or
        a mesh in any form :meth:`ingest` accepts (not stored; a heavy call). ``exact``
        ranks every stored shape instead of the index's candidates. A mesh with over twice
        the faces of nine in ten stored shapes is simplified to their median face count
        first (``Matches.query_simplified_from`` then says from how many), unless
        ``as_sent``; a mesh whose bytes are stored is ranked by that shape's stored features.
        Before any vocabulary is trained: FailedPreconditionError.
        """
        pb = self._pb
        request = pb.QueryRequest(top_k=k, exact=exact, as_sent=as_sent)
        if isinstance(mesh_or_id, numbers.Integral) and not isinstance(mesh_or_id, bool):
            request.id = int(mesh_or_id)
        else:
            item = to_item(mesh_or_id, 0)
            request.mesh = item.read()
            request.format = item.format
        return Matches.from_proto(self._call(self._stub.Query, request))

    def get(self, id: int, include_mesh: bool = False) -> ShapeInfo:
        """A stored shape's record; with ``include_mesh`` its file's bytes in ``.mesh``."""
        reply = self._call(self._stub.Get, self._pb.GetRequest(id=id, include_mesh=include_mesh))
        return ShapeInfo.from_proto(reply, with_mesh=include_mesh)

    def list(self, label: Optional[str] = None, after_id: int = 0,
             page_size: int = 100) -> Iterator[Page]:
        """The stored shapes by increasing id, a :class:`Page` at a time.

        Only shapes with ``label`` when it is given; starts after ``after_id``. Each page
        is fetched when the iterator reaches it.
        """
        after = after_id
        while True:
            reply = self._call(self._stub.List, self._pb.ListRequest(
                after_id=after, page_size=page_size, label=label or ""))
            yield Page([ShapeInfo.from_proto(s) for s in reply.shapes], reply.next_after_id,
                       reply.total)
            after = reply.next_after_id
            if after == 0:
                return

    def shapes(self, label: Optional[str] = None) -> Iterator[ShapeInfo]:
        """Every stored shape (with ``label``, when given), page after page."""
        for page in self.list(label=label, page_size=1000):
            yield from page

    def delete(self, id: int) -> int:
        """Remove a stored shape with its spectrum, descriptor and histograms; its id."""
        return self._call(self._stub.Delete, self._pb.DeleteRequest(id=id)).id

    # -- vocabularies and evaluation -------------------------------------------------------

    def train(self, vocabulary_size: int = 0, coding: str = "", levels: Optional[int] = None,
              combine: str = "", distance: str = "", seed: int = 0, restarts: int = 0,
              max_samples: int = 0, spectrum: Optional[int] = None,
              geodesic: Optional[int] = None) -> Vocabulary:
        """Train a vocabulary on the stored shapes and make it active (0 / "" / None: the
        server's default, see ``stats().defaults``).

        Args:
            vocabulary_size: words per descriptor channel, 2..4096.
            coding: "hard", "soft" or "uncertainty".
            levels: ISPM levels 0..7 (0 = no partitions).
            combine: "single", "sum" or "spm".
            distance: "l1", "l2" or "chi2".
            seed: the k-means seed.
            restarts: k-means restarts, 1..100.
            max_samples: descriptors sampled for training.
            spectrum: spectrum channel terms 0..1000 (0 = none).
            geodesic: geodesic channel terms 0..100 (0 = none).

        An empty collection: FailedPreconditionError.
        """
        request = self._pb.TrainRequest(vocabulary_size=vocabulary_size, coding=coding,
                                        combine=combine, distance=distance, seed=seed,
                                        restarts=restarts, max_samples=max_samples)
        if levels is not None:
            request.levels = levels
        if spectrum is not None:
            request.spectrum = spectrum
        if geodesic is not None:
            request.geodesic = geodesic
        reply = self._call(self._stub.TrainVocabulary, request, factor=20)
        return Vocabulary.from_proto(reply.vocabulary, dict(reply.seconds))

    def activate(self, vocabulary_id: int) -> Vocabulary:
        """Make a stored vocabulary active again (its histograms are recomputed)."""
        reply = self._call(self._stub.TrainVocabulary,
                           self._pb.TrainRequest(activate_id=vocabulary_id), factor=20)
        return Vocabulary.from_proto(reply.vocabulary, dict(reply.seconds))

    def stats(self) -> Stats:
        """What is stored and how the server is configured."""
        return Stats.from_proto(self._call(self._stub.Stats, self._pb.StatsRequest()))

    def evaluate(self, dataset: Optional[Union[str, "os.PathLike[str]"]] = None,
                 labels: Labels = None, **train_options: Any) -> Evaluation:
        """The SHREC measures (NN, FT, ST, E, DCG) over the stored labelled shapes.

        With ``dataset`` (a folder of meshes with its ``labels.tsv``/``.cla``, or
        ``labels``), first ingests it (already stored meshes are recognised by content;
        every mesh must have a label) and trains a vocabulary with ``train_options`` (the
        arguments of :meth:`train`). Without it, trains only when options are given. The
        server evaluates every labelled shape it stores, the data set's and any others.
        """
        if dataset is not None:
            items, folders = expand(dataset)
            label_map = resolve_labels(labels, folders)
            unlabelled = [i.source or i.name for i in items if not label_of(label_map, i.name)]
            if unlabelled:
                raise ValueError(f"mesh '{unlabelled[0]}' has no label "
                                 f"({len(unlabelled)} of {len(items)} unlabelled)")
            self.ingest(dataset, labels=label_map)
        if dataset is not None or train_options:
            self.train(**train_options)
        reply = self._call(self._stub.Evaluate, self._pb.EvaluateRequest(), factor=20)
        return Evaluation.from_proto(reply)


__all__ = ["Client"]
