"""Per-stage profiles for ``edge-bench --profile``: one ``cProfile.Profile`` per stage.

Each stage's entry point is wrapped on the objects of one bench run (never globally for other
code: ``restore`` puts everything back), and its profiler is on only while that stage runs, so a
table shows where *that* stage spends its time: ``decode`` (source read), ``quality``, ``tile``,
``infer`` (preprocessing + onnxruntime), ``stitch``, ``rows``, ``row_ends``, ``steering``, ``publish``.
"""

from __future__ import annotations

import cProfile
import io
import pstats
from collections.abc import Callable
from pathlib import Path
from typing import Any

PROFILED_STAGES = ("decode", "quality", "tile", "infer", "stitch", "rows", "row_ends", "steering", "publish")


class StageProfiler:
    """Wraps the stage entry points of ``pipeline`` and ``source``; ``start``/``stop`` bound the
    measured frames."""

    def __init__(self, pipeline: Any, source: Any) -> None:
        import edge.pipeline as pl

        self.profiles = {s: cProfile.Profile() for s in PROFILED_STAGES}
        self.active = False
        self._undo: list[Callable[[], None]] = []
        self._patch_attr(source, "read", "decode")
        self._patch_attr(pipeline.model, "predict", "infer")
        self._patch_attr(pipeline, "stitch", "stitch")
        self._patch_attr(pipeline, "rows", "rows")
        self._patch_attr(pipeline, "row_ends", "row_ends")
        self._patch_attr(pipeline.steering, "update", "steering")
        for name, stage in (("scale_frame", "tile"), ("cut_scaled", "tile"), ("frame_quality", "quality")):
            orig = getattr(pl, name)
            setattr(pl, name, self.wrap(stage, orig))
            self._undo.append(lambda n=name, o=orig: setattr(pl, n, o))

    def _patch_attr(self, obj: Any, name: str, stage: str) -> None:
        had = name in vars(obj)
        orig = getattr(obj, name)
        setattr(obj, name, self.wrap(stage, orig))
        self._undo.append(lambda: setattr(obj, name, orig) if had else delattr(obj, name))

    def wrap(self, stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` profiled under ``stage`` while the profiler is started."""
        prof = self.profiles[stage]

        def run(*a: Any, **k: Any) -> Any:
            if not self.active:
                return fn(*a, **k)
            prof.enable()
            try:
                return fn(*a, **k)
            finally:
                prof.disable()

        return run

    def start(self) -> None:
        self.active = True

    def stop(self) -> dict[str, cProfile.Profile]:
        self.active = False
        return dict(self.profiles)

    def restore(self) -> None:
        self.active = False
        while self._undo:
            self._undo.pop()()


def format_profiles(profiles: dict[str, cProfile.Profile], top: int = 12) -> str:
    """One table per stage: its ``top`` functions by cumulative time (pstats columns)."""
    out = []
    for stage, prof in profiles.items():
        buf = io.StringIO()
        try:
            st = pstats.Stats(prof, stream=buf)
        except TypeError:  # nothing was recorded for this stage
            continue
        st.strip_dirs().sort_stats("cumulative").print_stats(top)
        body = buf.getvalue().strip().splitlines()
        # drop pstats' preamble up to the total line; keep the total and the table
        first = next((i for i, line in enumerate(body) if "function calls" in line), 0)
        out.append(f"--- profile: {stage} ---")
        out.extend(line for line in body[first:] if line.strip() and not line.strip().startswith(("Ordered by", "List reduced")))
    return "\n".join(out)


def save_profiles(profiles: dict[str, cProfile.Profile], folder: Path) -> list[Path]:
    """``<stage>.pstats`` per stage in ``folder`` (created); the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for stage, prof in profiles.items():
        p = folder / f"{stage}.pstats"
        try:
            prof.dump_stats(str(p))
        except TypeError:
            continue
        paths.append(p)
    return paths
