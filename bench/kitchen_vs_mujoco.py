#!/usr/bin/env python3
"""The Franka arm of D4RL's kitchen in MuJoCo 3.1.4 (d4rl==1.1), for sisl's rapier arm to be measured against.

`--reference OUT.npz` writes MuJoCo's own transitions of the arm — from the env's reset pose, under servo
targets `clip(q + 0.16·a, pos_bound)` (the env's "velocity" action without its observation noise) for
random actions at three scales, 40 × 2 ms per step — with a flag for the steps in which a robot geom
touched anything. The envs crate's on-demand probe steps sisl's arm from each recorded state with the
recorded targets (`SISL_KITCHEN_REFERENCE=OUT.npz … sisl_envs-… arm_one_step --ignored --nocapture`).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python bench/kitchen_vs_mujoco.py --reference F.npz
"""
import argparse
import json
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
import export_kitchen_model as kitchen  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ROBOT = 9


def load():
    with tempfile.TemporaryDirectory() as tmp:
        base = kitchen.extract(tmp)
        return mujoco.MjModel.from_xml_path(str(base / kitchen.MODEL))


def robot_geoms(m):
    robot_bodies = {int(m.jnt_bodyid[j]) for j in range(ROBOT)}
    return {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in robot_bodies}


def reference(m, episodes, length, rng):
    exported = json.loads((ROOT / "configs/kitchen/kitchen-model.json").read_text())
    init, bounds = np.array(exported["init_qpos"]), np.array(exported["servo_target_bounds"])
    d = mujoco.MjData(m)
    robot = robot_geoms(m)
    rows = {"qpos": [], "qvel": [], "ctrl": [], "next_qpos": [], "next_qvel": [], "contact": []}
    for e in range(episodes):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = init
        mujoco.mj_forward(m, d)
        scale = [0.2, 0.5, 1.0][e % 3]
        for _ in range(length):
            q, v = d.qpos[:ROBOT].copy(), d.qvel[:ROBOT].copy()
            a = scale * rng.uniform(-1, 1, ROBOT)
            ctrl = np.clip(q + 0.16 * a, bounds[:, 0], bounds[:, 1])
            d.ctrl[:] = ctrl
            touched = False
            for _ in range(kitchen.FRAME_SKIP):
                mujoco.mj_step(m, d)
                touched |= any(int(c.geom1) in robot or int(c.geom2) in robot for c in d.contact[:d.ncon])
            for k, x in zip(rows, [q, v, ctrl, d.qpos[:ROBOT].copy(), d.qvel[:ROBOT].copy(), float(touched)]):
                rows[k].append(x)
    return {k: np.asarray(v, dtype=np.float32) for k, v in rows.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, required=True, help="write MuJoCo arm transitions to this .npz")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--length", type=int, default=20)
    args = ap.parse_args()
    if mujoco.__version__ != "3.1.4":
        sys.exit(f"kitchen_vs_mujoco.py: needs mujoco==3.1.4 (MuJoCo 4 rejects the kitchen XML), found {mujoco.__version__}")
    m = load()
    print("ctrllimited", m.actuator_ctrllimited.tolist())
    ref = reference(m, args.episodes, args.length, np.random.default_rng(0))
    np.savez(args.reference, **ref)
    print(f"wrote {len(ref['qpos'])} MuJoCo arm transitions to {args.reference} ({int(ref['contact'].sum())} with robot contacts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
