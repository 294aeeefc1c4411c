#!/usr/bin/env python3
"""Queries by mesh at another resolution than the collection's, through the service
(docs/benchmarks.md, "Queries at other resolutions").

Starts shape-server on a fresh database, ingests SHREC'11-simplified (600 meshes of 500
faces), trains with the defaults, then sends the first mesh of each class (30) as a query by
mesh: as stored (those are answered as stored, at distance 0), and with every triangle split
in four once (2,000 faces) or twice (8,000 faces), the same surface. Each query runs twice:
as the service compares it by default (simplified to the collection's median face count when
much finer) and with `query --as-sent`. For each it prints NN (the nearest shape of the
query's class), the share of the class's 20 shapes among the first 20 answers, the faces the
query was compared with and the mean time per query.

    python3 bench/query_resolution.py [--build build]

Needs only Python 3 and a build; about 30 s on two cores.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(HERE, "bench"))
from perturbation_study import SHREC, read_labels, read_obj, subdivided, write_off  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(HERE, "build"), help="the build folder")
    a = ap.parse_args()
    server_bin = os.path.join(a.build, "server", "shape-server")
    client_bin = os.path.join(a.build, "client", "shape-client")
    if not os.path.isdir(SHREC):
        sys.exit(f"no SHREC'11 data at {SHREC}: nothing to measure")
    if not (os.access(server_bin, os.X_OK) and os.access(client_bin, os.X_OK)):
        sys.exit(f"no shape-server and shape-client under {a.build}: build the project first")
    firsts = {}
    for name, label in read_labels(SHREC):
        firsts.setdefault(label, name)
    with tempfile.TemporaryDirectory(prefix="query-resolution-") as tmp:
        port_file = os.path.join(tmp, "port")
        server = subprocess.Popen([server_bin, "--db", os.path.join(tmp, "s.db"), "--listen",
                                   "127.0.0.1:0", "--port-file", port_file],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(200):
                if os.path.exists(port_file) and open(port_file).read().strip():
                    break
                time.sleep(0.05)
            client = [client_bin, "--server", "127.0.0.1:" + open(port_file).read().strip()]
            subprocess.run(client + ["ingest", SHREC, "--jobs", "2"], check=True,
                           stdout=subprocess.DEVNULL)
            subprocess.run(client + ["train"], check=True, stdout=subprocess.DEVNULL)
            variants = [("as stored (500 faces)", 0), ("split once (2,000 faces)", 1),
                        ("split twice (8,000 faces)", 2)]
            print("query | compared | NN | class in first 20 | faces compared | ms per query")
            for title, times in variants:
                paths = []
                for label, name in sorted(firsts.items()):
                    src = os.path.join(SHREC, "meshes", name)
                    if times == 0:
                        paths.append((label, src))
                        continue
                    path = os.path.join(tmp, f"{times}-{os.path.splitext(name)[0]}.off")
                    write_off(path, *subdivided(*read_obj(src), times))
                    paths.append((label, path))
                for mode, flags in (("by default", []), ("--as-sent", ["--as-sent"])):
                    nn = share = faces = 0.0
                    start = time.monotonic()
                    for label, path in paths:
                        out = subprocess.run(client + ["query", path, "-k", "20", "--json"] + flags,
                                             check=True, capture_output=True, text=True).stdout
                        r = json.loads(out)
                        got = [m["label"] for m in r["matches"]]
                        nn += got[0] == label
                        share += sum(g == label for g in got) / 20
                        faces += r["query_faces"]
                    n = len(paths)
                    ms = 1000 * (time.monotonic() - start) / n
                    print(f"{title} | {mode} | {nn / n:.4f} | {share / n:.4f} | "
                          f"{faces / n:.0f} | {ms:.0f}", flush=True)
        finally:
            server.terminate()
            server.wait(timeout=60)


if __name__ == "__main__":
    main()
