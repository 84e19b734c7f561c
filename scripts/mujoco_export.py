"""What the MuJoCo model exports share: the d4rl==1.1 wheel, number lists, the JSON layout and the write-or-check main."""
import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
WHEEL = "d4rl==1.1"


def d4rl_wheel():
    """The d4rl==1.1 wheel (downloaded once into .venv/wheels; it ships the ant and the Franka Kitchen)."""
    cache = ROOT / ".venv" / "wheels"
    wheels = sorted(cache.glob("d4rl-1.1-*.whl"))
    if not wheels:
        subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "-d", str(cache), WHEEL], check=True)
        wheels = sorted(cache.glob("d4rl-1.1-*.whl"))
    return wheels[0]


def floats(a):
    return [float(x) for x in np.asarray(a).ravel()]


def compact_json(value):
    """JSON with one entry per line and each number list on one line (diffs stay readable)."""
    text = json.dumps(value, indent=1)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text)
    return text + "\n"


def main(doc, script, out, make_text):
    """`script [--check]`: writes `make_text()` to `out`, or with --check exits 1 where the committed file differs."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with the committed file instead of writing it")
    args = p.parse_args()
    if mujoco.__version__ != "3.1.4":
        sys.exit(f"{script}: needs mujoco==3.1.4 (MuJoCo 4 rejects the kitchen XML), found {mujoco.__version__}")
    text = make_text()
    if args.check:
        same = out.exists() and out.read_text() == text
        print(f"{out.relative_to(ROOT)}: {'matches' if same else 'DIFFERS from'} the compiled model")
        sys.exit(0 if same else 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out.relative_to(ROOT)}")
