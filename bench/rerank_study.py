#!/usr/bin/env python3
"""Re-ranking variants measured on the product's own distance matrices (docs/design.md,
"Collection-level re-ranking and T338").

Runs `shape-client evaluate --local --local-scale 0 --diffuse 0 --matrix F` on SHREC'11-
simplified, shrec07-dev at 2,000 faces and TOSCA at 2,000 faces, and with --tosca-full at full
resolution too (the histogram part, with and
without the spectrum channel, and with SGWS fused with SIHKS), then re-implements local
scaling, the diffusion and the measures in numpy and applies each variant. The first row
recomputes the defaults and must equal `evaluate`'s own scores; the rest are variants the
product does not have. Each row prints DCG / NN per set and where T338's first man ranks.
--alpha sets the diffusion's α of every row (default 0.7, the product's; the numbers in
docs/design.md's section on this study were measured with 0.5, the default then).

Needs numpy (Debian: python3-numpy) and a build (build/client/shape-client). Once the
matrices exist, all rows take about 7 minutes on two cores.

    python3 bench/rerank_study.py [--work DIR] [--seed N] [--alpha A] [--tosca-full]
        [--rows "NAME;NAME..."]
"""
import argparse
import math
import os
import subprocess
import sys

from perturbation_study import read_labels

try:
    import numpy as np
except ImportError:
    sys.exit("rerank_study.py needs numpy: apt-get install python3-numpy (and run Debian's python3)")

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(HERE, "..", "shared", "data")
ALPHA = 0.7  # the diffusion's α, as the product's default; main() sets it from --alpha


def unpack(name):
    tool = os.path.join(SHARED, "unpack")
    if not os.access(tool, os.X_OK):
        return None
    out = subprocess.run([tool, name], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else None


def datasets(full_tosca=False):
    sets = {}
    s11 = os.path.join(SHARED, "shrec11-simplified")
    if os.path.isdir(s11):
        sets["SHREC'11"] = (s11, [])
    for key, name in (("shrec07-dev", "shrec07-dev"), ("TOSCA", "tosca-hires")):
        d = unpack(name)
        if d:
            sets[key] = (d, ["--faces", "2000"])
    if full_tosca and "TOSCA" in sets:
        sets["TOSCA full"] = (sets["TOSCA"][0], [])
    return sets


def labels_of(folder, names):
    table = dict(read_labels(folder))
    out = []
    for n in names:
        b = os.path.basename(n)
        out.append(table.get(n, table.get(b, table.get(os.path.splitext(b)[0]))))
    return np.array(out)


def matrix(client, folder, flags, path):
    if not os.path.exists(path):
        subprocess.run([client, "evaluate", folder, "--local", "--json", "--matrix", path] + flags,
                       check=True, stdout=subprocess.DEVNULL)
    names = [line.strip() for line in open(path + ".names")]
    return np.loadtxt(path), names


# --- the product's formulas (core/retrieval/local_scale, diffusion, measures) ---------------

def scores(D, lab):
    N = len(lab)
    nn = dcg = 0.0
    for q in range(N):
        c = (lab == lab[q]).sum() - 1
        order = [i for i in np.argsort(D[q], kind="stable") if i != q]
        hits = np.nonzero(lab[order] == lab[q])[0]
        nn += hits.size > 0 and hits[0] == 0
        gain = np.where(hits == 0, 1.0, 1.0 / np.log2(np.maximum(hits, 1) + 1))
        ideal = 1 + sum(1 / np.log2(i) for i in range(2, c + 1))
        dcg += gain.sum() / ideal
    return dcg / N, nn / N


def kth_nearest(H, k):
    Hn = H.copy()
    np.fill_diagonal(Hn, np.inf)
    return np.sort(Hn, axis=1)[:, k - 1]


def local_scale(H, S, k=20, low=None, high=None, beta=0.5):
    """H·(σ̄²/σₐσ_b)^β + S, β = ½ as in the product; the variants bound each σ to
    [σ̄/low, σ̄·high] or change β."""
    sc = kth_nearest(H, k)
    m = sc[sc > 0].mean()
    sc = np.where(sc > 0, sc, m)
    sc = np.clip(sc, m / low if low else 0, m * high if high else np.inf)
    D = np.maximum(H, 0) * (m * m / np.outer(sc, sc)) ** beta + S
    np.fill_diagonal(D, 0)
    return D


def ranking_scores(L, k, alpha=None, mutual=False):
    alpha = ALPHA if alpha is None else alpha
    n = len(L)
    k = min(k, n - 1)
    Lx = L.copy()
    np.fill_diagonal(Lx, np.inf)
    near = np.argsort(Lx, axis=1, kind="stable")[:, :k]
    kth = L[np.arange(n), near[:, -1]]
    sigma = np.partition(kth, n // 2)[n // 2]
    sigma = sigma if sigma > 0 else 1
    A = np.zeros((n, n), bool)
    A[np.arange(n)[:, None], near] = True
    # As the product: an edge either way (or, for the variant, both ways), weighted by the
    # larger of its two directions' weights, so W is symmetric even where L is not.
    Wd = np.where(A, np.exp(-(L / sigma) ** 2), 0.0)
    W = np.maximum(Wd, Wd.T)
    if mutual:
        W = np.where(A & A.T, W, 0.0)
    np.fill_diagonal(W, 0)
    d = W.sum(1)
    isd = np.where(d > 0, 1 / np.sqrt(np.maximum(d, 1e-300)), 0)
    e = np.zeros(n)
    e[0] = 1
    return np.linalg.solve(np.eye(n) - alpha * isd[:, None] * W * isd[None, :], e)


def diffuse(Q, D=None, k=10, pool=100, mutual=False, pool_step=None):
    """Per query: its `pool` nearest, `pool_step` (a function of the pool's distance matrix)
    if given, then manifold ranking; the rest follow in distance order."""
    D = Q if D is None else D
    N = len(Q)
    R = np.zeros((N, N))
    for q in range(N):
        others = np.array([x for x in range(N) if x != q])
        d = Q[q, others]
        p = min(pool, len(others))
        po = np.argsort(d, kind="stable")[:p]
        idx = others[po]
        L = np.zeros((p + 1, p + 1))
        L[0, 1:] = L[1:, 0] = d[po]
        L[1:, 1:] = D[np.ix_(idx, idx)]
        np.fill_diagonal(L, 0)
        if pool_step:
            L = pool_step(L)
        f = ranking_scores(L, k, mutual=mutual)
        r = f[1:] / (f[0] if f[0] > 0 else 1)
        g = np.where(r > 0, -np.log(np.where(r > 0, r, 1)), 700)
        g = np.where(g < 700, g, 1e3 + d[po]) if mutual else g  # unreached: behind, by distance
        positive = d[po] > 0  # an exact copy of the query stays first, as in the product
        out = np.full(len(others), 1e6) + d
        out[po] = np.where(positive, 1 + g - g[positive].min(), 0) if positive.any() else g
        R[q, others] = out
    return R


# --- variants -----------------------------------------------------------------------------

def k_reciprocal(D, k1=14, k2=3, lam=0.3, ranks=None, norm="max"):
    """Zhong et al. 2017: Jaccard distance over k-reciprocal sets, mixed with D."""
    N = len(D)
    if norm == "max":
        od = (D / np.maximum(D.max(axis=0, keepdims=True), 1e-12)).T
    else:
        od = D / D[~np.eye(N, dtype=bool)].mean()
    R = (D if ranks is None else ranks).copy()
    np.fill_diagonal(R, -np.inf)
    rank = np.argsort(R, axis=1, kind="stable")

    def reciprocal(i, k):
        forward = rank[i, :k + 1]
        return forward[np.any(rank[forward, :k + 1] == i, axis=1)]

    V = np.zeros((N, N))
    for i in range(N):
        Ri = reciprocal(i, k1)
        expanded = Ri
        for j in Ri:
            Rj = reciprocal(j, int(np.around(k1 / 2)))
            if len(np.intersect1d(Rj, Ri)) > 2 / 3 * len(Rj):
                expanded = np.append(expanded, Rj)
        expanded = np.unique(expanded)
        w = np.exp(-od[i, expanded])
        V[i, expanded] = w / w.sum()
    if k2 > 1:
        V = np.stack([V[rank[i, :k2]].mean(0) for i in range(N)])
    J = np.zeros((N, N))
    for i in range(N):
        common = np.minimum(V[i][None, :], V).sum(1)
        J[i] = 1 - common / (2 - common)
    F = (1 - lam) * J + lam * od
    np.fill_diagonal(F, 0)
    return F


def rows():
    ls = lambda m: local_scale(m["H"], m["S"])
    kr_then_diffuse = lambda D, **kw: diffuse(k_reciprocal(D, **kw))
    table = [("defaults (recomputed)", lambda m: diffuse(ls(m)))]
    for k1 in (8, 10, 12, 14, 16, 18):
        table.append((f"k-reciprocal k1={k1} over the collection",
                      lambda m, k1=k1: kr_then_diffuse(ls(m), k1=k1)))
    table += [
        ("k-reciprocal k1=14, lambda=0.5", lambda m: kr_then_diffuse(ls(m), lam=0.5)),
        ("k-reciprocal k1=14, k2=1", lambda m: kr_then_diffuse(ls(m), k2=1)),
        ("k-reciprocal k1=14, ranks by the histogram part",
         lambda m: kr_then_diffuse(ls(m), ranks=m["H"])),
        ("k-reciprocal k1=14, mean normalisation", lambda m: kr_then_diffuse(ls(m), norm="mean")),
    ]
    for k1 in (12, 14, 16):
        table.append((f"k-reciprocal k1={k1} within the pool of 100",
                      lambda m, k1=k1: diffuse(ls(m), pool_step=lambda L: k_reciprocal(L, k1=k1))))
    for k1 in (12, 14, 16):
        table.append((f"k-reciprocal k1={k1} within the pool of 150",
                      lambda m, k1=k1: diffuse(ls(m), pool=150,
                                               pool_step=lambda L: k_reciprocal(L, k1=k1))))
    for k1, lam in ((14, 0.3), (16, 0.3), (14, 0.5), (16, 0.5)):
        table.append((f"k-reciprocal k1={k1}, lambda={lam} within the pool, mean normalisation",
                      lambda m, k1=k1, lam=lam: diffuse(ls(m), pool_step=lambda L: k_reciprocal(
                          L, k1=k1, lam=lam, norm="mean"))))
    for k in (10, 15, 20, 30):
        table.append((f"mutual-neighbour diffusion graph, k={k}",
                      lambda m, k=k: diffuse(ls(m), k=k, mutual=True)))
    table += [
        ("SGWS+SIHKS, no local scaling", lambda m: diffuse(m["F"] + m["S"])),
        ("SGWS+SIHKS, sigma clipped to [mean/1.2, 1.2 mean]",
         lambda m: diffuse(local_scale(m["F"], m["S"], low=1.2, high=1.2))),
        ("the same with the fusion's own spectrum weight",
         lambda m: diffuse(local_scale(m["F"], m["FS"] - m["F"], low=1.2, high=1.2))),
        ("SGWS+SIHKS, mutual proximity instead of local scaling",
         lambda m: diffuse(mutual_proximity(m["F"]) + m["S"])),
        ("SGWS+SIHKS, scaled by (mean^2/sigma_a sigma_b)^0.25",
         lambda m: diffuse(local_scale(m["F"], m["S"], beta=0.25))),
        ("SGWS+SIHKS, scaled by (mean^2/sigma_a sigma_b)^0.35",
         lambda m: diffuse(local_scale(m["F"], m["S"], beta=0.35))),
        ("SGWS alone, sigma >= mean/1.5", lambda m: diffuse(local_scale(m["H"], m["S"], low=1.5))),
        ("SGWS alone, scaled by (mean^2/sigma_a sigma_b)^0.25",
         lambda m: diffuse(local_scale(m["H"], m["S"], beta=0.25))),
        ("SGWS alone, scaled by (mean^2/sigma_a sigma_b)^0.35",
         lambda m: diffuse(local_scale(m["H"], m["S"], beta=0.35))),
        ("SGWS+SIHKS, sigma >= mean/1.5", lambda m: diffuse(local_scale(m["F"], m["S"], low=1.5))),
        ("SGWS+SIHKS, sigma >= mean/1.5, then k-reciprocal k1=10",
         lambda m: kr_then_diffuse(local_scale(m["F"], m["S"], low=1.5), k1=10)),
        ("SGWS+SIHKS, sigma >= mean/1.5, then k-reciprocal k1=15 within the pool",
         lambda m: diffuse(local_scale(m["F"], m["S"], low=1.5),
                           pool_step=lambda L: k_reciprocal(L, k1=15))),
        ("SGWS+SIHKS, sigma >= mean/1.5, then k-reciprocal k1=20 within the pool",
         lambda m: diffuse(local_scale(m["F"], m["S"], low=1.5),
                           pool_step=lambda L: k_reciprocal(L, k1=20))),
        ("SGWS+SIHKS, sigma >= mean/1.5, then k-reciprocal k1=15",
         lambda m: kr_then_diffuse(local_scale(m["F"], m["S"], low=1.5), k1=15)),
    ]
    for k in (40, 60):
        table.append((f"SGWS+SIHKS, local scaling's k={k}, spectrum x2",
                      lambda m, k=k: diffuse(local_scale(m["F"], 2 * m["S"], k=k))))
    for w in (0.5, 1, 2):
        table.append((f"defaults + {w} x SGWS+SIHKS scaled with k=60 (in SGWS's units)",
                      lambda m, w=w: diffuse(ls(m) + w * fused_term(m, 60))))
    return table


def fused_term(m, k):
    """The fusion's histogram part, locally scaled with k, in the units of SGWS's (the ratio of
    their mean off-diagonal distances)."""
    off = ~np.eye(len(m["F"]), dtype=bool)
    r = m["H"][off].mean() / m["F"][off].mean()
    return r * local_scale(m["F"], np.zeros_like(m["F"]), k=k)


def mutual_proximity(H):
    """Schnitzer et al. 2012, Gaussian: 1 - P(X > d)·P(Y > d) with each row's mean and
    deviation, scaled to H's mean."""
    N = len(H)
    off = ~np.eye(N, dtype=bool)
    mu = np.array([H[i][off[i]].mean() for i in range(N)])
    sd = np.array([H[i][off[i]].std() for i in range(N)])
    erf = np.vectorize(math.erf)
    cdf = lambda z: 0.5 * (1 + erf(z / math.sqrt(2)))
    M = 1 - (1 - cdf((H - mu[:, None]) / sd[:, None])) * (1 - cdf((H - mu[None, :]) / sd[None, :]))
    np.fill_diagonal(M, 0)
    return M * H[off].mean() / M[off].mean()


def main():
    global ALPHA
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", default=os.path.join(HERE, "build", "rerank-study"),
                    help="folder for the matrices; they are kept between runs, so empty it after a rebuild")
    ap.add_argument("--seed", type=int, default=1, help="k-means seed of the vocabularies")
    ap.add_argument("--alpha", type=float, default=ALPHA,
                    help="the diffusion's alpha in every row (the product's default: %(default)s)")
    ap.add_argument("--tosca-full", action="store_true",
                    help="also TOSCA at full resolution (its matrices take a few minutes cold)")
    ap.add_argument("--rows", default="", help="substrings of the row names to run, separated by ;")
    ap.add_argument("--client", default=os.path.join(HERE, "build", "client", "shape-client"),
                    help="the shape-client binary that computes the matrices")
    a = ap.parse_args()
    ALPHA = a.alpha
    if not os.access(a.client, os.X_OK):
        sys.exit(f"no shape-client at {a.client}: build the project first")
    sets = datasets(a.tosca_full)
    if not sets:
        sys.exit("no development data under ../shared/data: nothing to measure")
    os.makedirs(a.work, exist_ok=True)
    data = {}
    for key, (folder, faces) in sets.items():
        tag = key.replace("'", "").replace(" ", "")
        base = faces + ["--seed", str(a.seed), "--local-scale", "0", "--diffuse", "0"]
        w = lambda kind: os.path.join(a.work, f"{tag}-{kind}-seed{a.seed}.mat")
        print(f"matrices of {key} ...", file=sys.stderr, flush=True)
        H, names = matrix(a.client, folder, base + ["--spectrum", "0"], w("h"))
        HS, n2 = matrix(a.client, folder, base, w("hs"))
        F, n3 = matrix(a.client, folder, base + ["--spectrum", "0", "--descriptor", "sgws+sihks"],
                       w("fused"))
        FS, n4 = matrix(a.client, folder, base + ["--descriptor", "sgws+sihks"], w("fused-spectrum"))
        if not names == n2 == n3 == n4:
            sys.exit(f"the matrices of {key} list their shapes in different orders")
        data[key] = {"H": H, "S": HS - H, "F": F, "FS": FS, "lab": labels_of(folder, names),
                     "names": names}
    wanted = [s for s in a.rows.split(";") if s]
    print("row | " + " | ".join(data) + " | T338's first man")
    for name, fn in rows():
        if wanted and not any(w in name for w in wanted):
            continue
        cells, t338 = [], "—"
        for key, m in data.items():
            R = fn(m)
            dcg, nn = scores(R, m["lab"])
            cells.append(f"{dcg:.4f} / {nn:.3f}")
            if "T338.obj" in m["names"]:
                q = m["names"].index("T338.obj")
                order = [i for i in np.argsort(R[q], kind="stable") if i != q]
                t338 = str(next(r for r, i in enumerate(order, 1) if m["lab"][i] == m["lab"][q]))
        print(f"{name} | " + " | ".join(cells) + f" | {t338}", flush=True)


if __name__ == "__main__":
    main()
