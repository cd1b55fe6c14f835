"""matplotlib, headless, for the lab's report plots (an optional dependency: the dev extra)."""

from __future__ import annotations

import logging
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)


def pyplot_or_none(path: Path) -> ModuleType | None:
    """``matplotlib.pyplot`` on the Agg backend, or None (with one warning naming ``path``) when it is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log.warning("matplotlib not installed: skipping %s (pip install croprow-edge[dev])", path)
        return None
    return plt
