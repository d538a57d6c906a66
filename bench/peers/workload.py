"""Shared definition of the standard mass-spring workload (issue 5).

A cube lattice of n*n*n mass points, spacing H, lowest layer at y = Y0 (y up),
MASS kg per point; springs between every pair of points whose rest distance is
at most 1.74 H (the 26-neighbour lattice, 398,908 springs at n = 32), each pair
once, rest length = initial distance, stiffness KS, damping KD along the
spring, gravity G in -y, ground plane y = 0 (clamp y, remove negative normal
velocity), semi-implicit Euler, DT = 1/600 s, WARMUP steps then STEPS timed.

Every peer script imports this module for the lattice, arg parsing and the
single JSON line it prints on stdout.  `python workload.py --n 10` runs a plain
numpy reference of the workload (slow, for checking com_y / min_y).
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

H = 0.05
Y0 = 0.5
MASS = 0.01
KS = 100.0
KD = 0.1
G = 9.81
DT = 1.0 / 600.0
RADIUS = 1.74  # in units of H

# The 13 "half" neighbour offsets of the 26-neighbour stencil: each unordered
# pair is generated exactly once.
HALF_OFFSETS = [
    (dx, dy, dz)
    for dx in (-1, 0, 1)
    for dy in (-1, 0, 1)
    for dz in (-1, 0, 1)
    if (dx, dy, dz) > (0, 0, 0)
]
assert len(HALF_OFFSETS) == 13


def index(n, ix, iy, iz):
    """Point index of lattice cell (ix, iy, iz); x fastest, then y, then z."""
    return ix + n * (iy + n * iz)


def build_points(n):
    """(n^3, 3) float64 positions; x, z centred on 0, lowest layer at y = Y0."""
    r = np.arange(n, dtype=np.float64)
    iz, iy, ix = np.meshgrid(r, r, r, indexing="ij")
    half = 0.5 * (n - 1) * H
    pts = np.stack(
        [ix.ravel() * H - half, iy.ravel() * H + Y0, iz.ravel() * H - half], axis=1
    )
    return pts


def build_springs(n, points=None):
    """(S, 2) int32 pairs (i, j), i != j, each pair once, and (S,) rest lengths."""
    if points is None:
        points = build_points(n)
    idx = np.arange(n**3, dtype=np.int64).reshape(n, n, n)  # [z, y, x]
    pairs = []
    for dx, dy, dz in HALF_OFFSETS:
        if math.sqrt(dx * dx + dy * dy + dz * dz) > RADIUS:
            continue
        # source range so that source + offset stays inside the lattice
        def rng(d):
            return slice(max(0, -d), n - max(0, d))

        def rng2(d):
            return slice(max(0, d), n - max(0, -d))

        a = idx[rng(dz), rng(dy), rng(dx)].ravel()
        b = idx[rng2(dz), rng2(dy), rng2(dx)].ravel()
        pairs.append(np.stack([a, b], axis=1))
    springs = np.concatenate(pairs).astype(np.int32)
    rest = np.linalg.norm(points[springs[:, 1]] - points[springs[:, 0]], axis=1)
    return springs, rest


def expected_springs(n):
    m = n - 1
    return 3 * n * n * m + 6 * n * m * m + 4 * m**3


def build(n):
    pts = build_points(n)
    springs, rest = build_springs(n, pts)
    assert len(springs) == expected_springs(n), (len(springs), expected_springs(n))
    return pts, springs, rest


def csr(n_points, springs, rest):
    """Compressed rows for a gather kernel: for each point p, entries
    offsets[p]:offsets[p+1] give the other endpoint `nbr` and `rest` of every
    spring touching p (each spring appears twice, once per endpoint)."""
    i = springs[:, 0].astype(np.int64)
    j = springs[:, 1].astype(np.int64)
    owner = np.concatenate([i, j])
    other = np.concatenate([j, i])
    rl = np.concatenate([rest, rest])
    order = np.argsort(owner, kind="stable")
    owner, other, rl = owner[order], other[order], rl[order]
    counts = np.bincount(owner, minlength=n_points)
    offsets = np.zeros(n_points + 1, dtype=np.int32)
    np.cumsum(counts, out=offsets[1:])
    return offsets, other.astype(np.int32), rl


def parse_args(description, default_threads=None):
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--n", type=int, default=32, help="lattice side (points per edge)")
    p.add_argument(
        "--threads",
        type=int,
        default=default_threads if default_threads is not None else (os.cpu_count() or 1),
        help="worker threads (default: all cores)",
    )
    p.add_argument("--steps", type=int, default=600, help="timed steps")
    p.add_argument("--warmup", type=int, default=10, help="untimed warm-up steps")
    return p.parse_args()


def report(engine, n, points, springs, steps, threads, seconds, com_y, min_y, note, **extra):
    """Print the single JSON result line on stdout."""
    ms = 1000.0 * seconds / steps if steps > 0 else float("nan")
    sups = springs * steps / seconds if seconds > 0 else float("nan")
    out = {
        "engine": engine,
        "n": n,
        "points": int(points),
        "springs": int(springs),
        "steps": int(steps),
        "threads": threads,
        "ms_per_step": round(ms, 4),
        "spring_updates_per_second": float(f"{sups:.4g}"),
        "com_y": round(float(com_y), 5),
        "min_y": round(float(min_y), 5),
        "note": note,
    }
    out.update(extra)
    emit(out)


def report_error(engine, n, error, **extra):
    out = {"engine": engine, "n": n, "error": str(error)}
    out.update(extra)
    emit(out)


def emit(obj):
    # strict JSON: NaN / inf (e.g. --steps 0) become null
    obj = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in obj.items()}
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


class StdoutToStderr:
    """Redirect the process-level stdout (fd 1, so C/C++ banners too) to
    stderr inside the block; `emit` is used after leaving it."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        os.dup2(2, 1)
        return self

    def __exit__(self, *exc):
        sys.stdout.flush()
        os.dup2(self.saved, 1)
        os.close(self.saved)
        return False


def guarded(engine, fn):
    """Run a peer's main(); any uncaught exception becomes the error JSON line
    (exit status 0), so a driver always gets one parsable line."""
    try:
        fn()
    except Exception as e:  # noqa: BLE001
        import traceback

        traceback.print_exc(file=sys.stderr)
        n = None
        argv = sys.argv[1:]
        for k, tok in enumerate(argv):
            if tok == "--n" and k + 1 < len(argv):
                n = argv[k + 1]
            elif tok.startswith("--n="):
                n = tok[4:]
        try:
            n = int(n) if n is not None else 32
        except ValueError:
            pass
        report_error(engine, n, f"{type(e).__name__}: {e}")


def timer():
    return time.perf_counter()


# --------------------------------------------------------------------------
# numpy reference (not a peer: for checking the physics numbers)
def numpy_reference(n, steps, warmup):
    x, springs, rest = build(n)
    v = np.zeros_like(x)
    i, j = springs[:, 0], springs[:, 1]
    npts = len(x)
    for _ in range(warmup + steps):
        d = x[j] - x[i]
        L = np.linalg.norm(d, axis=1)
        dirv = d / L[:, None]
        rv = np.einsum("ij,ij->i", v[i] - v[j], dirv)
        f = (KS * (L - rest) - KD * rv)[:, None] * dirv
        F = np.zeros_like(x)
        for c in range(3):
            F[:, c] = np.bincount(i, f[:, c], npts) - np.bincount(j, f[:, c], npts)
        F[:, 1] -= MASS * G
        v += F / MASS * DT
        x += v * DT
        below = x[:, 1] < 0.0
        x[below, 1] = 0.0
        v[:, 1] = np.where(below & (v[:, 1] < 0.0), 0.0, v[:, 1])
    return x, v


if __name__ == "__main__":
    a = parse_args("numpy reference of the standard workload", default_threads=1)
    x, springs, _ = build(a.n)
    t0 = timer()
    x, v = numpy_reference(a.n, a.steps, a.warmup)
    t1 = timer()
    report(
        f"numpy-reference {np.__version__}",
        a.n,
        len(x),
        len(springs),
        a.steps,
        1,
        t1 - t0,
        x[:, 1].mean(),
        x[:, 1].min(),
        "plain numpy, single thread, timing includes warm-up steps",
    )
