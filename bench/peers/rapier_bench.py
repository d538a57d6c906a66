"""Rapier peer (Python bindings rapier3d, f32): one soft body whose particles are the
lattice points and whose structural edge constraints are exactly the workload's springs
(no bending edges, dihedrals, cells, volume, shape matching or self contacts); a static
frictionless half-space collider at y = 0; PhysicsWorld.step with 1 substep and 1 PGS
iteration. The particles meet the ground through a wire (polyline) collision mesh along
the lattice's x rows, so every particle is a contact vertex.

Stiffness and damping: Rapier states an edge's softness as SpringCoefficients
(natural_frequency in Hz, damping_ratio) and normalises it by the edge's effective mass
(see edge_softness below), so the coefficients are derived from k, c and m.
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "rapier"

# Solver settings: the cheapest that keep the cube together and its com_y near the other
# peers' (checked at n = 10 and 16; see README "Known differences").
SUBSTEPS = 1          # IntegrationParameters.num_solver_iterations (default 4)
PGS_ITERATIONS = 1    # num_internal_pgs_iterations (default 1)
EXTRA_PGS = 0         # the soft body's additional_pgs_iterations (soft-body default 3)
STAB_ITERATIONS = 0   # num_internal_stabilization_iterations (default 1; soft edges skip it)
PARTICLE_RADIUS = 0.0  # contact skin of the particles (default 0.01 m)


def edge_softness():
    """(natural_frequency [Hz], damping_ratio) for k = KS, c = KD between two MASS points.

    Rapier (src/dynamics/solver/soft_constraint/soft_element_constraint/
    soft_scalar_constraint.rs, SoftScalarConstraint::update/solve) solves every edge as one
    scalar soft constraint C = |x1 - x0| - rest with gradients -n, +n: its effective mass is
    m_eff = 1 / (im0 + im1) = m / 2 (unit gradients, both particles of mass m), and the
    softness enters as erp_inv_dt = w / (h w + 2 zeta), cfm_coeff = 1 / (h w (h w + 2 zeta))
    with w = 2 pi natural_frequency (integration_parameters.rs, SpringCoefficients). That is
    Box2D's soft step, i.e. an implicit-Euler spring of stiffness k = m_eff w^2 and damping
    c = 2 zeta m_eff w along the edge. Hence
        w = sqrt(k / m_eff) = sqrt(2 k / m)          = 141.42 rad/s -> f = w / 2 pi = 22.508 Hz
        zeta = c / (2 sqrt(k m_eff)) = c / (2 sqrt(k m / 2)) = 0.070711
    independent of the substep length.
    """
    m_eff = W.MASS / 2.0
    omega = math.sqrt(W.KS / m_eff)
    zeta = W.KD / (2.0 * math.sqrt(W.KS * m_eff))
    return omega / (2.0 * math.pi), zeta


def row_wire(n):
    """(n*n*(n-1), 2) segments joining x-neighbours: every particle is a wire vertex."""
    import numpy as np

    idx = np.arange(n**3, dtype=np.int64).reshape(n, n, n)  # [z, y, x]
    return np.stack([idx[:, :, :-1].ravel(), idx[:, :, 1:].ravel()], axis=1).astype(np.uint32)


def main():
    a = W.parse_args(__doc__)
    try:
        with W.StdoutToStderr():
            import numpy as np
            import rapier3d as rp
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"import rapier3d failed: {e!r}")
        return
    engine = f"rapier {rp.__version__}"
    parallel = rp.build_features().parallel

    pts, springs, rest = W.build(a.n)
    npts = len(pts)
    freq, zeta = edge_softness()
    with W.StdoutToStderr():
        t_b0 = W.timer()
        world = rp.PhysicsWorld(gravity=(0.0, -W.G, 0.0))
        if parallel:
            world.set_num_threads(a.threads)
            threads = world.num_threads
        else:
            threads = 1
        ip = world.integration_parameters  # a live view: edited in place
        ip.dt = W.DT
        ip.num_solver_iterations = SUBSTEPS
        ip.num_internal_pgs_iterations = PGS_ITERATIONS
        ip.num_internal_stabilization_iterations = STAB_ITERATIONS
        sbs = ip.soft_bodies
        sbs.max_extra_substeps = 0  # no impact/load-adaptive extra substeps
        sbs.resweep_strain = 3.0e38  # no second sweep of strained edges after the contacts
        rec = sbs.recovery
        # tangle/overlap detection and recovery: nothing to recover without cells or a surface
        for k in ("inverted_cell_detection", "self_crossing_detection", "cross_body_detection",
                  "overlap_constraints", "overlap_rigid"):
            setattr(rec, k, False)
        sbs.recovery = rec
        ip.soft_bodies = sbs

        world.add_collider(
            rp.Collider.halfspace((0.0, 1.0, 0.0))
            .friction(0.0).friction_combine_rule(rp.CoefficientCombineRule.MIN)
        )
        mat = rp.SoftBodyMaterial()
        mat.edge_softness = rp.SpringCoefficients(freq, zeta)
        builder = (
            rp.SoftBodyBuilder(pts)
            .particle_mass(W.MASS)
            .edges(springs.astype(np.uint32))
            .material(mat)
            .shape_matching(False)
            .volume_preservation(False)
            .self_contacts(False)
            .particle_radius(PARTICLE_RADIUS)
            .can_sleep(False)
            .additional_pgs_iterations(EXTRA_PGS)
            .wire(row_wire(a.n))
            .surface_collider(
                rp.Collider.ball(0.05).density(0.0).friction(0.0)
                .friction_combine_rule(rp.CoefficientCombineRule.MIN)
            )
        )
        handle = world.add_soft_body(builder)
        body = world.soft_bodies[handle]
        build_s = W.timer() - t_b0

        # the body must hold exactly the workload's springs and nothing else
        edges = np.sort(body.edges.astype(np.int64), axis=1)
        want = np.sort(springs.astype(np.int64), axis=1)
        key = lambda e: e[:, 0] * npts + e[:, 1]  # noqa: E731
        if len(edges) != len(springs) or not np.array_equal(np.sort(key(edges)), np.sort(key(want))):
            W.report_error(engine, a.n, f"soft body has {len(edges)} edges, not the "
                           f"{len(springs)} workload springs")
            return
        if body.num_cells or body.num_dihedrals or body.volume_preservation_enabled:
            W.report_error(engine, a.n, "soft body has cells, dihedrals or volume constraints")
            return
        if abs(body.particle(0).mass - W.MASS) > 1e-6 * W.MASS:
            W.report_error(engine, a.n, f"particle mass {body.particle(0).mass}")
            return
        stride = max(1, len(springs) // 1000)
        rl = np.array([body.edge(i).rest_length for i in range(0, len(springs), stride)])
        e0 = body.edges[::stride].astype(np.int64)
        rl_want = np.linalg.norm(pts[e0[:, 1]] - pts[e0[:, 0]], axis=1)
        if np.max(np.abs(rl - rl_want)) > 1e-5:
            W.report_error(engine, a.n, "edge rest lengths differ from the lattice distances")
            return

        for _ in range(a.warmup):
            world.step()
        t0 = W.timer()
        for _ in range(a.steps):
            world.step()
        t1 = W.timer()
        xe = np.asarray(world.soft_bodies[handle].particle_positions, dtype=np.float64)
        quarantined = len(world.quarantine.soft_bodies)

    if quarantined or not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end (soft body quarantined)")
        return
    threads_note = ("threads = PhysicsWorld.set_num_threads(--threads)" if parallel else
                    f"bindings built without the parallel feature: threads = 1 (asked {a.threads})")
    W.report(
        engine, a.n, npts, len(springs), a.steps, threads, t1 - t0,
        xe[:, 1].mean(), xe[:, 1].min(),
        "float32; one soft body, its structural edge constraints exactly the workload's springs "
        f"(no bending, cells, volume, shape matching, self contacts); edge_softness "
        f"{freq:.3f} Hz, damping ratio {zeta:.4f} (k and c at the edge's effective mass m/2), but "
        "solved as implicit soft constraints by Gauss-Seidel, not explicit forces, so they lose "
        f"more energy; {SUBSTEPS} substep, {PGS_ITERATIONS} PGS iteration, no extra soft-body "
        "passes; ground: a frictionless half-space met through a wire along the x rows by "
        "Rapier's soft contact (min_y dips below 0), collision detection timed; "
        f"{threads_note}; build ({build_s:.1f} s) and {a.warmup} warm-up steps excluded",
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
