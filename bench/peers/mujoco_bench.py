"""MuJoCo peer: every lattice point is a body with three slide joints (x, y, z),
all springs are the edges of one 1-D <flex> (one capsule element per spring) with
passive edge stiffness/damping; integrator Euler (MuJoCo's Euler is semi-implicit);
gravity along -y; ground plane with normal +y; per-point contact through a tiny
frictionless sphere geom (condim 1) on each body.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import workload as W  # noqa: E402

ENGINE = "mujoco"

SPHERE_R = 0.001  # contact sphere on each point; the plane sits at y = -SPHERE_R
FLEX_R = 0.001    # flex element radius (required > 0 in 1-D; the flex does not collide)
SOLREF = "0.005 1"  # contact time constant >= 2 dt; stiffer than the 0.02 default


def build_xml(pts, springs):
    n = len(pts)
    body = [
        f'<body name="b{i}" pos="{p[0]:.9g} {p[1]:.9g} {p[2]:.9g}">'
        '<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
        '<joint type="slide" axis="0 0 1"/>'
        f'<geom type="sphere" size="{SPHERE_R}" mass="{W.MASS}"/></body>'
        for i, p in enumerate(pts.tolist())
    ]
    names = " ".join(f"b{i}" for i in range(n))
    elem = " ".join(map(str, springs.reshape(-1).tolist()))
    return f"""<mujoco model="wobble-lattice">
  <compiler usethread="true"/>
  <option timestep="{W.DT!r}" gravity="0 {-W.G} 0" integrator="Euler" solver="Newton"/>
  <default>
    <geom contype="1" conaffinity="0" condim="1" solref="{SOLREF}"/>
    <joint armature="0" damping="0"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" pos="0 {-SPHERE_R} 0" zaxis="0 1 0"
          contype="0" conaffinity="1" condim="1"/>
    {''.join(body)}
  </worldbody>
  <deformable>
    <flex name="springs" dim="1" radius="{FLEX_R}" body="{names}" element="{elem}">
      <edge stiffness="{W.KS}" damping="{W.KD}"/>
      <contact contype="0" conaffinity="0" selfcollide="none"/>
    </flex>
  </deformable>
</mujoco>
"""


def main():
    a = W.parse_args(__doc__)
    try:
        import numpy as np
        import mujoco
    except Exception as e:  # noqa: BLE001
        W.report_error(ENGINE, a.n, f"import mujoco failed: {e!r}")
        return
    engine = f"mujoco {mujoco.__version__}"

    pts, springs, rest = W.build(a.n)
    npts = len(pts)
    with W.StdoutToStderr():
        t_b0 = W.timer()
        xml = build_xml(pts, springs)
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        build_s = W.timer() - t_b0
        if model.nflexedge != len(springs):
            W.report_error(engine, a.n, f"flex has {model.nflexedge} edges, expected {len(springs)}")
            return
        threads = a.threads
        if threads > 1:
            mujoco.mju_threadpool(data, threads)

        for _ in range(a.warmup):
            mujoco.mj_step(model, data)
        t0 = W.timer()
        for _ in range(a.steps):
            mujoco.mj_step(model, data)
        t1 = W.timer()
        # slide joints start at 0, so position = initial position + qpos
        xe = pts + data.qpos.reshape(npts, 3)
        ncon = int(data.ncon)

    if not np.all(np.isfinite(xe)):
        W.report_error(engine, a.n, "non-finite positions at the end")
        return
    W.report(
        engine, a.n, npts, len(springs), a.steps, threads, t1 - t0,
        xe[:, 1].mean(), xe[:, 1].min(),
        "float64; one body with 3 slide joints per point (nv = 3 n^3), springs = edges of a 1-D "
        "flex (one element per spring) with passive edge stiffness/damping, integrator Euler "
        "(semi-implicit; explicit edge springs); ground is not a clamp: MuJoCo soft contact "
        f"constraint (solref {SOLREF}, condim 1 = frictionless, Newton solver) between a "
        f"{SPHERE_R} m sphere on each point and a plane at y=-{SPHERE_R}, so points may sink "
        f"slightly below y=0; gravity set along -y (MuJoCo default is -z); threads = "
        f"mju_threadpool workers (collision / island solving only; passive forces stay serial); "
        f"{ncon} contacts at the end; model compile ({build_s:.1f} s) and {a.warmup} warm-up "
        "steps excluded",
    )


if __name__ == "__main__":
    W.guarded(ENGINE, main)
