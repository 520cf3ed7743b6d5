"""Class colours: distinct from each other, from unlabelled grey, and visible on every colormap the
sonar view offers (grey, viridis-like, hot). Okabe-Ito first (colour-blind safe), then Tableau 10."""

from __future__ import annotations

CLASS_PALETTE = ["#009e73", "#d55e00", "#56b4e9", "#f0e442", "#cc79a7", "#e69f00", "#0072b2",
                 "#17becf", "#bcbd22", "#ff9da7", "#9467bd", "#8c564b", "#aec7e8", "#98df8a"]
UNLABELLED = "#c8c8c8"


def next_class_color(used) -> str:
    """The first palette colour no class uses yet (cycling once all are taken)."""
    used = {u.lower() for u in used}
    for c in CLASS_PALETTE:
        if c not in used:
            return c
    return CLASS_PALETTE[len(used) % len(CLASS_PALETTE)]
