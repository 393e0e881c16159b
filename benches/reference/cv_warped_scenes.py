"""`sins detect` against OpenCV's ArucoDetector on scenes OpenCV draws: a check from outside our
renderer.

Usage: python cv_warped_scenes.py SINS SCENES SEED [DIR] [-- extra sins detect flags]

Draws SCENES 640 x 480 scenes into DIR (default: a temporary directory). Each holds 4-10 markers of
DICT_4X4_100, 14-130 px, drawn by `cv2.aruco.generateImageMarker` and placed by
`cv2.warpPerspective` (turned, foreshortened, 4 x 4 supersampled, then `INTER_AREA`), most inside a
one-cell white margin, a fifth without one; on a smooth background, one scene in four with fine
texture, one in four blurred, a lighting gradient and a gain, every third with pixel noise. The
true corners are the warp's images of the marker's outer corners (pixel-centre coordinates).

Then runs `SINS detect` (with the extra flags, and with --no-refine alone) and cv2's detector (default parameters,
and with CORNER_REFINE_SUBPIX) on each, and prints: markers found, wrong (a corner more than 5 px
off, or an id not in the scene), corner errors (mean, 95th percentile, max), the markers only one
of the two finds, and whether our unrefined corners equal cv2's (OpenCV's pipeline, step by step).
Needs numpy and opencv-python (4.7 or later).
"""

import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

W, H, SS = 640, 480, 4
DICTIONARY = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_100)


def draw(n, seed, folder):
    rng = np.random.default_rng(seed)
    scenes = []
    for f in range(n):
        kind = f % 4
        bg = rng.normal(0, 1, (H // 8 + 1, W // 8 + 1)).astype(np.float32)
        bg = cv2.resize(bg, (W, H), interpolation=cv2.INTER_CUBIC)
        bg = 120 + 40 * bg / (np.abs(bg).max() + 1e-9)
        if kind == 1:
            fine = cv2.GaussianBlur(rng.normal(0, 1, (H, W)).astype(np.float32), (0, 0), 1.5)
            bg += 60 * fine / (np.abs(fine).max() + 1e-9)
        big = cv2.resize(np.clip(bg, 0, 255), (W * SS, H * SS), interpolation=cv2.INTER_LINEAR)
        markers, discs, tries = [], [], 0
        while len(markers) < rng.integers(4, 11) and tries < 200:
            tries += 1
            size = rng.uniform(14, 130)
            cx, cy = rng.uniform(size, W - size), rng.uniform(size, H - size)
            r = size * 0.75
            if any((cx - x) ** 2 + (cy - y) ** 2 < (r + q + 4) ** 2 for x, y, q in discs):
                continue
            mid = int(rng.integers(0, 100))
            if any(m["id"] == mid for m in markers):
                continue
            p = 120
            tile = cv2.aruco.generateImageMarker(DICTIONARY, mid, p, borderBits=1)
            margin = (p // 6) if rng.random() < 0.8 else 0
            src = np.full((p + 2 * margin, p + 2 * margin), 255, np.uint8)
            src[margin:margin + p, margin:margin + p] = tile
            angle, tilt, towards = rng.uniform(0, 2 * np.pi), rng.uniform(0, 0.45), rng.uniform(0, 2 * np.pi)
            square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * size / 2
            t = np.array([np.cos(towards), np.sin(towards)])
            quad = np.array([v * (1 + tilt * (v @ t) / size) for v in square])
            turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            quad = quad @ turn.T + [cx, cy]
            lo, hi = margin - 0.5, margin + p - 0.5
            outer = np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi]], np.float32)
            h = cv2.getPerspectiveTransform(outer, quad.astype(np.float32))
            up = np.array([[SS, 0, (SS - 1) / 2], [0, SS, (SS - 1) / 2], [0, 0, 1]]) @ h
            warped = cv2.warpPerspective(src, up, (W * SS, H * SS), flags=cv2.INTER_LINEAR)
            cover = cv2.warpPerspective(np.full_like(src, 255), up, (W * SS, H * SS), flags=cv2.INTER_LINEAR)
            a = cover.astype(np.float32) / 255
            big = big * (1 - a) + warped.astype(np.float32) * a
            corners = cv2.perspectiveTransform(outer.reshape(-1, 1, 2), h).reshape(-1, 2)
            markers.append({"id": mid, "corners": corners.tolist(), "size": size, "quiet": margin > 0})
            discs.append((cx, cy, r))
        img = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA)
        if kind == 3:
            img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.6, 1.2))
        ramp = 1 + rng.uniform(-0.4, 0.4) * (np.arange(W)[None, :] / W - 0.5)
        img = img * ramp * rng.uniform(0.6, 1.0)
        if f % 3 == 0:
            img = img + rng.normal(0, rng.uniform(1, 6), img.shape)
        name = os.path.join(folder, f"s{f:04d}.png")
        cv2.imwrite(name, np.clip(np.round(img), 0, 255).astype(np.uint8))
        scenes.append({"file": name, "markers": markers})
    return scenes


def cv_detect(img, refine):
    params = cv2.aruco.DetectorParameters()
    if refine:
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(DICTIONARY, params).detectMarkers(img)
    if ids is None:
        return {}
    return {int(i): np.array(c).reshape(4, 2) for i, c in zip(ids.ravel(), corners)}


def sins_detect(sins, path, flags, out):
    subprocess.run([sins, "detect", path, "--json", out] + flags, check=True, capture_output=True)
    with open(out) as f:
        return {m["id"]: np.array(m["corners"]) for m in json.load(f)["markers"]}


def main():
    args = sys.argv[1:]
    extra = args[args.index("--") + 1:] if "--" in args else []
    args = args[: args.index("--")] if "--" in args else args
    sins, n, seed = args[0], int(args[1]), int(args[2])
    folder = args[3] if len(args) > 3 else tempfile.mkdtemp()
    os.makedirs(folder, exist_ok=True)
    scenes = draw(n, seed, folder)
    out = os.path.join(folder, "detected.json")
    names = ["sins", "cv2", "cv2 subpix"]
    found = {k: 0 for k in names}
    wrong = {k: [] for k in names}
    errors = {k: [] for k in names}
    alone = {"sins": [], "cv2": []}
    same = differ = 0
    for scene in scenes:
        img = cv2.imread(scene["file"], cv2.IMREAD_GRAYSCALE)
        truth = {m["id"]: m for m in scene["markers"]}
        runs = {
            "sins": sins_detect(sins, scene["file"], extra, out),
            "cv2": cv_detect(img, False),
            "cv2 subpix": cv_detect(img, True),
        }
        for k, detected in runs.items():
            for i, c in detected.items():
                e = np.linalg.norm(c - np.array(truth[i]["corners"]), axis=1) if i in truth else None
                if e is None or e.max() > 5:
                    wrong[k].append((os.path.basename(scene["file"]), i))
                else:
                    found[k] += 1
                    errors[k].extend(e.tolist())
        ours, theirs = set(runs["sins"]), set(runs["cv2"]) | set(runs["cv2 subpix"])
        for i in sorted((ours - theirs) & truth.keys()):
            alone["sins"].append((os.path.basename(scene["file"]), i, round(truth[i]["size"])))
        for i in sorted((theirs - ours) & truth.keys()):
            alone["cv2"].append((os.path.basename(scene["file"]), i, round(truth[i]["size"])))
        # The default mode unrefined is OpenCV's pipeline (the decimated mode always refines).
        unrefined = sins_detect(sins, scene["file"], ["--no-refine"], out)
        for i in unrefined.keys() & runs["cv2"].keys():
            if np.abs(unrefined[i] - runs["cv2"][i]).max() < 1e-4:
                same += 1
            else:
                differ += 1
                print("unrefined corners differ:", os.path.basename(scene["file"]), i,
                      unrefined[i].tolist(), runs["cv2"][i].tolist())
    total = sum(len(s["markers"]) for s in scenes)
    print(f"{n} scenes, {total} markers, seed {seed}, cv2 {cv2.__version__}, sins flags {extra}")
    for k in names:
        e = np.array(errors[k] or [0.0])
        print(f"{k:11s} found {found[k]:5d}  wrong {len(wrong[k]):3d}  corner error mean {e.mean():.3f}"
              f"  95 % {np.percentile(e, 95):.3f}  max {e.max():.3f} px  {wrong[k][:6]}")
    print(f"found by sins alone: {len(alone['sins'])}, by cv2 alone: {len(alone['cv2'])} {alone['cv2'][:40]}")
    print(f"unrefined corners equal to cv2's: {same} of {same + differ}")


if __name__ == "__main__":
    main()
