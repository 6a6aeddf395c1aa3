"""Compare two runs' `metrics.json`: every number but the timings, to a tolerance.

    python tools/compare_metrics.py RUN_A/metrics.json RUN_B/metrics.json [--tol 1e-6]

Prints each metric that differs by more than `--tol` (absolute, and relative to the
larger magnitude when that exceeds 1), the largest difference found, and exits 1 if
any differs. A key that only one file has is a difference unless its value is null
(a metric added since, e.g. `stabilizer_stats`). Wall-clock fields (wall, build and
design times, the real-time factor) are skipped: they measure the machine, not the
run. The behaviour check of docs/results/performance.md: the same scenario on main's code and on a branch's.
"""

import argparse
import json
import math
import sys

TIMINGS = {"wall_time_s", "build_time_s", "stabilizer_build_time_s", "realtime_factor",
           "reference_build_time_s"}


def flatten(x, prefix=""):
    """{dotted path: leaf} of a JSON value."""
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if k in TIMINGS:
                continue
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(x, list):
        out = {}
        for i, v in enumerate(x):
            out.update(flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: x}


def differences(a: dict, b: dict, tol: float):
    """[(path, value a, value b, difference)] beyond `tol`, and the largest difference."""
    fa, fb = flatten(a), flatten(b)
    out, worst = [], 0.0
    for path in sorted(set(fa) | set(fb)):
        va, vb = fa.get(path), fb.get(path)  # a key only one has, with no value, is equal
        va = "<missing>" if path not in fa and vb is not None else va
        vb = "<missing>" if path not in fb and va is not None else vb
        if isinstance(va, bool) or isinstance(vb, bool) or not (
                isinstance(va, int | float) and isinstance(vb, int | float)):
            if va != vb:
                out.append((path, va, vb, math.inf))
            continue
        d = abs(va - vb) / max(1.0, abs(va), abs(vb))
        worst = max(worst, d)
        if d > tol:
            out.append((path, va, vb, d))
    return out, worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--tol", type=float, default=1e-6)
    args = parser.parse_args(argv)
    with open(args.a) as fa, open(args.b) as fb:
        a, b = json.load(fa), json.load(fb)
    diffs, worst = differences(a, b, args.tol)
    for path, va, vb, d in diffs:
        print(f"{path}: {va!r} vs {vb!r} (difference {d:.3g})")
    n = len(flatten(a))
    print(f"{a.get('scenario')}: {n} metrics compared, {len(diffs)} beyond {args.tol:g}, "
          f"largest difference {worst:.3g}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
