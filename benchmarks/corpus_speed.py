"""How long ``rig corpus`` takes on this machine: N scenarios of 20 s on a 2-worker LocalCluster.

    python benchmarks/corpus_speed.py [--scenarios 500] [--workers 2] [--keep DIR]

Prints the wall time, scenarios per second and the simulated-to-wall ratio; the goal is 500
scenarios in under 5 minutes on 2 cores. Uses a temporary folder unless --keep names one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=500)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--keep", help="corpus folder to keep (default: a temporary one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="corpus-bench-") as tmp:
        out = Path(args.keep or tmp) / "corpus"
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "rig", "corpus", "--out", str(out), "--scenarios",
                               str(args.scenarios), "--workers", str(args.workers), "--duration", str(args.duration),
                               "--quiet"], env={**os.environ, "PYTHONUNBUFFERED": "1"})
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            print(f"rig corpus failed with exit code {proc.returncode}", file=sys.stderr)
            return 1
        manifest = json.loads((out / "manifest.json").read_text())
        n = len(manifest["scenarios"])
        failed = [s for s in manifest["scenarios"] if s.get("failed")]
        size = sum((out / s["file"]).stat().st_size for s in manifest["scenarios"] if s.get("file"))
    print(f"rig corpus: {n} scenarios x {args.duration:g} s on {args.workers} workers ({os.cpu_count()} cores): "
          f"{wall:.1f} s wall, {n / wall:.2f} scenarios/s, {n * args.duration / wall:.0f}x real time, "
          f"{size / 1e6:.0f} MB of Parquet, {len(failed)} beyond the vehicle model")
    print(f"goal 500 scenarios < 300 s: {'met' if n >= 500 and wall < 300 else 'NOT met' if n >= 500 else 'n/a'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
