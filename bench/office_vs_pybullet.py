"""Roboverse's office arm on PyBullet, the reference sisl's office is calibrated against (docs/office.md).

Loads the WidowX-250s and the drawer from a checkout of the roboverse fork SkiLD points to
(github.com/VentusYue/roboverse @ b42b8ed: `--roboverse DIR`), steps them exactly as roboverse's
`Widow250Env.step` and `bullet.apply_action_ik` do (IK with 100 iterations, position control with
force 5 and gain 0.03, 10 steps of 1/240 s, 75 on a gripper toggle), and writes, per scripted action
sequence, the end effector's position after every step; then runs roboverse's `DrawerOpen` script and
writes the end effector and the drawer's opened fraction per step, and the same for SISL's
`DrawerClose2` after it. Needs `pybullet` and `numpy`
(`scripts/python-env.sh pybullet`).

Usage: office_vs_pybullet.py --roboverse DIR --out F.json; then
`SISL_OFFICE_REFERENCE=F.json <sisl_envs test binary> office::tests::against_pybullet --ignored --nocapture`.
"""
import argparse
import json
import os
import time

import numpy as np
import pybullet as p

from office_expert_on_pybullet import DrawerClose, DrawerOpen, RanOut

RESET = [1.57, -0.6, -0.6, 0, -1.57, 0., 0., 0.036, -0.036]
RESET_IDX = [0, 1, 2, 3, 4, 5, 7, 10, 11]
LOWER = [-3.14, -1.6, -1.60, -3.14, -2.14, -3.14, -3.14, 0.015, -0.037]
UPPER = [3.14, 1.6, 2.14, 3.14, 1.74, 3.14, 3.14, 0.037, -0.015]
EE_LOW, EE_HIGH = np.array([.2, -.3, -.34]), np.array([1.2, .5, -0.1])
EE = 8
# The action sequences (8-D, repeated for `steps`), the same as the Rust side's.
SEQUENCES = [
    ("x -0.5", [-0.5, 0, 0, 0, 0, 0, 0, 0], 25),
    ("y +0.5", [0, 0.5, 0, 0, 0, 0, 0, 0], 25),
    ("z -0.5", [0, 0, -0.5, 0, 0, 0, 0, 0], 25),
    ("xyz 1", [1, -1, 1, 0, 0, 0, 0, 0], 25),
    ("close", [0, 0, 0, 0, 0, 0, -1, 0], 3),
]


class Office:
    def __init__(self, root):
        p.resetSimulation()
        p.setPhysicsEngineParameter(numSolverIterations=150)
        p.setTimeStep(1. / 240)
        p.setGravity(0, 0, -10)
        assets = os.path.join(root, "roboverse", "assets")
        self.robot = p.loadURDF(os.path.join(assets, "interbotix_descriptions/urdf/wx250s.urdf"),
                                basePosition=[0.6, 0, -0.4], baseOrientation=p.getQuaternionFromEuler(np.radians([0, 0, -180])))
        for i, v in zip(RESET_IDX, RESET):
            p.resetJointState(self.robot, i, v)
        self.movable = [j for j in range(p.getNumJoints(self.robot)) if p.getJointInfo(self.robot, j)[2] != p.JOINT_FIXED]
        self.drawer = p.loadURDF(os.path.join(assets, "bullet-objects/drawer/drawer_tableclean.urdf"),
                                 basePosition=[0.1, 0, -0.35], baseOrientation=[0, 0, 0.707107, 0.707107], globalScaling=0.1)
        names = [p.getJointInfo(self.drawer, j)[1].decode() for j in range(p.getNumJoints(self.drawer))]
        self.slide = names.index("base_frame_joint")
        self.handle = [p.getJointInfo(self.drawer, j)[12].decode() for j in range(p.getNumJoints(self.drawer))].index("handle_r")
        self.closed_x = p.getLinkState(self.drawer, self.slide)[0][0]
        # roboverse's slide_drawer leaves a velocity motor holding the joint with force 5.
        p.setJointMotorControl2(self.drawer, self.slide, p.VELOCITY_CONTROL, targetVelocity=0, force=5)
        for _ in range(50):
            p.stepSimulation()
        self.open = True

    def ee(self):
        pos, quat = p.getLinkState(self.robot, EE)[:2]
        return np.array(pos), quat

    def opening(self):
        return (p.getLinkState(self.drawer, self.slide)[0][0] - self.closed_x) / 0.125

    # roboverse's names for the drawer's state, which the policies in office_expert_on_pybullet.py read.
    def get_drawer_handle_pos(self):
        return np.array(p.getLinkState(self.drawer, self.handle)[0])

    def get_drawer_pos(self, _name="drawer"):
        return np.array(p.getLinkState(self.drawer, self.slide)[0])

    def is_drawer_open(self):
        return self.opening() > 0.75

    def is_drawer_closed(self):
        return self.opening() < 0.4

    def step(self, a):
        a = np.clip(np.asarray(a, dtype=float), -1, 1)
        pos, quat = self.ee()
        target = np.clip(pos + 0.2 * a[:3], EE_LOW, EE_HIGH)
        deg = np.degrees(p.getEulerFromQuaternion(quat)) + 20.0 * a[3:6]
        tquat = p.getQuaternionFromEuler(np.radians(deg))
        steps = 10
        if a[6] > 0.5 and not self.open:
            steps, self.open = 75, True
        elif a[6] < -0.5 and self.open:
            steps, self.open = 75, False
        grip = [0.036, -0.036] if self.open else [0.015, -0.015]
        q = p.calculateInverseKinematics(self.robot, EE, target, tquat, lowerLimits=LOWER, upperLimits=UPPER,
                                         jointRanges=[u - l for u, l in zip(UPPER, LOWER)], restPoses=RESET,
                                         jointDamping=[0.001] * len(self.movable), solver=0, maxNumIterations=100,
                                         residualThreshold=.01)
        p.setJointMotorControlArray(self.robot, self.movable, p.POSITION_CONTROL, targetPositions=q,
                                    forces=[5] * len(self.movable), positionGains=[0.03] * len(self.movable))
        for k, g in zip(self.movable[-2:], grip):
            p.setJointMotorControl2(self.robot, k, p.POSITION_CONTROL, targetPosition=g, force=500, positionGain=0.03)
        for _ in range(steps):
            p.stepSimulation()


def drawer_open(env, steps):
    """roboverse's DrawerOpen (TableClean's xyz gain 4.5, angle gain 0.1), until its done."""
    rows, policy = [], DrawerOpen(env)
    for t in range(steps):
        pos, quat = env.ee()
        a = policy.act(pos, np.degrees(p.getEulerFromQuaternion(quat)))
        if policy.done:
            break
        env.step(np.r_[a, 0])
        rows.append([float(x) for x in env.ee()[0]] + [env.opening()])
    return rows


def drawer_close(env, steps, ee_init):
    """SISL's DrawerClose2 (xyz gain 4.5, push gain 3), from wherever DrawerOpen left the arm."""
    env.ee_pos_init = ee_init
    rows, policy = [], DrawerClose(env)
    for t in range(steps):
        pos, _ = env.ee()
        try:
            a = policy.act(pos, None)
        except RanOut:
            break
        if policy.done:
            break
        env.step(np.r_[a, 0])
        rows.append([float(x) for x in env.ee()[0]] + [env.opening()])
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roboverse", required=True, help="a checkout of github.com/VentusYue/roboverse")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    p.connect(p.DIRECT)
    out = {"sequences": [], "drawer_open": None}
    for name, action, steps in SEQUENCES:
        env = Office(args.roboverse)
        path = [[float(x) for x in env.ee()[0]]]
        for _ in range(steps):
            env.step(action)
            path.append([float(x) for x in env.ee()[0]])
        out["sequences"].append({"name": name, "action": action, "steps": steps, "ee": path,
                                 "fingers": [p.getJointState(env.robot, j)[0] for j in env.movable[-2:]]})
    env = Office(args.roboverse)
    q = [p.getJointState(env.robot, j)[0] for j in env.movable]
    mass = np.diag(np.array(p.calculateMassMatrix(env.robot, q)))[:6]
    out["joint_acceleration"] = [5.0 / m for m in mass]
    print("joint accelerations 5 N·m / M_kk at the reset pose (rad/s²):", np.round(out["joint_acceleration"], 1))
    ee_init = env.ee()[0]
    out["drawer_open"] = drawer_open(env, 80)
    out["drawer_close"] = drawer_close(env, 120, ee_init)
    # The reference stack's speed: env steps of the arm and the drawer under random actions (no objects,
    # no gripper toggles), one thread.
    env, rng = Office(args.roboverse), np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (300, 8))
    actions[:, 6] = 0
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    out["pybullet_steps_per_s"] = len(actions) / (time.perf_counter() - start)
    print(f"PyBullet: {out['pybullet_steps_per_s']:.0f} env steps/s (arm and drawer, random actions, no toggles)")
    with open(args.out, "w") as f:
        json.dump(out, f)
    for s in out["sequences"]:
        e = np.array(s["ee"])
        print(f"{s['name']:8s} ee after 1 / 5 / all steps: {np.round(e[1] - e[0], 4)} {np.round(e[min(5, len(e) - 1)] - e[0], 4)} {np.round(e[-1] - e[0], 4)}  fingers {np.round(s['fingers'], 4)}")
    d = out["drawer_open"]
    print(f"DrawerOpen: {len(d)} steps, opening max {max(r[3] for r in d):.2f}, ee z min {min(r[2] for r in d):.3f}")
    c = out["drawer_close"]
    print(f"DrawerClose2 after it: {len(c)} steps, opening min {min(r[3] for r in c):.2f}, final {c[-1][3]:.2f}")
    for t, r in enumerate(c):
        print(t, np.round(r, 3))


if __name__ == "__main__":
    main()
