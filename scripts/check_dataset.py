#!/usr/bin/env python3
"""Checks a sisl offline dataset with numpy alone (no sisl code): arrays, shapes, dtypes, episode
structure and metadata. Exit 0 when every check holds, 1 with a message naming the first that fails.

    python scripts/check_dataset.py FILE.npz [--transitions N] [--noise SIGMA | --inject P | --expert-prefix SIGMA] [--seed S]
"""
import argparse
import json
import sys

import numpy as np


def fail(msg):
    print(f"check_dataset: FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--transitions", type=int)
    ap.add_argument("--noise", type=float)
    ap.add_argument("--inject", type=float)
    ap.add_argument("--expert-prefix", type=float)
    ap.add_argument("--seed", type=int)
    args = ap.parse_args()

    d = np.load(args.file)  # no allow_pickle: the file must hold plain arrays only
    want = {"observations", "actions", "next_observations", "terminals", "timeouts", "metadata"}
    # (a world whose env reports its simulator's true state stores it as D4RL's infos do)
    states = {"infos/qpos", "infos/qvel"}
    check(set(d.files) in (want, want | states), f"arrays are {sorted(d.files)}, expected {sorted(want)} (and maybe {sorted(states)})")
    check("rewards" not in d.files, "rewards must not be stored")
    obs, act, nxt = d["observations"], d["actions"], d["next_observations"]
    term, tout = d["terminals"], d["timeouts"]
    meta = json.loads(str(d["metadata"]))
    n = len(term)

    check(obs.dtype == np.float32 and act.dtype == np.float32 and nxt.dtype == np.float32, "float arrays must be float32")
    check(term.dtype == np.bool_ and tout.dtype == np.bool_, "terminals and timeouts must be bool")
    check(obs.shape == (n, meta["obs_dim"]) and nxt.shape == obs.shape, f"observations {obs.shape} vs {n} rows")
    check(act.shape == (n, meta["act_dim"]) and tout.shape == (n,), f"actions {act.shape} vs {n} rows")
    check(np.isfinite(obs).all() and np.isfinite(act).all() and np.isfinite(nxt).all(), "non-finite values")
    check((np.abs(act) <= 1.0).all(), "actions outside [-1, 1]")
    check(not (term & tout).any(), "a row is both terminal and timeout")
    ends = term | tout
    check(ends[-1], "the last row does not end an episode")
    inside = ~ends[:-1]
    check(np.array_equal(nxt[:-1][inside], obs[1:][inside]), "next_observations[t] != observations[t+1] inside an episode")
    check(int(ends.sum()) == meta["episodes"], f"{int(ends.sum())} episode ends, metadata says {meta['episodes']}")
    check(meta["transitions"] == n, f"metadata transitions {meta['transitions']} != {n} rows")
    if states <= set(d.files):
        qpos, qvel = d["infos/qpos"], d["infos/qvel"]
        check(qpos.dtype == np.float64 and qvel.dtype == np.float64, "infos/qpos and infos/qvel must be float64")
        check(qpos.ndim == 2 and qvel.ndim == 2 and len(qpos) == n and len(qvel) == n, f"infos/qpos {qpos.shape}, infos/qvel {qvel.shape} vs {n} rows")
        check(np.isfinite(qpos).all() and np.isfinite(qvel).all(), "non-finite simulator states")

    if meta["world"] == "maze2d":
        lo, hi = obs[:, :2].min(0), obs[:, :2].max(0)
        # The walls bound the free space: border cells are walls centred at -0.2 and 20.8, radius 0.1.
        check((lo >= 0.4 - 1e-3).all() and (hi <= 20.2 + 1e-3).all(), f"positions {lo}..{hi} leave the maze")
        starts = np.concatenate([[0], np.flatnonzero(ends[:-1]) + 1])
        check(np.all(np.abs(obs[starts, 2:]) < 1.0), "episodes must start nearly at rest")

    if args.transitions is not None:
        check(n == args.transitions, f"{n} rows, expected {args.transitions}")
    if args.noise is not None:
        check(meta["noise"] == {"kind": "gaussian", "sigma": args.noise}, f"noise is {meta['noise']}")
    if args.inject is not None:
        check(meta["noise"] == {"kind": "inject", "probability": args.inject}, f"noise is {meta['noise']}")
    if args.expert_prefix is not None:
        check(meta["noise"] == {"kind": "expert_prefix", "sigma": args.expert_prefix}, f"noise is {meta['noise']}")
    if args.seed is not None:
        check(meta["seed"] == args.seed, f"seed is {meta['seed']}")

    o = meta["oracle"]
    print(f"check_dataset: ok: {args.file}: {n} transitions, {meta['episodes']} episodes, "
          f"{int(term.sum())} reached the goal, oracle success {100 * o['success_rate']:.1f}%, "
          f"mean return {o.get('mean_return', float('nan')):.2f}, mean episode length {o['mean_episode_length']:.1f}")


if __name__ == "__main__":
    main()
