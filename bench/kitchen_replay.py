#!/usr/bin/env python3
"""Steps D4RL's kitchen in MuJoCo 3.1.4 from each state of a recorded sisl episode, with the recorded servo targets, against sisl's next state.

The record is what the envs crate's oracle tests write with `SISL_KITCHEN_RECORD=F.jsonl` (the last episode
they ran, one JSON row per step: the true `qpos`, `qvel` before it, the servo targets `ctrl`, sisl's `next_qpos`). Per step it prints
the largest arm-joint difference, the fingers and the DoFs named with `--dof` in both engines, and the
robot's contacts in MuJoCo — how the two differ where the robot touches something (the one-step probe of
`kitchen_vs_mujoco.py --reference` covers free motion only).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null
    SISL_KITCHEN_RECORD=/tmp/light.jsonl SISL_KITCHEN_SUBTASK="light switch" \\
        target/release/deps/sisl_envs-… kitchen::oracle_tests::the_oracle --nocapture --test-threads 1
    .venv/bin/python bench/kitchen_replay.py /tmp/light.jsonl --from 15 --to 40 --dof 17
"""
import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from kitchen_vs_mujoco import load, robot_geoms  # noqa: E402

FRAME_SKIP = 40


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("record", type=Path, help="a SISL_KITCHEN_RECORD file")
    ap.add_argument("--from", dest="start", type=int, default=0, help="first step to replay")
    ap.add_argument("--to", type=int, default=280, help="last step to replay")
    ap.add_argument("--dof", type=int, action="append", default=[], help="a qpos index to print (repeatable)")
    args = ap.parse_args()
    try:
        rows = [json.loads(line) for line in args.record.read_text().splitlines() if line.strip()]
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"kitchen_replay: {args.record}: {e}")
    m = load()
    d = mujoco.MjData(m)
    robot = robot_geoms(m)
    for r in rows:
        if not args.start <= r["t"] <= args.to:
            continue
        d.qpos[:] = r["qpos"]
        d.qvel[:] = r["qvel"]
        d.ctrl[:] = r["ctrl"]
        mujoco.mj_forward(m, d)
        for _ in range(FRAME_SKIP):
            mujoco.mj_step(m, d)
        ours = np.array(r["next_qpos"])
        arm = np.abs(ours[:7] - d.qpos[:7]).max()
        dofs = " ".join(f"q{k} {ours[k]:+.3f}/{d.qpos[k]:+.3f}" for k in args.dof)
        touching = sorted({mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "?"
                           for c in d.contact[:d.ncon] for g in (c.geom1, c.geom2)
                           if (c.geom1 in robot) != (c.geom2 in robot) and g not in robot})
        print(f"t {r['t']:>3}  arm |Δ| {arm:.4f}  fingers sisl {ours[7]:+.4f} {ours[8]:+.4f} "
              f"mujoco {d.qpos[7]:+.4f} {d.qpos[8]:+.4f}  {dofs}  robot touches {touching}")


if __name__ == "__main__":
    main()
