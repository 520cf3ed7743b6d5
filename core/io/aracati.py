"""The ARACATI 2014 labelled segments in their authors' tool's CSV format (SonarClassifier).

Sensors2017_d10_gd.csv:  count; then per frame 'frameId, nSegments' and one line per segment:
    segId, x, y, meanIntensity, dx, dy, stdIntensity, angle, pixelCount, perimeter, area, convexHullArea, hu1..hu7,
Sensors2017_d10_svm.csv: count; then per frame 'frameId, info, nSegments' and lines 'segId, label, objectId'.
Sensors2017_d10_wt.csv:  count; then 'frameId,imagePath'.
Labels: 1 pole, 2 wharf, 3 boat hull, 4 stone, 5 fish, 6 swimmer; -1 unlabelled.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ImportProblem

LABELS = {1: "pole", 2: "wharf", 3: "boat hull", 4: "stone", 5: "fish", 6: "swimmer"}
GD_COLUMNS = ["seg_id", "x", "y", "mean_intensity", "dx", "dy", "std_intensity", "angle", "pixel_count", "perimeter",
              "area", "hull_area"] + [f"hu{i}" for i in range(1, 8)]


@dataclass
class AracatiSegments:
    frame: np.ndarray                       # (N,) frame id
    seg: np.ndarray                         # (N,) segment id within its frame
    values: np.ndarray                      # (N, 19) the gd columns
    label: np.ndarray                       # (N,) label code, -1 unlabelled
    object_id: np.ndarray                   # (N,)
    image_paths: dict[int, str] = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return self.values[:, GD_COLUMNS.index(name)]

    def labelled(self) -> "AracatiSegments":
        m = self.label > 0
        return AracatiSegments(self.frame[m], self.seg[m], self.values[m], self.label[m], self.object_id[m], self.image_paths)

    def class_names(self) -> np.ndarray:
        return np.array([LABELS.get(int(c), "unlabelled") for c in self.label])

    def features(self) -> dict[str, np.ndarray]:
        """The paper's segment description (section 3.3) from the CSV columns."""
        w, h = self.column("dx"), self.column("dy")
        area, hull = self.column("area"), self.column("hull_area")
        d = {"width": w, "height": h, "inertia_ratio": w / np.maximum(h, 1e-12),
             "std_intensity": self.column("std_intensity"), "mean_intensity": self.column("mean_intensity"),
             "area": area, "hull_area": hull, "convexity": area / np.maximum(hull, 1e-12),
             "perimeter": self.column("perimeter"), "pixel_count": self.column("pixel_count")}
        for i in range(1, 8):
            d[f"hu{i}"] = self.column(f"hu{i}")
        return d


def _lines(path: Path) -> list[str]:
    if not path.exists():
        raise ImportProblem(path, "no such file")
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]


def read_aracati(folder: str | Path, prefix: str = "Sensors2017_d10") -> AracatiSegments:
    folder = Path(folder)
    gd, svm, wt = (folder / f"{prefix}_{k}.csv" for k in ("gd", "svm", "wt"))
    feats: dict[tuple[int, int], list[float]] = {}
    L = _lines(gd)
    i = 1
    try:
        while i < len(L):
            fid, n = (int(x) for x in L[i].split(",")[:2])
            i += 1
            for _ in range(n):
                v = [float(x) for x in L[i].rstrip(",").split(",")]
                if len(v) != len(GD_COLUMNS):
                    raise ImportProblem(gd, f"line {i + 1}: {len(v)} values, expected {len(GD_COLUMNS)}")
                feats[(fid, int(v[0]))] = v
                i += 1
    except (ValueError, IndexError):
        raise ImportProblem(gd, f"line {i + 1}: not a segment line ({L[i][:40] if i < len(L) else 'end of file'!r})") from None
    S = _lines(svm)
    j = 1
    rows = []
    try:
        while j < len(S):
            p = S[j].split(",")
            fid, n = int(p[0]), int(p[2])
            j += 1
            for _ in range(n):
                sid, lab, obj = (int(x) for x in S[j].split(",")[:3])
                if (fid, sid) not in feats:
                    raise ImportProblem(svm, f"line {j + 1}: segment {sid} of frame {fid} is not in {gd.name}")
                rows.append((fid, sid, lab, obj))
                j += 1
    except (ValueError, IndexError):
        raise ImportProblem(svm, f"line {j + 1}: not a label line") from None
    paths = {}
    if wt.exists():
        for ln in _lines(wt)[1:]:
            k, _, p = ln.partition(",")
            if k.strip().isdigit():
                paths[int(k)] = p.strip()
    r = np.array(rows, dtype=np.int64).reshape(-1, 4)
    vals = np.array([feats[(f, s)] for f, s, _, _ in rows], dtype=np.float64).reshape(-1, len(GD_COLUMNS))
    return AracatiSegments(r[:, 0], r[:, 1], vals, r[:, 2], r[:, 3], paths)
