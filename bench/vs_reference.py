#!/usr/bin/env python3
"""A track against a reference track of the same video (for real clips: dlib per frame).

  bench/vs_reference.py TRACK.csv REF.csv [--json]

Per frame NME = mean over the 59 points of |track - ref| / the reference's outer-eye-corner
distance (points 35-44), as `expcap compare` computes it; frames failed in either are not
scored (counted). Reports mean, p95, max (frame), fraction over 10 %.

Jitter (issue 7: "jitter of stable points on still stretches"): the stable points are the four
eye corners (35, 38, 41, 44), the nose bottom (32) and the top of the nose bridge (27); a frame
belongs to a still stretch when the mean of those points moves by less than 0.5 % IOD per frame
in the reference AND the track over frames t-1..t+1. Jitter of a track is the mean over still
frames and stable points of |p(t) - (p(t-1) + p(t+1)) / 2| / IOD (the second difference: zero for
steady motion, the frame-to-frame noise otherwise). Both tracks' jitter is printed, so a track
is judged against the reference on the same frames. Standard library only.
"""
import csv
import json
import math
import sys

from score_annotated import percentile as pct  # same percentile rule in both scorers

STABLE = [35, 38, 41, 44, 32, 27]


def read_track(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        col = {h: k for k, h in enumerate(header)}
        out = {}
        for row in r:
            frame = int(row[col["frame"]])
            if row[col["success"]].strip() not in ("1", "true"):
                out[frame] = None
                continue
            out[frame] = [(float(row[col[f"x_{i}"]]), float(row[col[f"y_{i}"]])) for i in range(59)]
    return out


def centre(shape):
    return (sum(shape[i][0] for i in STABLE) / len(STABLE), sum(shape[i][1] for i in STABLE) / len(STABLE))


def compare(track, ref):
    frames = sorted(ref)
    nme = {}
    failed = 0
    for f in frames:
        t, g = track.get(f), ref[f]
        if g is None:
            continue
        if t is None:
            failed += 1
            continue
        iod = math.dist(g[35], g[44])
        nme[f] = 100.0 * sum(math.dist(t[i], g[i]) for i in range(59)) / 59 / iod
    vals = sorted(nme.values())
    still = []
    for f in frames:
        trio = [f - 1, f, f + 1]
        if any(track.get(k) is None or ref.get(k) is None for k in trio):
            continue
        iod = math.dist(ref[f][35], ref[f][44])
        ok = True
        for s in (track, ref):
            c = [centre(s[k]) for k in trio]
            if math.dist(c[0], c[1]) > 0.005 * iod or math.dist(c[1], c[2]) > 0.005 * iod:
                ok = False
        if ok:
            still.append(f)

    def jitter(s):
        if not still:
            return float("nan")
        total = 0.0
        for f in still:
            iod = math.dist(ref[f][35], ref[f][44])
            for i in STABLE:
                a, b, c = s[f - 1][i], s[f][i], s[f + 1][i]
                total += math.hypot(b[0] - (a[0] + c[0]) / 2, b[1] - (a[1] + c[1]) / 2) / iod
        return 100.0 * total / (len(still) * len(STABLE))

    worst = max(nme, key=nme.get) if nme else -1
    return {
        "frames": len(frames), "scored": len(nme), "failed": failed,
        "mean_pct": sum(vals) / len(vals) if vals else float("nan"),
        "p95_pct": pct(vals, 0.95), "max_pct": vals[-1] if vals else float("nan"),
        "worst_frame": worst,
        "over_10_pct": 100.0 * sum(v > 10 for v in vals) / max(1, len(vals)),
        "still_frames": len(still), "jitter_pct": jitter(track), "ref_jitter_pct": jitter(ref),
    }


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    if len(args) != 2:
        sys.exit(__doc__)
    s = compare(read_track(args[0]), read_track(args[1]))
    if "--json" in argv:
        print(json.dumps(s))
        return
    print(f"{args[0]}: {s['scored']}/{s['frames']} ({s['failed']} failed) mean {s['mean_pct']:.2f} % "
          f"p95 {s['p95_pct']:.2f} % max {s['max_pct']:.2f} % (frame {s['worst_frame']}) "
          f">10 % {s['over_10_pct']:.2f} %; jitter {s['jitter_pct']:.3f} % vs ref "
          f"{s['ref_jitter_pct']:.3f} % on {s['still_frames']} still frames")


if __name__ == "__main__":
    main(sys.argv[1:])
