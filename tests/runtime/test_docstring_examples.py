"""The runnable examples in the runtime's docstrings (numpydoc ``Examples``) run and hold."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["edge.evidence", "edge.messages", "edge.process", "edge.rows.extract", "edge.rows.threshold", "edge.rows.clustering",
           "edge.rows.track", "edge.daemon"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
