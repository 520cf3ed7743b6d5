"""Segmentation parameters: Table 2 of the segmentation paper (P900-130, 16-bit) and per-sonar presets."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace


@dataclass(frozen=True)
class SegmentationParams:
    """Section 3.2 of 'Object Recognition and Semantic Mapping for Underwater Vehicles Using Sonar Data'.

    h_peak is in intensity counts of a `bit_depth`-bit image; `for_bit_depth` rescales it.
    """

    h_peak: float = 132.0       # minimum height of an intensity peak above the running mean
    win_sz: int = 100           # bins in the running mean I_mean (Eq. 1)
    d_seg: int = 4              # pixels: gaps narrower than this do not split a segment
    min_seg: int = 20           # pixels
    max_seg: int = 9000         # pixels
    bit_depth: int = 16
    grow_fraction: float = 0.0  # segments take pixels above I_mean + grow_fraction*h_peak; 0 is the paper's rule.
    #                             Strongly speckled seabeds percolate at 0 (pixels above their mean are ~37%).

    def for_bit_depth(self, bits: int) -> "SegmentationParams":
        if bits == self.bit_depth:
            return self
        return replace(self, h_peak=self.h_peak * (2**bits - 1) / (2**self.bit_depth - 1), bit_depth=bits)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "SegmentationParams":
        return cls(**{k: v for k, v in d.items() if k in cls.__dataclass_fields__})


# Per sonar model. The P900-130 row is Table 2; the simulated sonars are scaled to the simulator's counts
# (its gain puts the seabed at a few hundred counts, like the P900's 0-335 background band).
PRESETS: dict[str, SegmentationParams] = {
    "BlueView P900-130": SegmentationParams(),
    "BlueView P900-130 (simulated)": SegmentationParams(h_peak=8000.0, grow_fraction=0.3),
    "Gemini 720i": SegmentationParams(h_peak=6000.0, win_sz=60, d_seg=3, min_seg=12, max_seg=6000, grow_fraction=0.3),
    # simulated Gemini dives stored as the sonar stores them (8-bit compressed, core/sim/recording.py): the
    # linear rescale of the 16-bit row puts h_peak at 23 levels, inside the floor's speckle (no object found).
    # Chosen by mean F1 on a bay-cinder and a pool-multi dive (seed 21, 15 frames each; benchmarks/
    # bench_sim_gemini_segments.py) in three grids: 45 settings of h_peak 60-140 put the best at the edge
    # (60); 45 of h_peak 25-65 x grow x win chose 55 / 0.75 / 60; 48 of h_peak 35-65 x grow 0.75 / 1.0 x win
    # 40 / 60 x max_seg 1000 / 2000 / 6000 chose 45 / 0.75 / 60 / 2000 (search F1 0.517; at max_seg 6000, 0.435:
    # one segment grown over the floor's leading edge and the near water swallowed what lay there). On
    # seed-22 dives, never searched on: recall 0.32 / 0.61, precision 0.38 / 0.46 (bay / pool). The stop-27
    # row (h_peak 120, win 40, grow 0.3, max_seg 6000) was chosen so for the full-scale chain; on the dives
    # recorded as now it finds 0.0 / 0.03 of the objects.
    "Gemini 720i (simulated)": SegmentationParams(h_peak=45.0, win_sz=60, d_seg=3, min_seg=12, max_seg=2000,
                                                  bit_depth=8, grow_fraction=0.75),
    # 8-bit ARIS fans (the watertank data): chosen by benchmarks/bench_watertank.py's search (48 settings)
    # on frames 0-299; on frames 300-599, never searched on: object recall 0.806, segment precision 0.533
    # (the earlier h_peak 110 / grow 0.75, from a sweep on frames 100-159: 0.773 and 0.506)
    "ARIS Explorer 3000": SegmentationParams(h_peak=90.0, win_sz=40, d_seg=3, min_seg=20, max_seg=9000, bit_depth=8,
                                             grow_fraction=1.0),
    "fan images": SegmentationParams(h_peak=90.0, win_sz=40, d_seg=3, min_seg=20, max_seg=9000, bit_depth=8,
                                     grow_fraction=1.0),
}


def params_for(model: str, dtype_bits: int = 16) -> SegmentationParams:
    p = PRESETS.get(model, SegmentationParams())
    return p if p.bit_depth == dtype_bits else p.for_bit_depth(dtype_bits)
