"""NVIDIA Warp peer: hand-written gather + integrate kernels on device "cpu"."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "warp"


def main():
    a = W.parse_args(__doc__)
    try:
        with W.StdoutToStderr():
            import numpy as np
            import warp as wp

            wp.config.quiet = True
            wp.init()
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"import warp failed: {e!r}")
        return
    engine = f"warp {wp.__version__}"

    @wp.kernel
    def spring_gather(
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        offsets: wp.array(dtype=wp.int32),
        nbr: wp.array(dtype=wp.int32),
        rest: wp.array(dtype=wp.float32),
        ks: float,
        kd: float,
        f: wp.array(dtype=wp.vec3),
    ):
        p = wp.tid()
        xp = x[p]
        vp = v[p]
        acc = wp.vec3(0.0, 0.0, 0.0)
        for e in range(offsets[p], offsets[p + 1]):
            q = nbr[e]
            d = x[q] - xp
            L = wp.length(d)
            dirv = d / L
            s = ks * (L - rest[e]) - kd * wp.dot(vp - v[q], dirv)
            acc = acc + s * dirv
        f[p] = acc

    @wp.kernel
    def integrate(
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        f: wp.array(dtype=wp.vec3),
        inv_m: float,
        g: float,
        dt: float,
    ):
        p = wp.tid()
        vel = v[p] + (f[p] * inv_m + wp.vec3(0.0, -g, 0.0)) * dt
        pos = x[p] + vel * dt
        if pos[1] < 0.0:
            pos = wp.vec3(pos[0], 0.0, pos[2])
            if vel[1] < 0.0:
                vel = wp.vec3(vel[0], 0.0, vel[2])
        x[p] = pos
        v[p] = vel

    pts, springs, rest = W.build(a.n)
    offsets, nbr, rl = W.csr(len(pts), springs, rest)
    dev = "cpu"
    with W.StdoutToStderr():
        x = wp.array(pts.astype(np.float32), dtype=wp.vec3, device=dev)
        v = wp.zeros(len(pts), dtype=wp.vec3, device=dev)
        f = wp.zeros(len(pts), dtype=wp.vec3, device=dev)
        off_d = wp.array(offsets, dtype=wp.int32, device=dev)
        nbr_d = wp.array(nbr, dtype=wp.int32, device=dev)
        rest_d = wp.array(rl.astype(np.float32), dtype=wp.float32, device=dev)
        npts = len(pts)

        def step():
            wp.launch(spring_gather, dim=npts, inputs=[x, v, off_d, nbr_d, rest_d, W.KS, W.KD, f], device=dev)
            wp.launch(integrate, dim=npts, inputs=[x, v, f, 1.0 / W.MASS, W.G, W.DT], device=dev)

        t_c0 = W.timer()
        wp.load_module(device=dev)  # JIT compile, excluded from timing
        compile_s = W.timer() - t_c0
        for _ in range(a.warmup):
            step()
        wp.synchronize_device(dev)
        t0 = W.timer()
        for _ in range(a.steps):
            step()
        wp.synchronize_device(dev)
        t1 = W.timer()
        xe = x.numpy()

    if not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end")
        return
    W.report(
        engine, a.n, npts, len(springs), a.steps, 1, t1 - t0,
        xe[:, 1].mean(), xe[:, 1].min(),
        "float32; gather kernel over compressed rows (each spring evaluated from both ends, "
        "2x spring work) + integrate kernel with ground clamp; Warp's CPU backend runs a launch "
        f"serially, so threads = 1 whatever --threads says (asked {a.threads}); "
        f"kernel compile/load ({compile_s:.2f} s) and {a.warmup} warm-up steps excluded",
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
