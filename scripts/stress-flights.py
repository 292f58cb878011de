#!/usr/bin/env python3
"""Flights past the ones we have: every JSBSim flight in data/ and data/validation/ at
1.5x and 2x its amplitude and with noise, replayed with and without the trim, and the
output limiter's ticks counted (it must be 0: the engine's own motion stays inside its
envelope).

    scripts/stress-flights.py [--motiond target/release/motiond] [--jobs 2] [--keep DIR]
                              [--only NAME ...]

Variants (deterministic, seed 7), each of the flight's columns:
  x2      forces' deviation from their mean x2, rates and rate derivatives x2, attitude's
          deviation from its first sample x2 (wrapped into +-pi)
  x1.5n   the same at x1.5, plus white noise (0.3 m/s^2 and 0.01 rad/s rms)
  noise   the flight itself, plus twice that noise

They are not flights an aircraft flies: the rates no longer integrate to the attitude, and
the wrapped attitude jumps where the scaled one passes +-pi, which the host-event detectors
find (a teleport: faded out and back in). That is the point: starts, fades and events in
the middle of motion harder than any flight's. Standard library only; exit 1 if the limiter
acted on any run.
"""
import argparse
import csv
import glob
import json
import math
import os
import random
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FORCES = ["fx_pilot_mps2", "fy_pilot_mps2", "fz_pilot_mps2"]
RATES = ["p_rad_s", "q_rad_s", "r_rad_s"]
DERIVS = ["pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2"]
ANGLES = ["phi_rad", "theta_rad", "psi_rad"]
VARIANTS = [("x2", 2.0, 0.0), ("x1.5n", 1.5, 1.0), ("noise", 1.0, 2.0)]


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def make_variants(flight, out_dir, rng):
    with open(flight, newline="") as f:
        rows = list(csv.DictReader(f))
    header = list(rows[0].keys())
    mean = {k: sum(float(r[k]) for r in rows) / len(rows) for k in FORCES}
    first = [float(rows[0][k]) for k in ANGLES]
    name = os.path.basename(flight)[:-4]
    paths = []
    for tag, s, noise in VARIANTS:
        out = []
        for r in rows:
            o = dict(r)
            for k in FORCES:
                v = mean[k] + s * (float(r[k]) - mean[k]) + noise * rng.gauss(0.0, 0.3)
                o[k] = "%.7g" % v
            for k in RATES:
                o[k] = "%.7g" % (s * float(r[k]) + noise * rng.gauss(0.0, 0.01))
            for k in DERIVS:
                o[k] = "%.7g" % (s * float(r[k]))
            for k, a0 in zip(ANGLES, first):
                o[k] = "%.7g" % wrap(a0 + s * (float(r[k]) - a0))
            out.append(o)
        path = os.path.join(out_dir, f"{name}-{tag}.csv")
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, header)
            w.writeheader()
            w.writerows(out)
        paths.append(path)
    return paths


def replay(motiond, path, trim):
    cmd = [motiond, "replay", "--input", path, "--output", os.devnull, "--summary", "--json"]
    if not trim:
        cmd.append("--no-trim")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return path, trim, None, p.stderr.strip()[-300:]
    return path, trim, json.loads(p.stdout), None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motiond", default=os.path.join(ROOT, "target/release/motiond"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--keep", help="write the variants here and keep them")
    ap.add_argument(
        "--only",
        action="append",
        default=[],
        help="replay only the variants whose name (e.g. f16-split-s-x2) contains this; "
        "repeatable (all are still generated, so each is the same as in a full run)",
    )
    args = ap.parse_args()
    flights = sorted(glob.glob(os.path.join(ROOT, "data/jsbsim-*.csv")))
    flights += sorted(glob.glob(os.path.join(ROOT, "data/validation/jsbsim-*.csv")))
    rng = random.Random(7)
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = args.keep or tmp
        os.makedirs(out_dir, exist_ok=True)
        paths = [p for f in flights for p in make_variants(f, out_dir, rng)]
        if args.only:
            paths = [p for p in paths if any(o in os.path.basename(p) for o in args.only)]
            if not paths:
                print(f"no variant matches {args.only}", file=sys.stderr)
                return 1
        jobs = [(p, trim) for p in paths for trim in (True, False)]
        with ThreadPoolExecutor(args.jobs) as ex:
            results = list(ex.map(lambda j: replay(args.motiond, *j), jobs))
    print(f"{'variant':40s} {'trim':5s} {'limiter':>7s} {'events':>6s}  other violations")
    bad = 0
    for path, trim, d, err in results:
        name = os.path.basename(path)[7:-4]
        if d is None:
            print(f"{name:40s} {str(trim):5s} ERROR {err}")
            bad += 1
            continue
        engine = d["engine"]
        limiter = engine["limiter_acted_ticks"] + engine["limiter_acted_after_stall_or_start_ticks"]
        events = sum(engine["host_events"].values())
        other = {k: v for k, v in d["violations"].items() if v and k != "output_limiter"}
        print(f"{name:40s} {str(trim):5s} {limiter:7d} {events:6d}  {other or ''}")
        bad += limiter > 0
    print(f"{len(results)} runs, {bad} with the output limiter acting (or failed)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
