"""The office expert on PyBullet: SISL's TableClean state machines run on the roboverse fork's own office env.

The reference for what sisl's office expert should reach (docs/office.md): it builds the fork's
`Widow250OfficeEnv` (`roboverse/envs/widow250_officeManyObjects.py`, 7 objects, tray, open box, drawer)
in sisl's layout (the drawer at (0.1, 0, -0.35), the tray at (0.26, -0.2, -0.39), the arm turned 180°),
and drives it with the same state machines sisl's `envs/src/office/expert.rs` ports (SISL's
`PickPlaceTarget2` and `DrawerClose2`, roboverse's `DrawerOpen`: xyz gain 4.5, angle gain 0.2 / 0.1,
pick height -0.31 + N(0, 0.01²)), with Gaussian noise σ on all 8 action entries as SISL's
`rollout_office` adds it. Tasks are `configs/office/offline-tasks.csv`; each episode is 300 steps at
most and counts as complete when all 8 subtasks are paid. Prints, per σ: complete, mean return, the
episodes where the script ran out, where the failing episodes stopped, and, for every close of the
gripper on an object, the end effector's height at the close and the lowest it reached in that step
(the fingertips are 5.6 cm below it).

Needs pybullet, numpy and gym (`scripts/python-env.sh pybullet gym`) and a checkout of
github.com/VentusYue/roboverse (`--roboverse DIR`). Example:
`office_expert_on_pybullet.py --roboverse DIR --seeds 4 --sigma 0.05 --out F.json`.
"""
import argparse
import collections
import csv
import json
import os
import random
import sys
import time

import numpy as np

OBJECTS = {"eraser1": "eraser", "shed1": "shed", "pepsi1": "pepsi_bottle", "gatorade": "gatorade",
           "eraser2": "eraser_2", "shed2": "shed_2", "pepsi2": "pepsi_bottle_2"}
ORGANISERS = {"tray": "tray", "container": "container", "drawer": "drawer_inside"}
HAND_DOWN = np.array([90.0, 0.0, 0.0])


class RanOut(Exception):
    """The script has no sub-policy left (or met a state its original raises on)."""


class Pick:
    """PickPlaceTarget2: over the object at the current height, down to (x, y, -0.34), close, lift toward
    the start pose until the object is above its lift height, to the drop point at z -0.15, open, lift."""

    def __init__(self, env, bullet, name, target, lift_height):
        self.env, self.bullet, self.name, self.done = env, bullet, name, False
        self.pick = np.array(bullet.get_object_position(env.objects[name])[0])
        self.pick[2] = -0.34
        if name == "shed":
            self.pick[0] += 0.01
        self.drop = np.array(env.get_target_position(target), dtype=float)
        self.drop[2] = -0.15
        self.lift_height, self.placing, self.closes = lift_height, False, []

    def act(self, ee, deg):
        obj = np.array(self.bullet.get_object_position(self.env.objects[self.name])[0])
        lifted = obj[2] > self.lift_height
        to_pick, to_drop = self.pick - ee, self.drop - ee
        angles = (HAND_DOWN - deg) * 0.2
        if self.placing:
            if abs(to_drop[2]) < 0.01:
                return np.r_[0, 0, to_drop[2] * 4.5, angles, 0]
            self.done = True
            return np.zeros(7)
        if np.linalg.norm(to_pick) > 0.02 and self.env.is_gripper_open:
            if np.linalg.norm(to_pick[:2]) > 0.02:
                return np.r_[to_pick[0] * 4.5, to_pick[1] * 4.5, 0, angles, 0]
            return np.r_[to_pick * 5.0, (HAND_DOWN - deg) * 0.3, 0]
        if self.env.is_gripper_open:
            self.closes.append({"object": self.name, "ee_z": float(ee[2]), "object_z": float(obj[2])})
            return np.r_[to_pick * 4.5, angles, -0.9]
        if self.closes and "ee_z_after" not in self.closes[-1]:
            self.closes[-1].update(ee_z_after=float(ee[2]), object_z_after=float(obj[2]))
        if not lifted:
            return np.r_[(np.array(self.env.ee_pos_init) - ee) * 4.5, angles, 0]
        if np.linalg.norm(to_drop[:2]) > 0.02:
            return np.r_[to_drop * 4.5, angles, 0]
        self.placing = True
        return np.r_[0, 0, 0, 0, 0, 0, 0.9]


class DrawerOpen:
    """roboverse's DrawerOpen: over the handle (+1 cm in x), down to within 6 cm, push +x until open, up.
    It and DrawerClose need only roboverse's drawer methods of the env (`office_vs_pybullet.py` runs
    them on its bare arm and drawer)."""

    def __init__(self, env):
        self.env, self.done = env, False

    def act(self, ee, deg):
        handle = np.array(self.env.get_drawer_handle_pos()) + [0.01, 0, 0]
        is_open = self.env.is_drawer_open()
        angles = (HAND_DOWN - deg) * 0.1
        if np.linalg.norm(handle[:2] - ee[:2]) > 0.03 and not is_open:
            d = (handle - ee) * 4.5
            return np.r_[d[0], d[1], 0, angles, 0]
        if np.linalg.norm(handle - ee) > 0.06 and not is_open:
            return np.r_[(handle - ee) * 4.5, angles, 0]
        if not is_open:
            return np.r_[1, 0, 0, 0, 0, 0, 0]
        if abs(ee[2] - 0.2) < 0.4:
            self.done = True
            return np.zeros(7)
        return np.r_[0, 0, 0.7, angles, 0]


class DrawerClose:
    """SISL's DrawerClose2: to the handle + (0.1, 0, 0.12), push toward the drawer with gain 3 until
    closed, back within 0.2 m of the start pose."""

    def __init__(self, env):
        self.env, self.done, self.pushing, self.closing = env, False, False, False

    def act(self, ee, deg):
        handle = np.array(self.env.get_drawer_handle_pos())
        drawer = np.array(self.env.get_drawer_pos("drawer"))
        push_from = handle + [0.1, 0, 0.12]
        ready = ee[0] > push_from[0] - 0.05 and abs(ee[1] - push_from[1]) < 0.1 and ee[2] < push_from[2] + 0.05
        closed = self.env.is_drawer_closed()
        if closed and not self.closing:
            raise RanOut("the drawer closed before DrawerClose2 began")
        if not closed and not self.pushing and not ready:
            return np.r_[(push_from - ee) * 4.5, 0, 0, 0, -0.7]
        if not closed:
            self.pushing = self.closing = True
            return np.r_[(drawer - ee) * 3.0, 0, 0, 0, 0.7]
        if np.linalg.norm(ee - np.array(self.env.ee_pos_init)) < 0.2:
            self.done = True
            return np.zeros(7)
        return np.r_[(np.array(self.env.ee_pos_init) - ee) * 4.5, 0, 0, 0, 0]


def load_tasks(path):
    with open(path) as f:
        rows = list(csv.reader(f))[1:]
    return [[(OBJECTS[c.split(":")[0]], ORGANISERS[c.split(":")[1]]) for c in row] for row in rows if row]


def episode(env, bullet, task, sigma, rng):
    env.task_object_names = [o for o, _ in task]
    env.object_targets = [t for _, t in task]
    env.reset()
    policies = []
    for name, target in task:
        pick = Pick(env, bullet, name, target, -0.31 + rng.normal(0, 0.01))
        policies += [DrawerOpen(env), pick, DrawerClose(env)] if target == "drawer_inside" else [pick]
    ret, ran_out, steps = 0.0, False, 0
    for steps in range(1, 301):
        ee, quat = bullet.get_link_state(env.robot_id, env.end_effector_index)
        ee, deg = np.array(ee), np.array(bullet.quat_to_deg(quat))
        try:
            policy = next((p for p in policies if not p.done), None)
            if policy is None:
                raise RanOut("no sub-policy left")
            a = policy.act(ee, deg)
        except RanOut:
            ran_out = True
            break
        a = np.clip(np.r_[a, 0] + (rng.normal(0, sigma, 8) if sigma > 0 else 0), -1, 1)
        _, reward, done, _ = env.step(a)
        ret += reward
        if done:
            break
    closes = [c for p in policies if isinstance(p, Pick) for c in p.closes]
    stuck = type(next((p for p in policies if not p.done), None)).__name__ if ret < 8 else None
    return {"return": ret, "steps": steps, "ran_out": ran_out, "stuck": stuck, "closes": closes}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roboverse", required=True, help="a checkout of github.com/VentusYue/roboverse")
    ap.add_argument("--tasks", default=os.path.join(os.path.dirname(__file__), "../configs/office/offline-tasks.csv"))
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--sigma", type=float, nargs="+", default=[0.05])
    ap.add_argument("--limit", type=int, default=None, help="only the first N tasks")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if not os.path.isdir(os.path.join(args.roboverse, "roboverse", "envs")):
        sys.exit(f"--roboverse {args.roboverse}: not a checkout of the roboverse fork (no roboverse/envs)")
    sys.path.insert(0, args.roboverse)
    import roboverse.bullet as bullet
    from roboverse.envs.widow250_officeManyObjects import Widow250OfficeEnv
    tasks = load_tasks(args.tasks)[: args.limit]
    env = Widow250OfficeEnv(reward_type="pick_place", control_mode="discrete_gripper", observation_mode="noimage",
                            random_shuffle_object=False, random_shuffle_target=False, drawer_pos=(0.1, 0.0, -0.35),
                            tray_position=(0.26, -0.2, -0.39), base_orientation=(0, 0, -180))
    report = {}
    for sigma in args.sigma:
        rows, start = [], time.perf_counter()
        for t, task in enumerate(tasks):
            for seed in range(args.seeds):
                random.seed(1000 * t + seed)
                np.random.seed(1000 * t + seed)
                r = episode(env, bullet, task, sigma, np.random.default_rng(1000 * t + seed))
                r.update(task=t, seed=seed)
                rows.append(r)
        n = len(rows)
        complete = sum(r["return"] >= 8 for r in rows)
        steps = sum(r["steps"] for r in rows)
        print(f"σ {sigma}: complete {complete}/{n} ({100 * complete / n:.0f} %), mean return "
              f"{np.mean([r['return'] for r in rows]):.2f}, ran out {sum(r['ran_out'] for r in rows)}, mean length "
              f"{steps / n:.0f}, {steps / (time.perf_counter() - start):.0f} env steps/s")
        print("  failing episodes stopped in:", dict(collections.Counter(r["stuck"] for r in rows if r["stuck"])))
        closes = [c for r in rows for c in r["closes"]]
        if closes:
            z = np.array([c["ee_z"] for c in closes])
            after = np.array([c.get("ee_z_after", np.nan) for c in closes])
            print(f"  {len(closes)} closes on an object: ee z at the close median {np.median(z):.4f}, "
                  f"5–95 % {np.percentile(z, 5):.4f} … {np.percentile(z, 95):.4f}; after it median "
                  f"{np.nanmedian(after):.4f}, 5–95 % {np.nanpercentile(after, 5):.4f} … {np.nanpercentile(after, 95):.4f}")
            per = collections.defaultdict(lambda: [0, 0])
            for r in rows:
                for c in r["closes"]:
                    per[c["object"]][0] += 1
                # A pick counts as failed where the episode stopped in it.
                if r["stuck"] == "Pick" and r["closes"]:
                    per[r["closes"][-1]["object"]][1] += 1
            print("  closes / episodes that stopped in that pick, per object:", {k: tuple(v) for k, v in per.items()})
        report[str(sigma)] = rows
    if args.out:
        with open(args.out, "w") as f:
            json.dump(report, f)


if __name__ == "__main__":
    main()
