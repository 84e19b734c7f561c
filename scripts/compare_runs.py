"""Compares two trees of run directories (as scripts/smoke-runs.sh writes them), cell by cell.

Every CSV is compared without its timing columns (*_per_s, *_s), every JSON without its timing keys;
plots, logs, checkpoints and run ids are left out. Prints each difference and exits 1 if there is any.
Usage: python3 scripts/compare_runs.py BEFORE AFTER
"""
import csv
import glob
import json
import os
import sys


def timing(name):
    return name.endswith("_per_s") or name.endswith("_s")


def compare_csv(a, b):
    ra, rb = list(csv.DictReader(open(a))), list(csv.DictReader(open(b)))
    if len(ra) != len(rb):
        return [f"{len(ra)} vs {len(rb)} rows"]
    cols = [c for c in (ra[0].keys() if ra else []) if not timing(c)]
    return [f"row {i} {c}: {x[c]} vs {y.get(c)}" for i, (x, y) in enumerate(zip(ra, rb)) for c in cols if x[c] != y.get(c)]


def compare_json(a, b):
    ja, jb = json.load(open(a)), json.load(open(b))
    if isinstance(ja, dict) and isinstance(jb, dict):
        ja = {k: v for k, v in ja.items() if not timing(k)}
        jb = {k: v for k, v in jb.items() if not timing(k)}
    return [] if ja == jb else ["differs"]


def main(before, after):
    bad = 0
    for run in sorted(d for d in os.listdir(before) if os.path.isdir(os.path.join(before, d))):
        da, db = os.path.join(before, run), os.path.join(after, run)
        for f in sorted(glob.glob(da + "/**/*", recursive=True)):
            rel = os.path.relpath(f, da)
            if not os.path.isfile(f) or rel.startswith(("checkpoints", "plots", "skills" + os.sep, "traces")):
                continue
            if rel in ("run.json", "config.toml") or rel.endswith((".log", ".png", ".jsonl")):
                continue
            g = os.path.join(db, rel)
            if not os.path.exists(g):
                diffs = ["missing"]
            elif f.endswith(".csv"):
                diffs = compare_csv(f, g)
            elif f.endswith(".json"):
                diffs = compare_json(f, g)
            else:
                continue
            if diffs:
                bad += 1
                print(f"{run}/{rel}: {len(diffs)} differences, first: {'; '.join(diffs[:3])}")
    print("identical" if bad == 0 else f"{bad} files differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip().splitlines()[-1])
    sys.exit(main(sys.argv[1], sys.argv[2]))
