"""The Segments panel's live half: while the dive plays, every shown frame is segmented and named by the
current model in a child process (core/segments/live.py), drawn over the view and placed on the live map.
Mixed into SegmentPanel (it uses the panel's session, overlay, labels and live map)."""

from __future__ import annotations

import time

from .labels import frame_label


class LiveOverlayMixin:
    # --- live: every shown frame segmented and classified off the GUI thread ----------------------
    def _live_classifier(self):
        """The live classifier's child process (started once per session and parameter set)."""
        if self.live is None:
            from sonardesk.core.segments.live import start_live_classifier
            self.live = start_live_classifier(self.session, self.model, self.live_conf.value(), self._live_ready.emit)
            if self.session.live_pipeline is not None:      # a live dive: every recorded ping, from the pipeline
                from sonardesk.core.live.pipeline import IndexFeed
                self.session.live_pipeline.attach("segments", IndexFeed(self.live))
        return self.live

    def _live_conf_changed(self, v: float) -> None:
        if self.live is not None:
            self.live.control("min_confidence", v)

    def close_live(self) -> None:
        if self.live is not None:
            if self.session is not None and self.session.live_pipeline is not None:
                self.session.live_pipeline.release("segments")
            self.live.stop()
            self.live = None

    def _on_live(self, res) -> None:
        s = self.session
        # a frame the operator stopped on is shown from the store (labelling); stale results are dropped
        if s is None or res.frame_idx == self._last_frame or abs(res.frame_idx - s.current_index) > 2:
            return
        t0 = time.perf_counter()
        self.live_result = res
        by_name = {c.name: c for c in s.classes()}
        colors = {g.id: by_name[c].color for g, c in zip(res.segments, res.classes) if c in by_name}
        neutral = {g.id: "#c8c8c8" for g in res.segments if g.id not in colors}
        texts = {g.id: f"{c} {p:.2f}" for g, c, p in zip(res.segments, res.classes, res.confidence) if c is not None}
        self.overlay.set_segments(res.segments, {}, {**neutral, **colors}, None, texts, any_frame=True)
        counts: dict[str, int] = {}
        for c in res.classes:
            if c is not None:
                counts[c] = counts.get(c, 0) + 1
        named = ", ".join(f"{n} {k}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1]))
        unsure = sum(c is None for c in res.classes)
        if self.model is None:
            named = "no model yet"
        elif unsure:
            named = f"{named}, {unsure} unsure" if named else f"{unsure} unsure"
        dropped = self.live.dropped if self.live is not None else 0
        self.live_label.setText(f"live: {frame_label(res.frame_idx)}, {len(res.segments)} segments ({named}), "
                                f"{res.compute_ms:.0f} ms" + (f"; {dropped} frames dropped while busy" if dropped else ""))
        if self.live_map.add(s, res.frame_idx, res.segments, res.classes, res.confidence) and \
                time.perf_counter() - self._live_map_published > 0.25:    # the map follows at 4 Hz
            self.live_map.publish(s)
            self._live_map_published = time.perf_counter()
        res.extra["gui_ms"] = (time.perf_counter() - t0) * 1e3     # what drawing it cost the GUI thread
