#!/usr/bin/env python3
"""AntMaze side by side with MuJoCo 3.1.4 running the original D4RL ant (d4rl==1.1) in the same maze.

1. Fidelity: every transition of a sisl AntMaze dataset replayed one step in MuJoCo from the recorded
   observation (which is the whole state: qpos[:15], qvel[:14]); the error of sisl's next torso position
   and joint angles, as median and 95th percentile. Also the passive standing height of both.
2. Speed: MuJoCo's C rollout loop and a Python gym-style loop on this model against sisl's
   `cargo bench --bench antmaze` env step, as ratios.
`--reference OUT.npz` instead writes MuJoCo transitions (from MuJoCo's own rollouts under random and
trot-like actions) for the envs crate's on-demand probe (`SISL_ANT_REFERENCE=OUT.npz cargo test --release
--lib antmaze -- --ignored --nocapture`), which tunes rapier's settings without a CLI build.

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python bench/antmaze_vs_mujoco.py [--quick]
"""
import argparse
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
import export_ant_model  # noqa: E402
import mujoco_speed  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FRAME_SKIP = 5
CELL, ORIGIN = 4.0, (1, 1)


def maze_xml():
    """ant.xml plus one wall box per layout cell, as d4rl/locomotion/maze_env.py builds them."""
    root = ET.fromstring(export_ant_model.ant_xml())
    world = root.find("worldbody")
    layout = (ROOT / "configs/antmaze/layout-10x10.txt").read_text().split()
    for i, row in enumerate(layout):
        for j, ch in enumerate(row):
            if ch == "#":
                ET.SubElement(world, "geom", name=f"block_{i}_{j}", type="box", contype="1", conaffinity="1",
                              pos=f"{(j - ORIGIN[1]) * CELL} {(i - ORIGIN[0]) * CELL} 1.0", size=f"{CELL / 2} {CELL / 2} 1.0")
    return ET.tostring(root, encoding="unicode")


def load():
    model = mujoco.MjModel.from_xml_string(maze_xml())
    return model, mujoco.MjData(model)


def step(model, data, action):
    """D4RL's NormalizedBoxEnv + AntEnv step: ctrl = 30·clip(a), 5 RK4 steps of 0.02 s."""
    data.ctrl[:] = 30.0 * np.clip(action, -1.0, 1.0)
    mujoco.mj_step(model, data, nstep=FRAME_SKIP)


def set_obs(model, data, obs):
    mujoco.mj_resetData(model, data)
    data.qpos[:] = obs[:15]
    data.qvel[:] = obs[15:29]
    mujoco.mj_forward(model, data)


def observation(data):
    return np.concatenate([data.qpos[:15], data.qvel[:14]])


def stand_height(model, data, seconds=5.0):
    mujoco.mj_resetData(model, data)
    data.qpos[:2] = 16.0, 16.0
    for _ in range(int(seconds / (FRAME_SKIP * model.opt.timestep))):
        step(model, data, np.zeros(8))
    return float(data.qpos[2]), data.qpos[7:15].copy()


# Trot-like PD actions (the shape of sisl's gait oracle), so the reference holds walking contacts too.
ACT_Q = [13, 14, 7, 8, 9, 10, 11, 12]
LEG = [(7, 8, np.pi / 4, 1), (9, 10, 3 * np.pi / 4, -1), (11, 12, 5 * np.pi / 4, -1), (13, 14, 7 * np.pi / 4, 1)]


def trot_action(data, t, direction, rng, noise):
    target = np.zeros(15)
    for k, (hip, ank, th, sign) in enumerate(LEG):
        ph = 2 * np.pi * t + (0 if k % 2 == 0 else np.pi)
        along = -np.dot(direction, [-np.sin(th), np.cos(th)])
        target[hip] = np.deg2rad(30) * along * np.cos(ph)
        target[ank] = sign * np.deg2rad(30 + 30 * max(0.0, -np.sin(ph)))
    a = np.array([3.0 * (target[q] - data.qpos[q]) - 0.1 * data.qvel[q - 1] for q in ACT_Q])
    return np.clip(a + noise * rng.normal(size=8), -1, 1)


def reference(model, data, episodes, length, rng):
    obs, act, nxt, touch = [], [], [], []
    for e in range(episodes):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = model.qpos0 + rng.uniform(-0.1, 0.1, model.nq)
        data.qpos[:2] += 16.0
        data.qpos[2] += 50.0 * (e % 4 == 3)  # every fourth episode falls freely: the multibody alone
        data.qvel[:] = rng.normal(0, 0.1, model.nv)
        mujoco.mj_normalizeQuat(model, data.qpos)
        mode = e % 3  # random, trot, noisy trot
        direction = rng.normal(size=2)
        direction /= np.linalg.norm(direction)
        for k in range(length):
            a = rng.uniform(-1, 1, 8) if mode == 0 else trot_action(data, 0.1 * k, direction, rng, 0.5 * (mode == 2))
            o = observation(data).astype(np.float32)
            set_obs(model, data, o.astype(np.float64))  # start both sides from the f32 state
            contact = data.ncon > 0
            step(model, data, a)
            obs.append(o)
            act.append(a.astype(np.float32))
            nxt.append(observation(data).astype(np.float32))
            touch.append(contact or data.ncon > 0)
    return np.array(obs), np.array(act), np.array(nxt), np.array(touch)


def speed(model, steps, rng):
    data = mujoco.MjData(model)
    data.qpos[:2] = 16.0, 16.0
    controls = 30.0 * rng.uniform(-1, 1, size=(1, steps * FRAME_SKIP, 8))
    c_loop = mujoco_speed.c_rollout_rate(model, data, controls, FRAME_SKIP)
    mujoco.mj_resetData(model, data)
    data.qpos[:2] = 16.0, 16.0
    n = steps // 5
    t = time.perf_counter()
    for k in range(n):
        step(model, data, controls[0, k * FRAME_SKIP] / 30.0)
        observation(data)
    return c_loop, n / (time.perf_counter() - t)


def replay(model, data, dataset, limit):
    d = np.load(dataset)
    obs, act, nxt = d["observations"][:limit], d["actions"][:limit], d["next_observations"][:limit]
    err_pos, err_joint = np.zeros(len(obs)), np.zeros(len(obs))
    for k in range(len(obs)):
        set_obs(model, data, obs[k].astype(np.float64))
        step(model, data, act[k])
        err_pos[k] = np.linalg.norm(data.qpos[:3] - nxt[k, :3])
        err_joint[k] = np.abs(data.qpos[7:15] - nxt[k, 7:15]).max()
    return err_pos, err_joint


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and transitions")
    ap.add_argument("--reference", type=Path, help="write MuJoCo transitions for the envs probe and stop")
    args = ap.parse_args()
    if mujoco.__version__ != "3.1.4":
        sys.exit(f"antmaze_vs_mujoco.py: needs mujoco==3.1.4, found {mujoco.__version__}")
    model, data = load()
    rng = np.random.default_rng(0)
    z, ankles = stand_height(model, data)
    print(f"MuJoCo {mujoco.__version__}, D4RL ant in the 10x10 maze: passive stand z {z:.3f}, joints {np.round(ankles, 3)}")
    if args.reference:
        obs, act, nxt, touch = reference(model, data, 12 if args.quick else 40, 100, rng)
        np.savez(args.reference, observations=obs, actions=act, next_observations=nxt, contact=touch.astype(np.float32))
        print(f"wrote {len(obs)} MuJoCo transitions to {args.reference}")
        return 0
    steps = 5_000 if args.quick else 20_000
    c_loop, py_loop = speed(model, steps, rng)
    mujoco_speed.report("antmaze", "env_step", "sisl AntMaze env step", "5 MuJoCo RK4 steps = 1 env step", c_loop, py_loop)
    with tempfile.TemporaryDirectory() as tmp:
        n = 5_000 if args.quick else 50_000
        path = Path(tmp) / "d.npz"
        subprocess.run([str(ROOT / "target/release/sisl"), "dataset", str(ROOT / "configs/antmaze.toml"), "--preset", "expert",
                        "--transitions", str(n), "--out", str(path)], check=True, stdout=subprocess.DEVNULL)
        err_pos, err_joint = replay(model, data, path, n)
    print(f"one-step replay of {len(err_pos):,} sisl transitions (oracle, σ = 0.1) in MuJoCo:")
    print(f"  torso position |Δ|       median {np.median(err_pos):.2e} m    p95 {np.percentile(err_pos, 95):.2e} m")
    print(f"  joint angles max |Δ|     median {np.median(err_joint):.2e} rad  p95 {np.percentile(err_joint, 95):.2e} rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
