#!/usr/bin/env python3
"""Exports the compiled D4RL ant (d4rl==1.1, MuJoCo 3.1.4) to configs/antmaze/ant-model.json.

Every constant of sisl's AntMaze body comes from this file: body frames in their parent, masses and
principal inertias, geoms in their body, hinge axes, ranges, armature and damping, actuator order and
gears, contact margin, friction and solver settings, the option block and qpos0. Nothing is typed by hand
(the XML writes degrees and the compiler turns them into radians and normalised quaternions).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python scripts/export_ant_model.py [--check]

`--check` compares the committed JSON with a fresh export and exits 1 on any difference.
"""
import sys
import tempfile
import zipfile
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_export  # noqa: E402
from mujoco_export import ROOT, WHEEL, compact_json, d4rl_wheel, floats  # noqa: E402

OUT = ROOT / "configs" / "antmaze" / "ant-model.json"
MEMBER = "d4rl/locomotion/assets/ant.xml"


def ant_xml():
    """The ant's MJCF text out of the d4rl wheel."""
    with zipfile.ZipFile(d4rl_wheel()) as z:
        return z.read(MEMBER).decode()


def load_model():
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "ant.xml"
        path.write_text(ant_xml())
        return mujoco.MjModel.from_xml_path(str(path))


GEOM_TYPES = {int(mujoco.mjtGeom.mjGEOM_PLANE): "plane", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
              int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule"}
JOINT_TYPES = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}


def export(m):
    name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or ""
    bodies = []
    for b in range(1, m.nbody):
        bodies.append({
            "name": name(mujoco.mjtObj.mjOBJ_BODY, b),
            "parent": int(m.body_parentid[b]) - 1,  # -1 = the world
            "pos": floats(m.body_pos[b]), "quat": floats(m.body_quat[b]),
            "mass": float(m.body_mass[b]), "ipos": floats(m.body_ipos[b]), "iquat": floats(m.body_iquat[b]),
            "inertia": floats(m.body_inertia[b]),
        })
    geoms = []
    for g in range(m.ngeom):
        geoms.append({
            "name": name(mujoco.mjtObj.mjOBJ_GEOM, g), "body": int(m.geom_bodyid[g]) - 1,
            "type": GEOM_TYPES[int(m.geom_type[g])], "size": floats(m.geom_size[g]),
            "pos": floats(m.geom_pos[g]), "quat": floats(m.geom_quat[g]),
            "contype": int(m.geom_contype[g]), "conaffinity": int(m.geom_conaffinity[g]),
            "friction": floats(m.geom_friction[g]), "margin": float(m.geom_margin[g]),
            "solref": floats(m.geom_solref[g]), "solimp": floats(m.geom_solimp[g]),
        })
    joints = []
    for j in range(m.njnt):
        d = int(m.jnt_dofadr[j])
        joints.append({
            "name": name(mujoco.mjtObj.mjOBJ_JOINT, j), "body": int(m.jnt_bodyid[j]) - 1,
            "type": JOINT_TYPES[int(m.jnt_type[j])], "qpos_adr": int(m.jnt_qposadr[j]), "dof_adr": d,
            "pos": floats(m.jnt_pos[j]), "axis": floats(m.jnt_axis[j]),
            "limited": bool(m.jnt_limited[j]), "range": floats(m.jnt_range[j]),
            "armature": float(m.dof_armature[d]), "damping": float(m.dof_damping[d]),
            "solref": floats(m.jnt_solref[j]), "solimp": floats(m.jnt_solimp[j]), "margin": float(m.jnt_margin[j]),
        })
    actuators = []
    for a in range(m.nu):
        actuators.append({
            "name": name(mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"motor_{a}",
            "joint": int(m.actuator_trnid[a, 0]), "gear": float(m.actuator_gear[a, 0]),
            "ctrlrange": floats(m.actuator_ctrlrange[a]),
        })
    return {
        "source": f"{WHEEL} {MEMBER}, compiled by mujoco {mujoco.__version__}; written by scripts/export_ant_model.py",
        "timestep": float(m.opt.timestep), "integrator": "RK4" if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 else int(m.opt.integrator),
        "gravity": floats(m.opt.gravity), "frame_skip": 5,
        "qpos0": floats(m.qpos0),
        "bodies": bodies, "geoms": geoms, "joints": joints, "actuators": actuators,
    }


if __name__ == "__main__":
    mujoco_export.main(__doc__, "export_ant_model.py", OUT, lambda: compact_json(export(load_model())))
