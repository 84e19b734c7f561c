#!/usr/bin/env python3
"""D4RL's Franka Kitchen in MuJoCo 3.1.4 (d4rl==1.1), for sisl's rapier kitchen to be measured against.

`--reference OUT.npz` writes MuJoCo's own transitions of the whole kitchen (qpos 30, qvel 29) from the
env's reset state, 40 × 2 ms per step: half the episodes under servo targets `clip(q + 0.16·a, pos_bound)`
(the env's "velocity" action without its observation noise) for random actions at three scales, half
with the arm holding and every object DoF set moving — with a flag for the steps in which a robot geom
touched anything. Without it: speed, MuJoCo's C rollout and a Python loop on this model against sisl's
`cargo bench --bench kitchen`, as ratios. The envs crate's on-demand probe steps sisl's arm from each recorded state with the
recorded targets (`SISL_KITCHEN_REFERENCE=OUT.npz … sisl_envs-… one_step --ignored --nocapture`).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python bench/kitchen_vs_mujoco.py [--quick | --reference F.npz]
"""
import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import export_kitchen_model as kitchen  # noqa: E402
import mujoco_speed  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ROBOT = 9
# The reset pose, servo bounds and noise amplitudes sisl reads, from the committed export.
EXPORTED = json.loads((ROOT / "configs/kitchen/kitchen-model.json").read_text())


def load():
    with tempfile.TemporaryDirectory() as tmp:
        base = kitchen.extract(tmp)
        return mujoco.MjModel.from_xml_path(str(base / kitchen.MODEL))


def robot_geoms(m):
    robot_bodies = {int(m.jnt_bodyid[j]) for j in range(ROBOT)}
    return {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in robot_bodies}


def object_velocities(m, rng):
    """Random rates for the object DoFs (hinges up to 2 rad/s, slides 0.2 m/s), the coupled ones following."""
    v = np.zeros(m.nv)
    for j in range(ROBOT, m.njnt):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            v[m.jnt_dofadr[j]] = rng.uniform(-2, 2)
        elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            v[m.jnt_dofadr[j]] = rng.uniform(-0.2, 0.2)
    for e in range(m.neq):
        if m.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT:
            a, b = m.jnt_dofadr[m.eq_obj1id[e]], m.jnt_dofadr[m.eq_obj2id[e]]
            v[b] = v[a] / m.eq_data[e][1]
    return v


def reference(m, episodes, length, rng):
    """Episodes from the reset state: under random arm actions (kind 0), or with the arm holding and
    the objects set moving (kind 1). Each row: the state, the servo targets, the next state."""
    init, bounds = np.array(EXPORTED["init_qpos"]), np.array(EXPORTED["servo_target_bounds"])
    d = mujoco.MjData(m)
    robot = robot_geoms(m)
    rows = {k: [] for k in ["qpos", "qvel", "ctrl", "next_qpos", "next_qvel", "contact", "kind"]}
    for e in range(episodes):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = init
        kind = e % 2
        if kind == 1:
            d.qvel[:] = object_velocities(m, rng)
        mujoco.mj_forward(m, d)
        scale = [0.2, 0.5, 1.0][(e // 2) % 3]
        for _ in range(length):
            q, v = d.qpos.copy(), d.qvel.copy()
            a = scale * rng.uniform(-1, 1, ROBOT) if kind == 0 else np.zeros(ROBOT)
            ctrl = np.clip(q[:ROBOT] + 0.16 * a, bounds[:, 0], bounds[:, 1])
            d.ctrl[:] = ctrl
            touched = False
            for _ in range(kitchen.FRAME_SKIP):
                mujoco.mj_step(m, d)
                touched |= any(int(c.geom1) in robot or int(c.geom2) in robot for c in d.contact[:d.ncon])
            for k, x in zip(rows, [q, v, ctrl, d.qpos.copy(), d.qvel.copy(), float(touched), float(kind)]):
                rows[k].append(x)
    return {k: np.asarray(v, dtype=np.float32) for k, v in rows.items()}


def speed(m, steps, rng):
    """Env steps/s (40 substeps each) of MuJoCo's C rollout and of a Python mj_step loop, the arm under
    random servo targets near its reset pose."""
    init = np.array(EXPORTED["init_qpos"])
    d = mujoco.MjData(m)
    d.qpos[:] = init
    mujoco.mj_forward(m, d)
    ctrl = init[:ROBOT] + 0.05 * rng.uniform(-1, 1, size=(1, steps * kitchen.FRAME_SKIP, ROBOT))
    c_loop = mujoco_speed.c_rollout_rate(m, d, ctrl, kitchen.FRAME_SKIP)
    n = steps // 4
    t = time.perf_counter()
    for k in range(n):
        d.ctrl[:] = ctrl[0, k * kitchen.FRAME_SKIP]
        for _ in range(kitchen.FRAME_SKIP):
            mujoco.mj_step(m, d)
    return c_loop, n / (time.perf_counter() - t)


def zero_action_sag(m, episodes, steps, rng):
    """D4RL's env under zero actions: noisy observation (uniform, the exported amplitudes), servo target
    = observed q + 0 (clipped to pos_bound), 40 substeps. Mean end-effector displacement and largest
    arm-joint drift after `steps` steps, over `episodes` noise draws."""
    init, bounds, amp = (np.array(EXPORTED[k]) for k in ("init_qpos", "servo_target_bounds", "obs_noise_amplitude"))
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
    moved, drift = [], []
    for _ in range(episodes):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = init
        mujoco.mj_forward(m, d)
        start = d.site_xpos[site].copy()
        obs = d.qpos[:30] + amp * rng.uniform(-1, 1, 30)
        for _ in range(steps):
            d.ctrl[:] = np.clip(obs[:ROBOT], bounds[:, 0], bounds[:, 1])
            for _ in range(kitchen.FRAME_SKIP):
                mujoco.mj_step(m, d)
            obs = d.qpos[:30] + amp * rng.uniform(-1, 1, 30)
        moved.append(np.linalg.norm(d.site_xpos[site] - start))
        drift.append(np.abs(d.qpos[:7] - init[:7]).max())
    return float(np.mean(moved)), float(np.mean(drift))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, help="write MuJoCo transitions to this .npz and stop")
    ap.add_argument("--quick", action="store_true", help="a shorter speed run")
    ap.add_argument("--sag", action="store_true", help="the env under zero actions: how far the arm sags")
    ap.add_argument("--episodes", type=int, default=36)
    ap.add_argument("--length", type=int, default=20)
    args = ap.parse_args()
    if mujoco.__version__ != "3.1.4":
        sys.exit(f"kitchen_vs_mujoco.py: needs mujoco==3.1.4 (MuJoCo 4 rejects the kitchen XML), found {mujoco.__version__}")
    m = load()
    rng = np.random.default_rng(0)
    if args.sag:
        moved, drift = zero_action_sag(m, 20, 20, rng)
        print(f"MuJoCo, zero action for 20 steps (20 noise draws): end effector moved {moved * 100:.1f} cm, arm joints drifted {drift:.3f} rad (means)")
        return 0
    if args.reference:
        ref = reference(m, args.episodes, args.length, rng)
        np.savez(args.reference, **ref)
        print(f"wrote {len(ref['qpos'])} MuJoCo transitions to {args.reference} ({int(ref['contact'].sum())} with robot contacts)")
        return 0
    c_loop, py_loop = speed(m, 400 if args.quick else 2000, rng)
    mujoco_speed.report("kitchen", "sim_step", "sisl kitchen physics", "40 substeps of 2 ms each", c_loop, py_loop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
