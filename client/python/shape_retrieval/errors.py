"""Exceptions: every failed call is a :class:`ShapeRetrievalError` carrying the gRPC code.

The codes are the contract's (``proto/shape_retrieval.proto``): ``INVALID_ARGUMENT`` (a
broken mesh, a field out of bounds), ``NOT_FOUND`` (an unknown id), ``FAILED_PRECONDITION``
(a query or evaluation before training), ``RESOURCE_EXHAUSTED`` (limits, a busy server),
``UNAUTHENTICATED`` (no or a wrong token), ``DEADLINE_EXCEEDED``, ``UNAVAILABLE``, ...
Each common code has its own subclass, so ``except NotFoundError`` works as well as
testing ``error.code``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Dict, List, Optional, Type

import grpc

if TYPE_CHECKING:  # pragma: no cover
    from .results import IngestResult


class ShapeRetrievalError(Exception):
    """A call the server (or the transport) refused.

    Attributes:
        code: the ``grpc.StatusCode``.
        message: the server's message (what was wrong, naming the field or the mesh).
    """

    def __init__(self, code: grpc.StatusCode, message: str) -> None:
        super().__init__(f"{code.name}: {message}")
        self.code = code
        self.message = message


class InvalidArgumentError(ShapeRetrievalError):
    """A malformed request or a mesh that cannot be used."""


class NotFoundError(ShapeRetrievalError):
    """An unknown id."""


class FailedPreconditionError(ShapeRetrievalError):
    """A query or evaluation before any vocabulary, or training an empty collection."""


class ResourceExhaustedError(ShapeRetrievalError):
    """A request over the server's limits, or every heavy-call slot taken."""


class UnauthenticatedError(ShapeRetrievalError):
    """A call without the server's token (or with a wrong one)."""


class DeadlineExceededError(ShapeRetrievalError):
    """The call's deadline passed (the ``timeout`` given to the client)."""


class UnavailableError(ShapeRetrievalError):
    """The server is unreachable, shutting down, or its storage failed."""


class IngestError(ShapeRetrievalError):
    """Some shapes of an ``ingest`` call failed; the others were stored.

    ``code`` and ``message`` are those of the first failure; ``results`` holds one
    :class:`IngestResult` per item, in order, failed ones with ``ok`` false.
    """

    def __init__(self, code: grpc.StatusCode, message: str,
                 results: "List[IngestResult]") -> None:
        super().__init__(code, message)
        self.results = results


_BY_CODE: Dict[grpc.StatusCode, Type[ShapeRetrievalError]] = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgumentError,
    grpc.StatusCode.NOT_FOUND: NotFoundError,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPreconditionError,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhaustedError,
    grpc.StatusCode.UNAUTHENTICATED: UnauthenticatedError,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceededError,
    grpc.StatusCode.UNAVAILABLE: UnavailableError,
}


def error_for(code: grpc.StatusCode, message: str) -> ShapeRetrievalError:
    """The exception (of the code's subclass when it has one) for a failed status."""
    return _BY_CODE.get(code, ShapeRetrievalError)(code, message)


def code_from_int(value: int) -> grpc.StatusCode:
    """The ``grpc.StatusCode`` whose number is ``value`` (as in ``IngestReply.code``)."""
    for code in grpc.StatusCode:
        if code.value[0] == value:
            return code
    return grpc.StatusCode.UNKNOWN


def from_rpc_error(error: grpc.RpcError) -> ShapeRetrievalError:
    """The exception for a ``grpc.RpcError`` raised by a stub."""
    code: Optional[grpc.StatusCode] = error.code() if hasattr(error, "code") else None
    details = error.details() if hasattr(error, "details") else str(error)
    return error_for(code or grpc.StatusCode.UNKNOWN, details or "")


def is_busy(error: ShapeRetrievalError) -> bool:
    """Whether the server refused a heavy call because every slot and queue place was taken."""
    return (error.code == grpc.StatusCode.RESOURCE_EXHAUSTED
            and error.message.startswith("the server is busy"))
