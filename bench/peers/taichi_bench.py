"""Taichi peer: gather kernel over compressed rows + integrate kernel, arch=cpu."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "taichi"


def main():
    a = W.parse_args(__doc__)
    try:
        with W.StdoutToStderr():
            import numpy as np
            import taichi as ti

            ti.init(arch=ti.cpu, cpu_max_num_threads=a.threads, default_fp=ti.f32,
                    offline_cache=True)
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"taichi init failed: {e!r}")
        return
    engine = "taichi " + ".".join(str(p) for p in ti.__version__)

    pts, springs, rest = W.build(a.n)
    offsets, nbr, rl = W.csr(len(pts), springs, rest)
    npts = len(pts)
    ne = len(nbr)

    with W.StdoutToStderr():
        x = ti.Vector.field(3, ti.f32, shape=npts)
        v = ti.Vector.field(3, ti.f32, shape=npts)
        f = ti.Vector.field(3, ti.f32, shape=npts)
        off_f = ti.field(ti.i32, shape=npts + 1)
        nbr_f = ti.field(ti.i32, shape=ne)
        rest_f = ti.field(ti.f32, shape=ne)
        x.from_numpy(pts.astype(np.float32))
        v.fill(0.0)
        off_f.from_numpy(offsets.astype(np.int32))
        nbr_f.from_numpy(nbr.astype(np.int32))
        rest_f.from_numpy(rl.astype(np.float32))

        ks, kd, inv_m, g, dt = W.KS, W.KD, 1.0 / W.MASS, W.G, W.DT

        @ti.kernel
        def spring_gather():
            for p in range(npts):
                xp = x[p]
                vp = v[p]
                acc = ti.Vector([0.0, 0.0, 0.0])
                for e in range(off_f[p], off_f[p + 1]):
                    q = nbr_f[e]
                    d = x[q] - xp
                    L = d.norm()
                    dirv = d / L
                    s = ks * (L - rest_f[e]) - kd * (vp - v[q]).dot(dirv)
                    acc += s * dirv
                f[p] = acc

        @ti.kernel
        def integrate():
            for p in range(npts):
                vel = v[p] + (f[p] * inv_m + ti.Vector([0.0, -g, 0.0])) * dt
                pos = x[p] + vel * dt
                if pos[1] < 0.0:
                    pos[1] = 0.0
                    if vel[1] < 0.0:
                        vel[1] = 0.0
                x[p] = pos
                v[p] = vel

        def step():
            spring_gather()
            integrate()

        t_c0 = W.timer()
        step()  # first call JIT-compiles both kernels (counts as warm-up step 1)
        ti.sync()
        compile_s = W.timer() - t_c0
        for _ in range(max(0, a.warmup - 1)):
            step()
        ti.sync()
        t0 = W.timer()
        for _ in range(a.steps):
            step()
        ti.sync()
        t1 = W.timer()
        xe = x.to_numpy()

    if not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end")
        return
    W.report(
        engine, a.n, npts, len(springs), a.steps, a.threads, t1 - t0,
        xe[:, 1].mean(), xe[:, 1].min(),
        "float32; gather kernel over compressed rows (each spring evaluated from both ends, "
        "2x spring work) + integrate kernel with ground clamp; cpu_max_num_threads = --threads; "
        f"first step incl. JIT compile ({compile_s:.2f} s) is warm-up step 1 and excluded "
        "(with --warmup 0 one untimed step still runs)",
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
