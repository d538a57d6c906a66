"""NVIDIA Newton peer: ModelBuilder particles + add_spring, SolverSemiImplicit, device "cpu".

--ground newton (default): Newton's own ground plane (add_ground_plane) through its
collision pipeline and soft (penalty) particle-shape contact, run every step.
--ground clamp: no Newton shape; after each solver step a small Warp kernel applies
the workload's exact ground rule (clamp y to 0, remove negative y velocity).
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "newton"

# penalty ground for --ground newton: stable at dt = 1/600 for m = 0.01 kg
# (omega dt = sqrt(ke/m) dt ~ 1.2 < 2), no friction (the workload has none).
CONTACT_KE = 5.0e3
CONTACT_KD = 5.0
CONTACT_GAP = 0.01


def main():
    import argparse

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--ground", choices=["newton", "clamp"], default="newton")
    g_args, rest_argv = pre.parse_known_args()
    sys.argv = [sys.argv[0]] + rest_argv
    a = W.parse_args(__doc__)
    try:
        with W.StdoutToStderr():
            import numpy as np
            import warp as wp

            wp.config.quiet = True
            import newton
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"import newton failed: {e!r}")
        return
    engine = f"newton {newton.__version__} (warp {wp.__version__})"
    dev = "cpu"

    pts, springs, rest = W.build(a.n)
    npts = len(pts)
    with W.StdoutToStderr():
        t_b0 = W.timer()
        builder = newton.ModelBuilder(up_axis=newton.Axis.Y, gravity=(0.0, -W.G, 0.0))
        # radius 0: ground contact at y = 0 like the workload (the radius also sets the
        # particle-particle contact range, which is switched off below).
        builder.add_particles(
            pos=[tuple(p) for p in pts.tolist()],
            vel=[(0.0, 0.0, 0.0)] * npts,
            mass=[W.MASS] * npts,
            radius=[0.0] * npts,
        )
        for (i, j) in springs.tolist():
            builder.add_spring(i, j, W.KS, W.KD, 0.0)
        if g_args.ground == "newton":
            cfg = newton.ModelBuilder.ShapeConfig(ke=CONTACT_KE, kd=CONTACT_KD, kf=0.0, mu=0.0)
            builder.add_ground_plane(cfg=cfg)
        model = builder.finalize(device=dev)
        model.particle_grid = None  # no particle-particle contact (not in the workload)
        if g_args.ground == "newton":
            model.soft_contact_ke = CONTACT_KE
            model.soft_contact_kd = CONTACT_KD
            model.soft_contact_kf = 0.0
            model.soft_contact_mu = 0.0
            pipeline = newton.CollisionPipeline(model, soft_contact_gap=CONTACT_GAP)
            contacts = pipeline.contacts()
        else:
            pipeline = None
            contacts = None
        build_s = W.timer() - t_b0

        @wp.kernel
        def ground_clamp(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3)):
            p = wp.tid()
            pos = x[p]
            if pos[1] < 0.0:
                x[p] = wp.vec3(pos[0], 0.0, pos[2])
                vel = v[p]
                if vel[1] < 0.0:
                    v[p] = wp.vec3(vel[0], 0.0, vel[2])

        solver = newton.solvers.SolverSemiImplicit(model)
        s0 = model.state()
        s1 = model.state()
        control = model.control()
        state = [s0, s1]

        def step():
            a_, b_ = state
            a_.clear_forces()
            if pipeline is not None:
                pipeline.collide(a_, contacts)
            solver.step(a_, b_, control, contacts, W.DT)
            if pipeline is None:
                wp.launch(ground_clamp, dim=npts, inputs=[b_.particle_q, b_.particle_qd], device=dev)
            state.reverse()

        t_c0 = W.timer()
        for _ in range(a.warmup):  # first step JIT-compiles Newton's kernels
            step()
        wp.synchronize_device(dev)
        warm_s = W.timer() - t_c0
        t0 = W.timer()
        for _ in range(a.steps):
            step()
        wp.synchronize_device(dev)
        t1 = W.timer()
        xe = state[0].particle_q.numpy()

    if not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end")
        return
    if g_args.ground == "newton":
        gnote = (f"ground = Newton's add_ground_plane via CollisionPipeline.collide every step "
                 f"(timed) + soft penalty contact (ke={CONTACT_KE:g}, kd={CONTACT_KD:g}, mu=0, "
                 f"gap={CONTACT_GAP:g}, particle radius 0), not the clamp: points can sink "
                 "slightly below y=0 (min_y < 0) and the landing is springy")
    else:
        gnote = "ground = exact workload clamp via an extra Warp kernel after each solver step"
    W.report(
        engine, a.n, npts, len(springs), a.steps, 1, t1 - t0,
        xe[:, 1].mean(), xe[:, 1].min(),
        "float32; Newton's eval_spring (one thread per spring, atomic scatter) + integrate_particles, "
        f"particle-particle contact off (model.particle_grid=None); {gnote}; Warp's CPU backend "
        f"runs each launch serially, so threads = 1 whatever --threads says (asked {a.threads}); "
        f"build ({build_s:.1f} s) and {a.warmup} warm-up steps incl. JIT ({warm_s:.1f} s) excluded",
        ground=g_args.ground,
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
