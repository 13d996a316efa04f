#!/usr/bin/env python3
"""Scores a track against a per-frame annotation of a subset of the 59 points.

The rule of ../shared/data/annotated/README.md (so figures here and in the issue agree):
per frame, the mean distance over the annotated points between track and truth, divided by
that frame's TRUE outer-eye-corner distance (points 35-44), after removing each point's median
offset (track - truth) over the scored frames (the annotators' convention for, e.g., the chin
differs from dlib's by a constant). Frames the track marks failed (or lacks) count as failures
and are not scored. Reports mean, median, p95, max, worst frame and the fraction over 10 %.

  bench/score_annotated.py TRACK.csv TRUTH.csv [--json] [--per-point] [--first N]

TRACK.csv is expcap's track CSV (`expcap track ... --csv`, columns frame,timestamp,confidence,
success,x_0..x_58,y_0..y_58); TRUTH.csv has columns frame,x_I,y_I,... by expcap index.
Standard library only (no numpy on the bench machine).
"""
import csv
import json
import math
import statistics
import sys


def read_truth(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        idx = [int(h[2:]) for h in header[1::2]]
        for h in header[1::2]:
            if not h.startswith("x_"):
                sys.exit(f"{path}: expected x_I,y_I column pairs, got {h}")
        truth = {}
        for row in r:
            vals = [float(v) for v in row[1:]]
            truth[int(row[0])] = [(vals[2 * k], vals[2 * k + 1]) for k in range(len(idx))]
    return idx, truth


def read_track(path, idx):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        col = {h: k for k, h in enumerate(header)}
        if "x_0" not in col or "success" not in col:
            sys.exit(f"{path}: not an expcap track CSV (frame,timestamp,confidence,success,x_0..)")
        track = {}
        for row in r:
            frame = int(row[col["frame"]])
            ok = row[col["success"]].strip() in ("1", "true")
            if not ok:
                track[frame] = None
                continue
            track[frame] = [(float(row[col[f"x_{i}"]]), float(row[col[f"y_{i}"]])) for i in idx]
    return track


def percentile(sorted_vals, q):
    if not sorted_vals:
        return float("nan")
    k = (len(sorted_vals) - 1) * q
    lo = math.floor(k)
    hi = min(lo + 1, len(sorted_vals) - 1)
    return sorted_vals[lo] + (sorted_vals[hi] - sorted_vals[lo]) * (k - lo)


def score(track, idx, truth, first=None):
    frames = sorted(f for f in truth if first is None or f < first)
    scored = [f for f in frames if track.get(f) is not None]
    failed = len(frames) - len(scored)
    i35, i44 = idx.index(35), idx.index(44)
    offsets = []
    for k in range(len(idx)):
        dx = statistics.median(track[f][k][0] - truth[f][k][0] for f in scored)
        dy = statistics.median(track[f][k][1] - truth[f][k][1] for f in scored)
        offsets.append((dx, dy))
    per_frame = {}
    per_point = [0.0] * len(idx)
    for f in scored:
        t, g = track[f], truth[f]
        iod = math.dist(g[i35], g[i44])
        errs = [math.hypot(t[k][0] - offsets[k][0] - g[k][0], t[k][1] - offsets[k][1] - g[k][1]) / iod
                for k in range(len(idx))]
        for k, e in enumerate(errs):
            per_point[k] += e
        per_frame[f] = 100.0 * sum(errs) / len(errs)
    vals = sorted(per_frame.values())
    worst = max(per_frame, key=per_frame.get) if per_frame else -1
    return {
        "frames": len(frames),
        "scored": len(scored),
        "failed": failed,
        "mean_pct": statistics.fmean(vals) if vals else float("nan"),
        "median_pct": percentile(vals, 0.5),
        "p95_pct": percentile(vals, 0.95),
        "max_pct": vals[-1] if vals else float("nan"),
        "worst_frame": worst,
        "over_10_pct": 100.0 * sum(v > 10.0 for v in vals) / max(1, len(vals)),
        "per_point_pct": {str(i): 100.0 * per_point[k] / max(1, len(scored)) for k, i in enumerate(idx)},
    }


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    first = None
    if "--first" in argv:
        first = int(argv[argv.index("--first") + 1])
        args.remove(str(first))
    if len(args) != 2:
        sys.exit(__doc__)
    idx, truth = read_truth(args[1])
    track = read_track(args[0], idx)
    s = score(track, idx, truth, first)
    if "--json" in argv:
        print(json.dumps(s, indent=1))
        return
    print(f"{args[0]}: {s['scored']}/{s['frames']} frames scored ({s['failed']} failed): "
          f"mean {s['mean_pct']:.3f} %, median {s['median_pct']:.3f} %, p95 {s['p95_pct']:.3f} %, "
          f"max {s['max_pct']:.2f} % (frame {s['worst_frame']}), > 10 %: {s['over_10_pct']:.2f} %")
    if "--per-point" in argv:
        print("  per point: " + ", ".join(f"{i} {v:.2f}" for i, v in s["per_point_pct"].items()))


if __name__ == "__main__":
    main(sys.argv[1:])
