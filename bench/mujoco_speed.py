"""What the MuJoCo comparison scripts share for speed: timing MuJoCo's C rollout from a state, and running sisl's criterion bench beside it with the ratios printed."""
import time

import mujoco
import mujoco.rollout
import numpy as np

import criterion_bench


def c_rollout_rate(model, data, controls, frame_skip):
    """Env steps/s of MuJoCo's C rollout from `data`'s state under `controls` (1, substeps, nu), after
    a short warm-up rollout."""
    state = np.zeros((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(model, data, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.rollout.rollout(model, data, state, controls[:, :20 * frame_skip])
    t = time.perf_counter()
    mujoco.rollout.rollout(model, data, state, controls)
    return controls.shape[1] / frame_skip / (time.perf_counter() - t)


def report(bench, name, label, unit, c_loop, py_loop):
    """Runs `cargo bench --bench BENCH` for `BENCH/NAME` on one thread and prints sisl's rate beside MuJoCo's two."""
    criterion_bench.run(bench, 4, threads=1, warm_up_s=1, only=f"{bench}/{name}")
    ours = 1e9 / criterion_bench.mean_ns(bench, name)
    print(f"speed, one thread, env steps/s ({unit})")
    print(f"  MuJoCo C rollout loop     {c_loop:>10,.0f}")
    print(f"  MuJoCo Python loop        {py_loop:>10,.0f}")
    print(f"  {label:<25} {ours:>10,.0f}   = {ours / c_loop:.2f}x the C loop, {ours / py_loop:.2f}x the Python loop")
    return ours
