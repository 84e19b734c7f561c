#!/usr/bin/env python3
"""Maze2D side by side with MuJoCo running D4RL's point-mass model on the same layout.

1. Speed: MuJoCo's C rollout loop (mujoco.rollout) and a Python gym-style loop (D4RL's step:
   clip action, clip velocity, mj_step) against sisl's `cargo bench` env step, as ratios.
2. Fidelity: every transition of a sisl dataset replayed one step in MuJoCo from the recorded
   observation; the error of sisl's next observation, apart for steps near and away from walls.

    scripts/python-env.sh mujoco >/dev/null && .venv/bin/python bench/maze2d_vs_mujoco.py [--quick]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import criterion_bench
import mujoco
import mujoco.rollout
import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def d4rl_xml(layout):
    """D4RL's `point_maze()` model (d4rl/pointmaze/maze_model.py) for a layout string."""
    walls = []
    for i, row in enumerate(layout):
        for j, ch in enumerate(row):
            if ch == "#":
                walls.append(f'<geom conaffinity="1" type="box" name="wall_{i}_{j}" pos="{i + 1} {j + 1} 0" size="0.5 0.5 0.2"/>')
    return f"""<mujoco model="point_maze">
  <compiler inertiafromgeom="true" angle="radian"/>
  <option timestep="0.01" gravity="0 0 0" iterations="20" integrator="Euler"/>
  <default>
    <joint damping="1" limited="false"/>
    <geom friction=".5 .1 .1" density="1000" margin="0.002" condim="1" contype="2" conaffinity="1"/>
  </default>
  <worldbody>
    <body name="particle" pos="1.2 1.2 0">
      <geom name="particle_geom" type="sphere" size="0.1" contype="1"/>
      <joint name="ball_x" type="slide" pos="0 0 0" axis="1 0 0"/>
      <joint name="ball_y" type="slide" pos="0 0 0" axis="0 1 0"/>
    </body>
    {chr(10).join(walls)}
  </worldbody>
  <actuator>
    <motor joint="ball_x" ctrlrange="-1.0 1.0" ctrllimited="true" gear="100"/>
    <motor joint="ball_y" ctrlrange="-1.0 1.0" ctrllimited="true" gear="100"/>
  </actuator>
</mujoco>"""


def d4rl_step(model, data, action):
    """D4RL MazeEnv.step physics: clip the action and the velocity, one mj_step."""
    data.ctrl[:] = np.clip(action, -1.0, 1.0)
    data.qvel[:] = np.clip(data.qvel, -5.0, 5.0)
    mujoco.mj_step(model, data)


def speed(model, steps, rng):
    data = mujoco.MjData(model)
    start = np.array([10.0, 10.0])
    controls = rng.uniform(-1, 1, size=(1, steps, 2))
    data.qpos[:] = start
    state = np.zeros((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(model, data, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.rollout.rollout(model, data, state, controls[:, :100])  # warm-up
    t = time.perf_counter()
    mujoco.rollout.rollout(model, data, state, controls)
    c_loop = steps / (time.perf_counter() - t)
    data = mujoco.MjData(model)
    data.qpos[:] = start
    n = steps // 10
    t = time.perf_counter()
    for k in range(n):
        d4rl_step(model, data, controls[0, k])
        obs = np.concatenate([data.qpos, data.qvel]).ravel()
    py_loop = n / (time.perf_counter() - t)
    del obs
    return c_loop, py_loop


def sisl_step_rate():
    """Runs the criterion benchmark and reads its mean time per env step."""
    criterion_bench.run("maze2d", 4, warm_up_s=1, only="maze2d/env_step")
    return 1e9 / criterion_bench.mean_ns("maze2d", "env_step")


def fidelity(model, dataset, limit):
    d = np.load(dataset)
    obs, act, nxt = d["observations"][:limit], d["actions"][:limit], d["next_observations"][:limit]
    data = mujoco.MjData(model)
    err = np.zeros((len(obs), 2))
    for k in range(len(obs)):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = obs[k, :2]
        data.qvel[:] = obs[k, 2:]
        d4rl_step(model, data, act[k])
        err[k] = np.abs(data.qpos - nxt[k, :2]).max(), np.abs(data.qvel - nxt[k, 2:]).max()
    return obs, err


def wall_gap(layout, pos):
    cells = np.array([(i, j) for i, row in enumerate(layout) for j, ch in enumerate(row) if ch == "#"], float) - 0.2
    d = np.abs(pos[:, None, :] - cells[None, :, :]) - 0.5
    outside = np.sqrt((np.maximum(d, 0) ** 2).sum(-1)) + np.minimum(d.max(-1), 0)
    return outside.min(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and transitions")
    args = ap.parse_args()
    layout = (ROOT / "configs/maze2d/layout-20x20.txt").read_text().split()
    model = mujoco.MjModel.from_xml_string(d4rl_xml(layout))
    rng = np.random.default_rng(0)
    steps = 100_000 if args.quick else 1_000_000
    os.environ.setdefault("RAYON_NUM_THREADS", "1")
    c_loop, py_loop = speed(model, steps, rng)
    ours = sisl_step_rate()
    print(f"MuJoCo {mujoco.__version__}, D4RL point mass, this layout, one thread")
    print(f"  MuJoCo C rollout loop     {c_loop:>12,.0f} steps/s")
    print(f"  MuJoCo Python gym loop    {py_loop:>12,.0f} steps/s")
    print(f"  sisl Maze2D env step      {ours:>12,.0f} steps/s   = {ours / c_loop:.2f}x the C loop, {ours / py_loop:.1f}x the Python loop")

    with tempfile.TemporaryDirectory() as tmp:
        n = 20_000 if args.quick else 100_000
        path = Path(tmp) / "d.npz"
        subprocess.run([str(ROOT / "target/release/sisl"), "dataset", str(ROOT / "configs/maze2d.toml"), "--preset", "1.5",
                        "--transitions", str(n), "--out", str(path)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        obs, err = fidelity(model, path, n)
    gap = wall_gap(layout, obs[:, :2])
    free = gap > 0.1 + 0.06 + 0.002  # radius + one step at top speed + MuJoCo's margin
    print(f"One-step replay of {len(err):,} sisl transitions (σ = 1.5) in MuJoCo: |Δ position|, |Δ velocity| (max over axes)")
    for name, mask in [("away from walls", free), ("near walls", ~free)]:
        if mask.any():
            e = err[mask]
            print(f"  {name:<15} {mask.sum():>7,} steps: position median {np.median(e[:, 0]):.1e} p99 {np.percentile(e[:, 0], 99):.1e}"
                  f" max {e[:, 0].max():.1e}; velocity median {np.median(e[:, 1]):.1e} p99 {np.percentile(e[:, 1], 99):.1e} max {e[:, 1].max():.1e}")


if __name__ == "__main__":
    sys.exit(main())
