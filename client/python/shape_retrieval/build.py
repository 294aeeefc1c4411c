"""Generate the gRPC stubs of the package from ``proto/shape_retrieval.proto``.

The stubs are never committed: CMake runs this file into the build tree, and a user
without CMake runs it once from a checkout::

    python3 client/python/shape_retrieval/build.py      # or: python3 -m shape_retrieval.build

It needs only the standard library, ``protoc`` and ``grpc_python_plugin`` (Debian:
protobuf-compiler and protobuf-compiler-grpc). The output is the subpackage
``shape_retrieval/_generated`` (``shape_retrieval_pb2.py``, its ``.pyi`` and
``shape_retrieval_pb2_grpc.py``), with the service module importing the message module
relatively so that the stubs live inside the package.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import List, Optional

PROTO_NAME = "shape_retrieval.proto"
PACKAGE_DIR = Path(__file__).resolve().parent
# client/python/shape_retrieval -> the repository's proto/ folder.
DEFAULT_PROTO_DIR = PACKAGE_DIR.parent.parent.parent / "proto"
DEFAULT_OUT = PACKAGE_DIR / "_generated"


def _find_tool(given: Optional[str], name: str) -> str:
    path = given or shutil.which(name)
    if not path:
        raise SystemExit(
            f"build: '{name}' not found on PATH (Debian: apt-get install "
            "protobuf-compiler protobuf-compiler-grpc)"
        )
    return path


def generate(
    out_dir: Path = DEFAULT_OUT,
    proto_dir: Path = DEFAULT_PROTO_DIR,
    protoc: Optional[str] = None,
    plugin: Optional[str] = None,
) -> List[Path]:
    """Write the stubs of ``proto_dir/shape_retrieval.proto`` into ``out_dir``.

    Files are generated in a temporary folder and moved into place, so an interrupted run
    never leaves half a package. Returns the files written.
    """
    proto = Path(proto_dir) / PROTO_NAME
    if not proto.is_file():
        raise SystemExit(f"build: {proto} does not exist (pass --proto-dir)")
    protoc = _find_tool(protoc, "protoc")
    plugin = _find_tool(plugin, "grpc_python_plugin")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        subprocess.run(
            [
                protoc,
                f"--plugin=protoc-gen-grpc_python={plugin}",
                f"-I{proto.parent}",
                f"--python_out={tmp}",
                f"--pyi_out={tmp}",
                f"--grpc_python_out={tmp}",
                str(proto),
            ],
            check=True,
        )
        stem = proto.stem
        grpc_module = Path(tmp) / f"{stem}_pb2_grpc.py"
        text = grpc_module.read_text(encoding="utf-8")
        # "import shape_retrieval_pb2 as ..." -> a relative import inside the package.
        text, count = re.subn(
            rf"^import {stem}_pb2 as ", f"from . import {stem}_pb2 as ", text, flags=re.M
        )
        if count != 1:
            raise SystemExit(f"build: unexpected import lines in {grpc_module.name}")
        grpc_module.write_text(text, encoding="utf-8")
        (Path(tmp) / "__init__.py").write_text(
            f'"""Generated from {PROTO_NAME} by shape_retrieval.build; do not edit."""\n',
            encoding="utf-8",
        )
        written = []
        for name in ("__init__.py", f"{stem}_pb2.py", f"{stem}_pb2.pyi", f"{stem}_pb2_grpc.py"):
            target = out_dir / name
            os.replace(Path(tmp) / name, target)
            written.append(target)
    return written


def main(argv: Optional[List[str]] = None) -> int:
    """Command line: ``build.py [--out DIR] [--proto-dir DIR] [--protoc P] [--plugin P]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="the _generated folder to write (default: inside this package)")
    parser.add_argument("--proto-dir", type=Path, default=DEFAULT_PROTO_DIR,
                        help="folder holding shape_retrieval.proto (default: the repository's)")
    parser.add_argument("--protoc", help="protoc to run (default: from PATH)")
    parser.add_argument("--plugin", help="grpc_python_plugin to use (default: from PATH)")
    args = parser.parse_args(argv)
    for path in generate(args.out, args.proto_dir, args.protoc, args.plugin):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
