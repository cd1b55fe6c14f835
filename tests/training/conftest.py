"""Fixtures of the training tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.splits import make_split


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    """A tiny CRDLD-layout dataset made on disk: train (8 images) and val (4), green rows on soil."""
    root = tmp_path_factory.mktemp("crdld")
    make_split(root / "train", 8, 0)
    make_split(root / "val", 4, 1)
    return root
