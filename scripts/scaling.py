#!/usr/bin/env python3
"""Time per particle-step of the pack benchmark (examples/bench_pack) from 1e3 to 1e6
particles, on one and two threads, as a Markdown table (median of --repeats rounds, each
round running every scene once, alternately forward and backward), then the ratios the
performance targets name: 1e6 over 1e4, and two threads over one.

    scripts/scaling.py [--dims 3,2] [--threads 1,2] [--repeats 3]
"""

import argparse
import os
import re
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Lattice counts and steps per size: the spec's sizes from 1e4 up, and a 1e3 pack.
SCENES = {
    "3": [("1e3", "10x10x10", 20000), ("1e4", "25x25x16", 5000), ("1e5", "50x50x40", 1000), ("1e6", "100x100x100", 200)],
    "2": [("1e3", "40x25", 20000), ("1e4", "100x100", 5000), ("1e5", "400x250", 1000), ("1e6", "1000x1000", 200)],
}


def rate(binary, dim, counts, steps, threads):
    out = subprocess.run(
        [binary, "--dim", dim, "--counts", counts, "--steps", str(steps), "--threads", str(threads)],
        capture_output=True, text=True, check=True,
    ).stdout
    m = re.search(r"RESULT .* rate=([0-9.e+-]+) peak_bytes=(\d+)", out)
    if not m:
        sys.exit(f"no RESULT line:\n{out}")
    return float(m.group(1)), int(m.group(2))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dims", default="3,2")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--quiet", "--example", "bench_pack"], cwd=ROOT, check=True)
    binary = os.path.join(ROOT, "target", "release", "examples", "bench_pack")
    threads = [int(t) for t in a.threads.split(",")]
    dims = a.dims.split(",")
    runs = [(dim, name, counts, steps, t) for dim in dims for name, counts, steps in SCENES[dim] for t in threads]
    # Rounds of every run, forward then backward: the machine drifts by tens of percent within
    # minutes, and a drift then falls on every size alike instead of on the last ones.
    rates, peaks = {r: [] for r in runs}, {r: 0 for r in runs}
    for k in range(a.repeats):
        for r in runs if k % 2 == 0 else runs[::-1]:
            dim, _, counts, steps, t = r
            rate_, peak = rate(binary, dim, counts, steps, t)
            rates[r].append(rate_)
            peaks[r] = max(peaks[r], peak)
    ns = {r: 1e9 / statistics.median(v) for r, v in rates.items()}
    head = " | ".join(f"ns/particle-step, {t} thread{'s' if t > 1 else ''}" for t in threads)
    print(f"| scene | particles | {head} | peak memory (bytes/particle) |")
    print("|---|---|" + "---|" * len(threads) + "---|")
    for dim in dims:
        for name, counts, steps in SCENES[dim]:
            n = 1
            for c in counts.split("x"):
                n *= int(c)
            cells = [f"{ns[(dim, name, counts, steps, t)]:.1f}" for t in threads]
            peak = max(peaks[(dim, name, counts, steps, t)] for t in threads)
            print(f"| {dim}D {counts} | {name} | " + " | ".join(cells) + f" | {peak / n:.0f} |")
    print()
    for dim in dims:
        at = {name: (name, counts, steps) for name, counts, steps in SCENES[dim]}
        flat = ", ".join(
            f"{t} thread{'s' if t > 1 else ''} {ns[(dim, *at['1e6'], t)] / ns[(dim, *at['1e4'], t)]:.2f}x" for t in threads
        )
        print(f"{dim}D time per particle-step at 1e6 over 1e4: {flat}")
        if 1 in threads and 2 in threads:
            gain = ", ".join(f"{name} {ns[(dim, *at[name], 1)] / ns[(dim, *at[name], 2)]:.2f}x" for name in at)
            print(f"{dim}D two threads over one: {gain}")


if __name__ == "__main__":
    main()
