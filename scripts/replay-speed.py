#!/usr/bin/env python3
"""Time `motiond replay` end to end: process start to exit, CSV read and write included.

    scripts/replay-speed.py [--runs N] [--bin target/release/motiond [--bin OTHER ...]]
                            [--input FLIGHT.csv] [--output OUT.csv] [--rate HZ] [-- EXTRA ARGS]

Runs the replay N times (default 30) into the same output file, as a user re-running it would,
after one untimed warm-up run per binary, and prints the median, min and max wall time and the
median as a multiple of the flight's duration. With several --bin the binaries take turns run
by run (A, B, A, B, ...), so that they are compared at the same moment of a noisy machine;
each writes its own output file. Arguments after `--` go to every replay (e.g.
`-- --diagnostics`). Build first: `cargo build --release -p motiond`.
"""

import argparse
import csv
import statistics
import subprocess
import sys
import time


def flight_duration_s(path):
    with open(path, newline="") as f:
        times = [float(r["t_s"]) for r in csv.DictReader(f)]
    return times[-1] - times[0]


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1 :]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--bin", action="append")
    ap.add_argument("--input", default="data/jsbsim-737-doublets.csv")
    ap.add_argument("--output", default="/tmp/motiond-replay-speed.csv")
    ap.add_argument("--rate", default="500")
    a = ap.parse_args(argv)
    bins = a.bin or ["target/release/motiond"]

    def cmd(k, b):
        out = a.output if len(bins) == 1 else f"{a.output}.{k}"
        return [b, "replay", "--input", a.input, "--output", out, "--rate", a.rate, *extra]

    for k, b in enumerate(bins):
        subprocess.run(cmd(k, b), check=True)  # warm-up: page cache, an output to overwrite
    walls = {b: [] for b in bins}
    for _ in range(a.runs):
        for k, b in enumerate(bins):
            t = time.perf_counter()
            subprocess.run(cmd(k, b), check=True)
            walls[b].append(time.perf_counter() - t)
    duration = flight_duration_s(a.input)
    for b in bins:
        w = walls[b]
        median = statistics.median(w)
        print(
            f"{b}: replay of {a.input} ({duration:.1f} s) at {a.rate} Hz, {a.runs} runs: "
            f"median {median * 1e3:.1f} ms, min {min(w) * 1e3:.1f} ms, "
            f"max {max(w) * 1e3:.1f} ms: {duration / median:.0f}x real time"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
