#!/usr/bin/env python3
"""Runs the pack benchmark with this library (examples/bench_pack) and with LAMMPS on the same
scenes, alternately, on this machine, and prints particle-steps per second (median of the
repeats), the ratio ours / LAMMPS, peak memory per particle, and each code's speed on several
threads (ranks) over its speed on one, paired within each repeat.

LAMMPS is the Debian build (`apt-get install lammps`, 29 Sep 2021, with the GRANULAR package):
one rank with OMP_NUM_THREADS=1, two ranks through mpirun. Its throughput is N x steps over
its "Loop time" (the timed loop only), ours is the same over our timed loop.

    scripts/compare_lammps.py [--scenes 3d:100k,2d:100k] [--threads 1,2] [--repeats 3]
                              [--rebuild] [--inputs DIR] [--markdown]

--inputs is the folder with pack3d.in / pack2d.in (default: benches/lammps, our inputs of
the same scene). --rebuild rebuilds the neighbour list every step in both codes (LAMMPS
`-var chk no`). Scenes are DIM:SIZE with SIZE one of 10k, 100k, 1m.
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIZES = {
    ("3d", "10k"): ([25, 25, 16], 5000),
    ("3d", "100k"): ([50, 50, 40], 1000),
    ("3d", "1m"): ([100, 100, 100], 200),
    ("2d", "10k"): ([100, 100], 5000),
    ("2d", "100k"): ([400, 250], 1000),
    ("2d", "1m"): ([1000, 1000], 200),
}


def run(cmd, cwd=None, env=None):
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout}\n{p.stderr}")
    return p.stdout + p.stderr


def peak_kib(output):
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", output)
    return int(m.group(1)) if m else None


def ours(binary, dim, size, threads, rebuild):
    cmd = ["/usr/bin/time", "-v", binary, "--dim", dim[0], "--size", size, "--threads", str(threads)]
    if rebuild:
        cmd.append("--rebuild-every-step")
    out = run(cmd)
    m = re.search(r"RESULT .* n=(\d+) steps=(\d+) .* rate=([0-9.e+-]+)", out)
    if not m:
        sys.exit(f"no RESULT line from bench_pack:\n{out}")
    return float(m.group(3)), int(m.group(1)), peak_kib(out)


def lammps(lmp, inputs, dim, size, threads, rebuild):
    counts, steps = SIZES[(dim, size)]
    names = ["nx", "ny", "nz"]
    args = ["-in", os.path.join(inputs, f"pack{dim}.in")]
    for name, n in zip(names, counts):
        args += ["-var", name, str(n)]
    args += ["-var", "nsteps", str(steps), "-log", "none", "-nocite"]
    if rebuild:
        args += ["-var", "chk", "no"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if threads == 1:
        cmd = ["/usr/bin/time", "-v", lmp] + args
    else:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(threads), lmp] + args
    with tempfile.TemporaryDirectory() as tmp:
        out = run(cmd, cwd=tmp, env=env)
    m = re.search(r"Loop time of ([0-9.e+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", out)
    if not m:
        sys.exit(f"no loop time from LAMMPS:\n{out}")
    loop, nsteps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3))
    return atoms * nsteps / loop, atoms, peak_kib(out) if threads == 1 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default="3d:100k,2d:100k")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rebuild", action="store_true")
    ap.add_argument("--inputs", default=os.path.join(ROOT, "benches", "lammps"))
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    a = ap.parse_args()

    lmp = shutil.which("lmp")
    if lmp is None:
        sys.exit("LAMMPS (lmp) is not installed: apt-get install lammps")
    run(["cargo", "build", "--release", "--quiet", "--example", "bench_pack"], cwd=ROOT)
    binary = os.path.join(ROOT, "target", "release", "examples", "bench_pack")

    # Each repeat runs every thread count, ours then LAMMPS's, so that the two codes and the
    # thread counts of one scene are measured close together; the scaling (threads over one
    # thread) is the median of the ratios within each repeat.
    threads_list = [int(t) for t in a.threads.split(",")]
    rows, scaling = [], []
    for scene in a.scenes.split(","):
        dim, size = scene.split(":")
        mine = {t: [] for t in threads_list}
        theirs = {t: [] for t in threads_list}
        mem_mine, mem_theirs, n = {}, {}, 0
        for _ in range(a.repeats):
            for threads in threads_list:
                r, n, m = ours(binary, dim, size, threads, a.rebuild)
                mine[threads].append(r)
                mem_mine[threads] = max(mem_mine.get(threads) or 0, m or 0)
                r, _, m = lammps(lmp, a.inputs, dim, size, threads, a.rebuild)
                theirs[threads].append(r)
                if m is not None:
                    mem_theirs[threads] = max(mem_theirs.get(threads, 0), m)
        for threads in threads_list:
            o, t = statistics.median(mine[threads]), statistics.median(theirs[threads])
            rows.append((f"{dim.upper()} {size}", threads, o, t, o / t, mem_mine[threads], mem_theirs.get(threads), n))
            print(f"{dim} {size} threads={threads}: ours {o:.3e}  lammps {t:.3e}  ratio {o / t:.2f}", file=sys.stderr)
            if threads != 1 and 1 in mine:
                paired = lambda runs: statistics.median(x / y for x, y in zip(runs[threads], runs[1]))
                scaling.append((f"{dim.upper()} {size}", threads, paired(mine), paired(theirs)))

    per = lambda kib, n: f"{kib * 1024 / n:.0f}" if kib else "-"
    title = "rebuild every step" if a.rebuild else "neighbour list checked every step"
    if a.markdown:
        print(f"| scene ({title}) | threads | ours (particle-steps/s) | LAMMPS | ours / LAMMPS | bytes/particle ours | LAMMPS |")
        print("|---|---|---|---|---|---|---|")
        for s, th, o, t, r, mm, mt, n in rows:
            print(f"| {s} | {th} | {o:.3e} | {t:.3e} | {r:.2f} | {per(mm, n)} | {per(mt, n)} |")
        if scaling:
            print()
            print("| scene | threads | ours over our 1 thread | LAMMPS over its 1 rank |")
            print("|---|---|---|---|")
            for s, th, o, t in scaling:
                print(f"| {s} | {th} | {o:.2f} | {t:.2f} |")
    else:
        print(f"{'scene':<10} {'threads':>7} {'ours':>11} {'LAMMPS':>11} {'ratio':>6} {'B/p ours':>9} {'B/p LAMMPS':>10}")
        for s, th, o, t, r, mm, mt, n in rows:
            print(f"{s:<10} {th:>7} {o:>11.3e} {t:>11.3e} {r:>6.2f} {per(mm, n):>9} {per(mt, n):>10}")
        for s, th, o, t in scaling:
            print(f"{s:<10} {th:>7} threads over one: ours {o:.2f}, LAMMPS {t:.2f}")


if __name__ == "__main__":
    main()
