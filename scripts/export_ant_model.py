#!/usr/bin/env python3
"""Exports the compiled D4RL ant (d4rl==1.1, MuJoCo 3.1.4) to configs/antmaze/ant-model.json.

Every constant of sisl's AntMaze body comes from this file: body frames in their parent, masses and
principal inertias, geoms in their body, hinge axes, ranges, armature and damping, actuator order and
gears, contact margin, friction and solver settings, the option block and qpos0. Nothing is typed by hand
(the XML writes degrees and the compiler turns them into radians and normalised quaternions).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python scripts/export_ant_model.py [--check]

`--check` compares the committed JSON with a fresh export and exits 1 on any difference.
"""
import argparse
import json
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "configs" / "antmaze" / "ant-model.json"
WHEEL = "d4rl==1.1"
MEMBER = "d4rl/locomotion/assets/ant.xml"


def ant_xml():
    """The ant's MJCF text out of the d4rl wheel (downloaded once into .venv/wheels)."""
    cache = ROOT / ".venv" / "wheels"
    wheels = sorted(cache.glob("d4rl-1.1-*.whl"))
    if not wheels:
        subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "-d", str(cache), WHEEL], check=True)
        wheels = sorted(cache.glob("d4rl-1.1-*.whl"))
    with zipfile.ZipFile(wheels[0]) as z:
        return z.read(MEMBER).decode()


def load_model():
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "ant.xml"
        path.write_text(ant_xml())
        return mujoco.MjModel.from_xml_path(str(path))


def floats(a):
    return [float(x) for x in np.asarray(a).ravel()]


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


def compact_json(value):
    """JSON with one entry per line and each number list on one line (diffs stay readable)."""
    text = json.dumps(value, indent=1)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text)
    return text + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with the committed file instead of writing it")
    args = p.parse_args()
    if mujoco.__version__ != "3.1.4":
        sys.exit(f"export_ant_model.py: needs mujoco==3.1.4, found {mujoco.__version__}")
    text = compact_json(export(load_model()))
    if args.check:
        same = OUT.exists() and OUT.read_text() == text
        print(f"{OUT.relative_to(ROOT)}: {'matches' if same else 'DIFFERS from'} the compiled model")
        sys.exit(0 if same else 1)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
