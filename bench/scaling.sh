#!/usr/bin/env bash
# Meta-training iteration time and env steps/s vs actor processes (1, 2, 4) and learner threads
# (1, 2), SiMPL on the small preset's world and nets (short data and skill budgets: only the time per
# iteration is measured). Writes OUT/scaling.csv and OUT/scaling.png (matplotlib in the project's venv).
# Usage: bench/scaling.sh [OUT=runs/scaling] [ITERATIONS=5]   (after cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/scaling}; iterations=${2:-5}
mkdir -p "$out"
csv=$out/scaling.csv
echo "actors,threads,s_per_iteration,env_steps_per_s,updates_per_s" >"$csv"
for threads in 1 2; do
  for actors in 1 2 4; do
    dir=$out/a${actors}_t${threads}
    rm -rf "$dir"
    target/release/sisl run configs/maze2d-small.toml --algo simpl --actors "$actors" --out "$dir" --cache "$out/cache" \
      --set run.iterations="$iterations" --set run.threads="$threads" --set meta_test.iterations=1 \
      --set dataset.transitions=100000 --set skills.steps=300 >"$dir.log" 2>&1
    python3 - "$dir/metrics.csv" "$actors" "$threads" >>"$csv" <<'PY'
import csv, statistics, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["phase"] == "train"][1:]  # the first warms up
wall = [float(r["wall_s"]) for r in csv.DictReader(open(sys.argv[1])) if r["phase"] == "train"]
step = statistics.median(b - a for a, b in zip(wall, wall[1:]))
med = lambda k: statistics.median(float(r[k]) for r in rows)
print(f"{sys.argv[2]},{sys.argv[3]},{step:.3f},{med('env_steps_per_s'):.0f},{med('updates_per_s'):.1f}")
PY
    tail -1 "$csv"
  done
done
python=$(scripts/python-env.sh matplotlib)
"$python" - "$csv" "$out/scaling.png" <<'PY'
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
rows = list(csv.DictReader(open(sys.argv[1])))
fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
for t in sorted({r["threads"] for r in rows}):
    rs = [r for r in rows if r["threads"] == t]
    x = [int(r["actors"]) for r in rs]
    a.plot(x, [float(r["s_per_iteration"]) for r in rs], "o-", label=f"learner threads {t}")
    b.plot(x, [float(r["env_steps_per_s"]) for r in rs], "o-", label=f"learner threads {t}")
for ax, y in ((a, "seconds per meta-training iteration"), (b, "env steps/s while collecting")):
    ax.set_xlabel("actor processes"); ax.set_ylabel(y); ax.set_xticks([1, 2, 4]); ax.set_ylim(bottom=0); ax.grid(alpha=0.3); ax.legend()
fig.suptitle("SiMPL, Maze2D small preset, this machine")
fig.tight_layout(); fig.savefig(sys.argv[2], dpi=110)
print(f"wrote {sys.argv[2]}")
PY
