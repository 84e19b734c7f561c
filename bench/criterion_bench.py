"""What the comparison scripts share on sisl's side: running one of its criterion benchmarks and reading its mean times."""
import json
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(bench, measurement_s, threads=None, warm_up_s=2, only=None):
    """`cargo bench --bench BENCH` (not `-p CRATE`, which would build the dependency tree a second time),
    with RAYON_NUM_THREADS=threads when given and criterion's filter `only` when given."""
    env = dict(os.environ)
    if threads is not None:
        env["RAYON_NUM_THREADS"] = str(threads)
    args = ["cargo", "bench", "-q", "--bench", bench, "--", *([only] if only else []),
            "--warm-up-time", str(warm_up_s), "--measurement-time", str(measurement_s)]
    subprocess.run(args, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)


def mean_ns(bench, name):
    """The mean time in ns of benchmark `name` of the last run (each bench's group is named after it)."""
    est = json.loads((ROOT / f"target/criterion/{bench}/{name}/new/estimates.json").read_text())
    return est["mean"]["point_estimate"]
