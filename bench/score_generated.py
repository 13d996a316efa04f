#!/usr/bin/env python3
"""Generated clips' tracks against their exact truth, and the issue's two figures for them.

  bench/score_generated.py EXPCAP TRUTH_DIR TRACK_PREFIX

For every clip N of TRUTH_DIR (N.truth.json, as `expcap synth` writes them), the tracks
TRACK_PREFIX + N + ".M.json" for M in given (`--given-points skin` from the true first frame),
givenf (the same first points as features, the default), auto (`--init auto`) and dlib1 (dlib per
frame) are scored by `EXPCAP compare --json` (mean over the 59 points of the distance to the truth
/ the truth's outer-eye-corner distance). Prints one line per clip, then per mode the mean over
the clips, how many given tracks are under 1 %, and how many `--init auto` tracks are within 0.5 %
of dlib's own first-frame error (dlib per frame's error on frame 0: the error the auto track
starts with; issue 7). Then, per mode, the mean error of each group of points over every frame of
every clip (GROUPS: the parts, with the eyes' and the mouth's corners apart from the lids and the
lips, where a head turn costs most; bench/README.md, session 13), read from the tracks' and the
truth's points. A missing track is skipped. Standard library only.
"""
import glob
import json
import os
import subprocess
import sys

MODES = ["given", "givenf", "auto", "dlib1"]

# Point groups (expcap59 indices, ../shared/docs/point-scheme.md).
EYE_CORNERS = (35, 38, 41, 44)
MOUTH_CORNERS = (47, 53)
GROUPS = [
    ("jaw", tuple(range(0, 17))),
    ("brows", tuple(range(17, 27))),
    ("nose", tuple(range(27, 35))),
    ("eye corners", EYE_CORNERS),
    ("lids", tuple(i for i in range(35, 47) if i not in EYE_CORNERS)),
    ("mouth corners", MOUTH_CORNERS),
    ("lips", tuple(i for i in range(47, 59) if i not in MOUTH_CORNERS)),
]


def frame_points(path):
    """{frame: [(x, y)] * 59} of a shapes JSON's successful frames."""
    with open(path) as f:
        j = json.load(f)
    return {fr["frame"]: fr["points"] for fr in j["frames"] if fr.get("success", True)}


def group_errors(track, truth):
    """Per group, the list of per-frame mean errors (% of the truth's outer-eye-corner distance)."""
    t, k = frame_points(truth), frame_points(track)
    out = {name: [] for name, _ in GROUPS}
    for frame, tp in t.items():
        kp = k.get(frame)
        if kp is None:
            continue
        iod = ((tp[35][0] - tp[44][0]) ** 2 + (tp[35][1] - tp[44][1]) ** 2) ** 0.5
        err = [((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 / iod * 100 for a, b in zip(kp, tp)]
        for name, idx in GROUPS:
            out[name].append(sum(err[i] for i in idx) / len(idx))
    return out


def score(expcap, track, truth):
    out = subprocess.run([expcap, "-q", "compare", track, truth, "--json"], check=True,
                         capture_output=True, text=True).stdout
    j = json.loads(out)
    first = next((f["nme"] for f in j["frames"] if f["frame"] == 0 and not f["failed"]), None)
    return 100 * j["mean"], 100 * j["p95"], 100 * j["worst"], j["track_failures"], first


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__)
    expcap, truth_dir, prefix = argv[1:]
    means = {m: [] for m in MODES}
    groups = {m: {name: [] for name, _ in GROUPS} for m in MODES}
    under_1 = within = compared = 0
    for truth in sorted(glob.glob(os.path.join(truth_dir, "*.truth.json"))):
        clip = os.path.basename(truth)[: -len(".truth.json")]
        line, got = [clip], {}
        for m in MODES:
            track = f"{prefix}{clip}.{m}.json"
            if not os.path.exists(track):
                continue
            got[m] = score(expcap, track, truth)
            for name, errs in group_errors(track, truth).items():
                groups[m][name].extend(errs)
            mean, p95, worst, failed, _ = got[m]
            means[m].append(mean)
            line.append(f"{m} {mean:.2f} % (p95 {p95:.2f}, max {worst:.2f}, failed {failed})")
        print("  ".join(line))
        if "given" in got and got["given"][0] < 1.0:
            under_1 += 1
        if "auto" in got and "dlib1" in got and got["dlib1"][4] is not None:
            compared += 1
            within += got["auto"][0] <= 100 * got["dlib1"][4] + 0.5
    for m in MODES:
        if means[m]:
            print(f"   {m}: mean over {len(means[m])} clips {sum(means[m]) / len(means[m]):.2f} %")
    if means["given"]:
        print(f"   given under 1 %: {under_1} of {len(means['given'])} clips")
    if compared:
        print(f"   --init auto within 0.5 % of dlib's first-frame error: {within} of {compared} clips")
    for m in MODES:
        if means[m]:
            parts = ", ".join(f"{name} {sum(v) / len(v):.2f}" for name, v in groups[m].items() if v)
            print(f"   {m} by part (%, every frame of every clip): {parts}")


if __name__ == "__main__":
    main(sys.argv)
