#!/usr/bin/env python3
"""What SISL's refinement loop did in finished runs: one table row per run directory (stdlib only).

    python3 scripts/sisl_mechanism.py RUN_DIR [RUN_DIR ...] [--last 10]

Per run, from metrics.csv and skills-online.csv: β and Ḡ_off at the first and last refinement rows;
π_h's and π_imp's training success over the last N iterations; `B_on`'s online trajectories (mean
length first → last, the share of its transitions that are online where the run logged it); the
refining and the pre-trained skills' reconstruction error on the same windows of `B_on`'s online
trajectories at the end (mean over the last N rows that have them); the update budget's counts; and
the final evaluations. Exits 2 naming the file when a run directory lacks one.
"""

import csv
import json
import math
import sys
from pathlib import Path


def rows(path, phase=None):
    with open(path, newline="") as f:
        r = list(csv.DictReader(f))
    return [x for x in r if phase is None or x.get("phase") == phase]


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def mean(xs):
    xs = [x for x in xs if not math.isnan(x)]
    return sum(xs) / len(xs) if xs else math.nan


def finite(series):
    return [x for x in series if not math.isnan(x)]


def summarise(run, last):
    train = rows(run / "metrics.csv", "train")
    refine = rows(run / "skills-online.csv")
    if not train or not refine:
        raise ValueError(f"{run}: no training rows or no refinement rows (not a SISL run?)")
    col = lambda rs, k: [num(r.get(k)) for r in rs]
    tail = lambda xs: xs[-last:]
    lengths = finite(col(train, "online_length"))
    fraction = finite(col(train, "online_fraction"))
    recon = [(a, b) for a, b in zip(col(refine, "recon_online"), col(refine, "recon_online_initial")) if not math.isnan(a)]
    summary = {}
    p = run / "summary.json"
    if p.exists():
        summary = json.loads(p.read_text())
    return {
        "run": str(run),
        "σ": _noise(run),
        "β first→last": f"{num(refine[0]['beta']):.3f} → {num(refine[-1]['beta']):.3f}",
        "Ḡ_off first→last": f"{num(refine[0]['offline_return']):.3f} → {num(refine[-1]['offline_return']):.3f}",
        f"π_h success (last {last})": f"{mean(tail(col(train, 'success'))):.3f}",
        f"π_imp return (last {last})": f"{mean(tail(col(train, 'return_imp'))):.3f}",
        "B_on online length first→last": f"{lengths[0]:.0f} → {lengths[-1]:.0f}" if lengths else "—",
        "B_on online share first→last": f"{fraction[0]:.3f} → {fraction[-1]:.3f}" if fraction else "—",
        f"recon on B_on, refined / initial (last {last})": (
            f"{mean([a for a, _ in recon[-last:]]):.4f} / {mean([b for _, b in recon[-last:]]):.4f}" if recon else "—"
        ),
        "π_imp / R̂ / refine steps per iteration": "/".join(
            f"{mean(col(train, k)[1:]):.0f}" for k in ("imp_updates", "reward_updates", "refine_steps")
        ),
        "final eval (sampled / mean skill)": f"{summary.get('final_eval_return', math.nan)} / {summary.get('final_eval_mean_return', math.nan)}",
    }


def _noise(run):
    for line in (run / "config.toml").read_text().splitlines():
        if line.strip().startswith("noise"):
            return line.split("=")[1].split("#")[0].strip()
    return "?"


def main(argv):
    last = 10
    if "--last" in argv:
        i = argv.index("--last")
        last = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2 :]
    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    table = []
    for d in argv:
        try:
            table.append(summarise(Path(d), last))
        except (OSError, ValueError, KeyError, IndexError) as e:
            print(f"sisl_mechanism: {e}", file=sys.stderr)
            return 2
    keys = list(table[0].keys())
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for t in table:
        print("| " + " | ".join(str(t[k]) for k in keys) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
