#!/usr/bin/env python3
"""Time `motiond replay` end to end: process start to exit, CSV read and write included.

    scripts/replay-speed.py [--runs N] [--bin target/release/motiond] [--input FLIGHT.csv]
                            [--output OUT.csv] [--rate HZ]

Runs the replay N times (default 30) into the same output file, as a user re-running it would,
after one untimed warm-up run, and prints the median, min and max wall time and the median as
a multiple of the flight's duration. Build first: `cargo build --release -p motiond`.
"""

import argparse
import csv
import statistics
import subprocess
import sys
import time


def flight_duration_s(path):
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        times = [float(r["t_s"]) for r in rows]
    return times[-1] - times[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--bin", default="target/release/motiond")
    ap.add_argument("--input", default="data/jsbsim-737-doublets.csv")
    ap.add_argument("--output", default="/tmp/motiond-replay-speed.csv")
    ap.add_argument("--rate", default="500")
    a = ap.parse_args()
    cmd = [a.bin, "replay", "--input", a.input, "--output", a.output, "--rate", a.rate]
    subprocess.run(cmd, check=True)  # warm-up: page cache, an existing output to overwrite
    walls = []
    for _ in range(a.runs):
        t = time.perf_counter()
        subprocess.run(cmd, check=True)
        walls.append(time.perf_counter() - t)
    median = statistics.median(walls)
    duration = flight_duration_s(a.input)
    print(
        f"replay of {a.input} ({duration:.1f} s) at {a.rate} Hz, {a.runs} runs: "
        f"median {median * 1e3:.1f} ms, min {min(walls) * 1e3:.1f} ms, "
        f"max {max(walls) * 1e3:.1f} ms: {duration / median:.0f}x real time"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
