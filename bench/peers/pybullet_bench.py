"""PyBullet peer: loadSoftBody(useMassSpring=1) in the deformable world
(RESET_USE_DEFORMABLE_WORLD), DIRECT mode, ground at z = 0 (a large static box: a
GEOM_PLANE is not handled by Bullet's node-vs-rigid SDF contact). PyBullet is z-up:
the workload's y axis is Bullet's z axis.

Every spring of the lattice joins two corners of a unit cell, and every pair of
corners of a cell is a spring, so any mesh whose elements live inside cells and
whose edges cover all springs gives Bullet exactly the workload's springs (Bullet
makes one link per distinct element edge):

--mesh obj (default): a triangle .obj, 6 triangles per cell whose translates cover
  the 13 spring directions, plus boundary fill and bridging triangles that make the
  faces edge-connected (Bullet's face-tree build never ends otherwise). Bullet's
  CreateFromTriMesh de-duplicates links with an n^2 table, but its face tree build is
  O(faces^2): about 11 s at n = 16; at n = 32 (~214k faces) a load was still running
  after 13 minutes, so the default --load-timeout (900 s) turns it into an error line.
--mesh vtk: a tetrahedral .vtk, 6 tetrahedra per cell covering all 28 corner pairs.
  Bullet's VTK loader checks duplicate links in O(links^2) (about 36 s at n = 16,
  hours at n = 32) and also updates per-tetra deformation every step.
"""

import os
import re
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "pybullet"

# 6 non-degenerate tetrahedra over the 8 corners (corner c = dx + 2 dy + 4 dz)
# whose edges cover all 28 corner pairs.
CELL_TETS = ((0, 1, 2, 4), (0, 1, 3, 5), (0, 2, 6, 7), (1, 4, 6, 7), (2, 3, 5, 6), (3, 4, 5, 7))
MARGIN = 0.001  # soft-body collision margin; the ground's top sits at z = -MARGIN
GROUND_HALF = 20.0


def to_bullet(p):
    """workload (x, y up, z) -> Bullet (x, y, z up), a proper rotation."""
    import numpy as np

    return np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


def write_vtk(path, n, pts_b):
    import numpy as np

    r = np.arange(n - 1)
    iz, iy, ix = np.meshgrid(r, r, r, indexing="ij")
    base = (ix + n * (iy + n * iz)).ravel()
    # corner index c = dx + 2 dy + 4 dz, matching CELL_TETS
    corner = [(c & 1) + n * (((c >> 1) & 1) + n * ((c >> 2) & 1)) for c in range(8)]
    tets = np.concatenate(
        [np.stack([base + corner[a] for a in t], axis=1) for t in CELL_TETS]
    )
    with open(path, "w") as f:
        f.write("# vtk DataFile Version 2.0\nwobble lattice\nASCII\nDATASET UNSTRUCTURED_GRID\n")
        f.write(f"POINTS {len(pts_b)} double\n")
        f.write("\n".join(f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in pts_b.tolist()))
        f.write(f"\n\nCELLS {len(tets)} {5 * len(tets)}\n")
        f.write("\n".join("4 " + " ".join(map(str, t)) for t in tets.tolist()))
        f.write(f"\n\nCELL_TYPES {len(tets)}\n")
        f.write("\n".join(["10"] * len(tets)))
        f.write("\n")
    return len(tets)


# 6 triangles over the cell corners whose translates cover all 13 spring directions
# (found by search: of such sets it leaves the fewest disconnected face clusters, so
# connect_faces adds the fewest bridging triangles). An edge-connected face set needs
# at least (springs - 1) / 2 triangles (~200k at n = 32); this gives ~214k.
CELL_TRIS = ((0, 2, 7), (1, 3, 6), (1, 4, 7), (2, 5, 6), (3, 4, 5), (3, 5, 6))


def lattice_triangles(n, springs):
    """Triangles (vertex triples, each inside one unit cell) whose edges are exactly
    the lattice's springs."""
    import numpy as np

    r = np.arange(n - 1)
    iz, iy, ix = np.meshgrid(r, r, r, indexing="ij")
    base = (ix + n * (iy + n * iz)).ravel()
    corner = [(c & 1) + n * (((c >> 1) & 1) + n * ((c >> 2) & 1)) for c in range(8)]
    tris = [np.stack([base + corner[a] for a in t], axis=1) for t in CELL_TRIS]
    tris = np.concatenate(tris)
    npts = n ** 3

    def keys(e):
        lo = np.minimum(e[:, 0], e[:, 1]).astype(np.int64)
        hi = np.maximum(e[:, 0], e[:, 1]).astype(np.int64)
        return lo * npts + hi

    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [0, 2]]])
    covered = np.unique(keys(edges))
    sk = keys(springs)
    missing = springs[~np.isin(sk, covered)]
    # boundary springs whose covering triangle would lie outside the lattice:
    # close each with a third corner of a cell that contains it.
    coords = lambda i: np.stack([i % n, (i // n) % n, i // (n * n)], axis=1)  # noqa: E731
    ci, cj = coords(missing[:, 0].astype(np.int64)), coords(missing[:, 1].astype(np.int64))
    org = np.minimum(np.minimum(ci, cj), n - 2)
    extra = []
    for (i, j), o in zip(missing.tolist(), org.tolist()):
        ob = o[0] + n * (o[1] + n * o[2])
        for c in corner:
            k = ob + c
            if k != i and k != j:
                extra.append((i, j, k))
                break
    if extra:
        tris = np.concatenate([tris, np.asarray(extra, dtype=tris.dtype)])
    tris = connect_faces(n, tris, corner)
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [0, 2]]])
    ek = np.unique(keys(edges))
    assert len(ek) == len(sk) and np.array_equal(ek, np.unique(sk)), "triangle edges != springs"
    return tris


def connect_faces(n, tris, corner):
    """Bullet builds its face tree bottom-up by merging edge-adjacent faces and never
    ends if the faces' edge-adjacency graph is disconnected. Add in-cell triangles
    (all of whose edges are springs already, so no new links) that bridge components
    until the graph is connected."""
    import itertools

    import numpy as np

    npts = n ** 3
    tl = tris.tolist()
    parent = list(range(len(tl)))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    keyf = {}
    ncomp = len(tl)
    for f, (a, b, c) in enumerate(tl):
        for u, v in ((a, b), (b, c), (a, c)):
            k = u * npts + v if u < v else v * npts + u
            g = keyf.get(k)
            if g is None:
                keyf[k] = f
            else:
                ra, rb = find(f), find(g)
                if ra != rb:
                    parent[ra] = rb
                    ncomp -= 1
    triples = list(itertools.combinations(corner, 3))
    extra = []
    r = range(n - 1)
    for z in r:
        if ncomp == 1:
            break
        for y in r:
            if ncomp == 1:
                break
            for x in r:
                if ncomp == 1:
                    break
                ob = x + n * (y + n * z)
                for c0, c1, c2 in triples:
                    a, b, c = ob + c0, ob + c1, ob + c2  # a < b < c
                    ks = (a * npts + b, b * npts + c, a * npts + c)
                    roots = {find(keyf[k]) for k in ks}
                    if len(roots) > 1:
                        f = len(parent)
                        parent.append(f)
                        for rt in roots:
                            parent[rt] = f
                        ncomp -= len(roots) - 1
                        extra.append((a, b, c))
                        if ncomp == 1:
                            break
    assert ncomp == 1, f"face graph still has {ncomp} components"
    if extra:
        tris = np.concatenate([tris, np.asarray(extra, dtype=tris.dtype)])
    return tris


def write_obj(path, pts_b, tris):
    with open(path, "w") as f:
        f.write("# wobble lattice: triangles whose edges are the springs\n")
        f.write("\n".join(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in pts_b.tolist()))
        f.write("\n")
        f.write("\n".join(f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris.tolist()))
        f.write("\n")
    return len(tris)


def main():
    """Parse arguments, then run the benchmark in a forked child so that a load that
    hangs (or a crash inside Bullet) still ends in one JSON error line, exit 0."""
    import argparse
    import select
    import signal

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--mesh", choices=["obj", "vtk"], default="obj")
    pre.add_argument("--load-timeout", type=float, default=900.0,
                     help="seconds allowed for writing + loading the mesh")
    m_args, rest_argv = pre.parse_known_args()
    sys.argv = [sys.argv[0]] + rest_argv
    a = W.parse_args(__doc__)

    r, w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # child: the benchmark
        os.close(r)
        W.guarded(ENGINE, lambda: run(a, m_args, lambda: os.write(w, b"L")))
        sys.stdout.flush()
        os.write(w, b"J")  # a JSON line was printed
        os._exit(0)
    os.close(w)
    got = b""
    ready, _, _ = select.select([r], [], [], m_args.load_timeout)
    if not ready:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        W.report_error(ENGINE, a.n, f"mesh write + loadSoftBody did not finish within "
                       f"{m_args.load_timeout:g} s (--load-timeout)")
        return
    while True:
        chunk = os.read(r, 16)
        if not chunk:
            break
        got += chunk
    _, status = os.waitpid(pid, 0)
    if b"J" not in got:
        if os.WIFSIGNALED(status):
            why = f"killed by signal {os.WTERMSIG(status)}"
        else:
            why = f"exited with status {os.WEXITSTATUS(status)}"
        stage = "after loading" if b"L" in got else "while loading"
        W.report_error(ENGINE, a.n, f"benchmark process {why} {stage}, no result")


def run(a, m_args, loaded):
    try:
        with W.StdoutToStderr():
            import numpy as np
            import pybullet as p
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"import pybullet failed: {e!r}")
        return
    try:
        from importlib.metadata import version

        engine = f"pybullet {version('pybullet')}"
    except Exception:  # noqa: BLE001
        engine = "pybullet"

    pts, springs, rest = W.build(a.n)
    npts = len(pts)
    tmpdir = tempfile.mkdtemp(prefix="wobble_pb_")
    log = os.path.join(tmpdir, "load.log")
    if m_args.mesh == "vtk":
        sim = os.path.join(tmpdir, f"lattice_{a.n}.vtk")
        nelem = write_vtk(sim, a.n, to_bullet(pts))
        mesh_note = (f"springs = distinct edges of {nelem} tetrahedra (6 per cell; Bullet builds "
                     "their boundary faces and updates per-tetra deformation every step)")
    else:
        sim = os.path.join(tmpdir, f"lattice_{a.n}.obj")
        nelem = write_obj(sim, to_bullet(pts), lattice_triangles(a.n, springs))
        mesh_note = (f"springs = distinct edges of {nelem} triangles (6 per cell + boundary "
                     "fill + bridges, edge set checked equal to the springs; Bullet also keeps "
                     "them as faces in a face tree)")
    # Tiny render mesh: without one PyBullet makes render nodes from the whole mesh and
    # maps each onto the faces/tetras, O(nodes x faces) (hours at n = 32).
    obj = os.path.join(tmpdir, "render.obj")
    c = to_bullet(pts[:1])[0]
    with open(obj, "w") as f:
        f.write(f"v {c[0]} {c[1]} {c[2]}\nv {c[0] + W.H} {c[1]} {c[2]}\nv {c[0]} {c[1]} {c[2] + W.H}\nf 1 2 3\n")

    # Bullet prints the loader's node/link counts with printf: capture fd 1 in a file.
    sys.stdout.flush()
    saved = os.dup(1)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 1)
    os.close(fd)
    err = None
    try:
        cid = p.connect(p.DIRECT)
        p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD)
        p.setGravity(0, 0, -W.G)
        p.setTimeStep(W.DT)
        # Bullet's sparse-SDF node contact only handles convex shapes (a GEOM_PLANE is
        # concave and gives a wrong contact height), so the ground is a big static box.
        ground = p.createCollisionShape(p.GEOM_BOX, halfExtents=[GROUND_HALF, GROUND_HALF, 1.0])
        p.createMultiBody(0, ground, basePosition=[0, 0, -1.0 - MARGIN])
        t_b0 = W.timer()
        try:
            body = p.loadSoftBody(
                obj,
                simFileName=sim,
                basePosition=[0, 0, 0],
                mass=W.MASS * npts,
                collisionMargin=MARGIN,
                useMassSpring=1,
                useBendingSprings=0,
                springBendingStiffness=0.0,  # else Bullet still adds bending links
                springElasticStiffness=W.KS,
                springDampingStiffness=W.KD,
                springDampingAllDirections=0,  # damping along the spring only
                useNeoHookean=0,
                useSelfCollision=0,
                useFaceContact=0,
                frictionCoeff=0.0,
            )
        except Exception as e:  # noqa: BLE001
            body = -1
            err = f"loadSoftBody raised {e!r}"
        build_s = W.timer() - t_b0
        if body < 0 and err is None:
            err = "loadSoftBody failed"
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
    with open(log) as f:
        load_log = f.read()
    sys.stderr.write(load_log)
    m = re.search(r"Links:\s*(\d+)", load_log)
    nlinks = int(m.group(1)) if m else None
    mn = re.search(r"Nodes:\s*(\d+)", load_log)
    nnodes = int(mn.group(1)) if mn else None

    if err is None and nlinks is not None and nlinks != len(springs):
        err = f"Bullet made {nlinks} links, expected {len(springs)}"
    if err is None:
        ok_mesh = True
        try:
            nv, _ = p.getMeshData(body, -1, flags=p.MESH_DATA_SIMULATION_MESH)
            ok_mesh = nv == npts
        except Exception:  # noqa: BLE001
            nv = None
        if not ok_mesh:
            err = f"soft body has {nv} nodes, expected {npts}"
    if err is not None:
        W.report_error(engine, a.n, f"{err} (n={a.n}, {npts} nodes, {nelem} {m_args.mesh} "
                       f"elements; loader said nodes={nnodes}, links={nlinks})")
        return
    loaded()

    def positions():
        _, verts = p.getMeshData(body, -1, flags=p.MESH_DATA_SIMULATION_MESH)
        return np.asarray(verts, dtype=np.float64)

    with W.StdoutToStderr():
        for _ in range(a.warmup):
            p.stepSimulation()
        t0 = W.timer()
        for _ in range(a.steps):
            p.stepSimulation()
        t1 = W.timer()
        xe = positions()
        p.disconnect()
    for fn in (sim, obj, log):
        try:
            os.remove(fn)
        except OSError:
            pass
    try:
        os.rmdir(tmpdir)
    except OSError:
        pass

    if not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end")
        return
    up = xe[:, 2]
    W.report(
        engine, a.n, npts, len(springs), a.steps, 1, t1 - t0,
        up.mean(), up.min(),
        "float64; Bullet deformable world (btDeformableMassSpringForce): elastic forces explicit "
        "but spring damping solved implicitly each step (Krylov solve, conjugate residual, up to 300 iterations); z-up, "
        "com_y/min_y are Bullet's z; ground = static box (top face at z=-margin; a GEOM_PLANE gives "
        "wrong contact heights in the deformable world) with Bullet's "
        f"node-vs-rigid contact constraints (collisionMargin {MARGIN}, friction 0), not the clamp; "
        f"{mesh_note}; no face/self contact; 1-triangle dummy render mesh; single-threaded "
        f"(threads = 1 whatever --threads says, asked {a.threads}); load ({build_s:.1f} s) and "
        f"{a.warmup} warm-up steps excluded",
        mesh=m_args.mesh,
        **({"links": nlinks} if nlinks is not None else {}),
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
