#!/usr/bin/env python3
"""Pool the windows of several `motiond bench --json` runs and sort them by the hypervisor's
steal time, to tell what motiond does from what the VM's host does.

    scripts/bench-windows.py RUN.json [RUN.json ...] [--quiet-steal 0.5]

Each bench case is measured in windows (`--windows`, default 5), each with its own p99
lateness, p99 host -> driver latency and steal %. On a shared VM the steal varies from 0 to
25 % within minutes, and a window with steal measures the host. This prints, per case and
steal band, how many windows there were, the median and worst of their p99 lateness, how
many met the latency target (one tick + 100 us), and, for the flood, the paired change: a
flood window against the quiet window just before it, both in the quiet band.

Standard library only.
"""

import argparse
import json
import statistics
import sys


def case_key(spec):
    prio = "fifo%d" % spec["priority"] if spec.get("priority") else "normal"
    return (spec["rate_hz"], spec["timing"], prio)


def name(key, flood):
    rate, timing, prio = key
    return "%d Hz %s %s%s" % (rate, timing, prio, " +flood" if flood else "")


def windows_of(case):
    late = case.get("window_lateness_p99_us", [])
    lat = case.get("window_latency_p99_us", [])
    steal = case.get("window_steal_pct", [])
    if not steal:
        return []
    return [
        {"late": a, "lat": b, "steal": s}
        for a, b, s in zip(late, lat + [None] * (len(late) - len(lat)), steal)
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--quiet-steal", type=float, default=0.5,
                    help="a window is 'quiet' below this steal %% (default 0.5)")
    args = ap.parse_args()
    q = args.quiet_steal
    bands = [("steal < %.1f %%" % q, 0.0, q), ("%.1f-2 %%" % q, q, 2.0), ("> 2 %", 2.0, 1e9)]

    pooled = {}  # (key, flood) -> [window]
    pairs = {}  # key -> [(quiet window, flood window)]
    cyclic = {}  # interval_us -> [p99]
    used = 0
    for path in args.runs:
        try:
            with open(path) as f:
                run = json.load(f)
        except (OSError, ValueError) as e:
            print("skipped %s: %s" % (path, e), file=sys.stderr)
            continue
        by_key = {}
        for case in run.get("cases", []):
            ws = windows_of(case)
            if not ws:
                continue
            key = case_key(case["spec"])
            flood = bool(case["spec"]["flood"])
            pooled.setdefault((key, flood), []).extend(ws)
            by_key.setdefault(key, {})[flood] = ws
        for key, both in by_key.items():
            if True in both and False in both:
                pairs.setdefault(key, []).extend(zip(both[False], both[True]))
        for c in run.get("cyclictest", []):
            cyclic.setdefault(c["interval_us"], []).append(c["p99_us"])
        used += 1
    if not pooled:
        sys.exit("no windowed cases in these files (bench from before window_steal_pct?)")

    print("%d runs, %d windows" % (used, sum(len(w) for w in pooled.values())))
    print("%-28s %-13s %5s %12s %12s %14s" % (
        "case", "steal band", "wins", "late99 med", "late99 max", "latency met"))
    for (key, flood) in sorted(pooled):
        ws = pooled[(key, flood)]
        target = 1e6 / key[0] + 100.0
        for label, lo, hi in bands:
            b = [w for w in ws if lo <= w["steal"] < hi]
            if not b:
                continue
            late = [w["late"] for w in b]
            met = [w for w in b if w["lat"] is not None and w["lat"] <= target]
            print("%-28s %-13s %5d %12.1f %12.1f %8d of %-3d" % (
                name(key, flood), label, len(b), statistics.median(late), max(late),
                len(met), len(b)))
    if pairs:
        print("\nflood against the quiet window before it, both windows with steal < %.1f %%:" % q)
        for key in sorted(pairs):
            ps = [(a, b) for a, b in pairs[key] if a["steal"] < q and b["steal"] < q]
            if not ps:
                print("  %-24s no quiet pair" % name(key, False))
                continue
            qd = statistics.median(a["late"] for a, _ in ps)
            fd = statistics.median(b["late"] for _, b in ps)
            worst = max(b["late"] - a["late"] for a, b in ps)
            print("  %-24s %d pairs: p99 lateness median %.1f -> %.1f us (%+.0f %%), "
                  "largest rise %+.1f us" % (
                      name(key, False), len(ps), qd, fd, 100.0 * (fd - qd) / qd if qd else 0.0,
                      worst))
    if cyclic:
        print("\ncyclictest p99 per run (us): " + "; ".join(
            "-i %d: %s" % (i, ", ".join("%.0f" % v for v in vs))
            for i, vs in sorted(cyclic.items())))


if __name__ == "__main__":
    main()
