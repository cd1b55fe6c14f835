"""export.refit: training labels redrawn through one vanishing point, or kept as drawn where that is not better."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from export import refit
from export.data import read_label
from lab.labels import label_rows


def _label(lines) -> np.ndarray:
    lab = np.zeros((512, 512), np.uint8)
    for (xb, yb), (xt, yt) in lines:
        cv2.line(lab, (xb, yb), (xt, yt), 1, 7)
    return lab


def _meeting_spread(lab: np.ndarray) -> float:
    """How far apart (px) the pairwise intersections of a label's straight rows lie."""
    lines = [np.polyfit(r.points[:, 1], r.points[:, 0], 1) for r in label_rows(lab)]  # x = a y + b
    pts = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            (a1, b1), (a2, b2) = lines[i], lines[j]
            y = (b2 - b1) / (a1 - a2)
            pts.append((a1 * y + b1, y))
    pts = np.array(pts)
    return float(np.ptp(pts, axis=0).max())


def test_rows_that_nearly_meet_are_redrawn_through_one_point_over_the_label_fits_extent() -> None:
    lab = _label([((60, 511), (236, 0)), ((256, 511), (270, 0)), ((452, 511), (276, 0))])
    out = refit.refit_label(lab)
    assert out.reason == "redrawn" and out.label is not None and len(out.shifts_px) == 3
    assert max(out.shifts_px) < 12
    assert _meeting_spread(out.label > 0) < 0.2 * _meeting_spread(lab)
    # a row drawn from halfway up is continued to the image border, as the label fit (and CRDA's ground truth)
    # continues it: there the redrawn row is where the fit puts it, within the bound
    short = _label([((60, 511), (236, 0)), ((256, 511), (266, 0)), ((452, 300), (276, 0))])
    fit = {round(r.x_bottom) for r in label_rows(short)}
    out = refit.refit_label(short)
    assert out.label is not None and len(fit) == 3
    ys = np.flatnonzero((out.label > 0)[:, 480:].any(axis=1))
    assert ys.max() > 380  # the third row now runs on past y = 300 to the image's right edge


def test_the_two_halves_of_the_refit_can_be_taken_one_at_a_time() -> None:
    # three rows that nearly meet; the right one drawn only from y = 300 up
    short = _label([((60, 511), (236, 0)), ((256, 511), (266, 0)), ((452, 300), (276, 0))])
    right = (short > 0)[:, 400:]
    # drawn extent: through one point, but nothing below where the annotator started the right row
    out = refit.refit_label(short, extent="drawn")
    assert out.reason == "redrawn" and max(out.shifts_px) < 12
    assert _meeting_spread(out.label > 0) < 0.2 * _meeting_spread(short)
    assert np.flatnonzero((out.label > 0)[:, 400:].any(axis=1)).max() <= np.flatnonzero(right.any(axis=1)).max() + 8
    # own lines: no row moves, the right row is continued down to the image border along its own line
    own = refit.refit_label(short, lines="own")
    assert own.reason == "redrawn" and max(own.shifts_px) < 1e-6
    assert np.flatnonzero((own.label > 0)[:, 480:].any(axis=1)).max() > 380
    assert _meeting_spread(own.label > 0) == pytest.approx(_meeting_spread(short), rel=0.2)
    with pytest.raises(ValueError, match="extent"):
        refit.refit_label(short, extent="sideways")


def test_labels_the_refit_would_not_improve_are_kept_as_drawn() -> None:
    two = _label([((100, 511), (240, 0)), ((400, 511), (270, 0))])
    assert refit.refit_label(two).label is None and "fewer than 3" in refit.refit_label(two).reason
    curved = np.zeros((512, 512), np.uint8)
    ys = np.arange(512)
    pts = np.stack([200 + 0.0006 * (ys - 256) ** 2, ys], 1).astype(np.int32)
    cv2.polylines(curved, [pts], False, 1, 7)
    lab = np.maximum(curved, _label([((40, 511), (230, 0)), ((460, 511), (280, 0))]))
    assert refit.refit_label(lab).label is None
    # nearly parallel rows with one leaning: their meeting point is ill-conditioned, the move too large
    lean = _label([((100, 511), (110, 0)), ((250, 511), (262, 0)), ((400, 511), (440, 0))])
    out = refit.refit_label(lean)
    assert out.label is None and "would move" in out.reason and max(out.shifts_px) > 12


def test_edge_refit_writes_a_training_root_and_refuses_bad_input_in_one_line(data: Path, tmp_path: Path,
                                                                             capsys) -> None:
    out = tmp_path / "refit"
    assert refit.main(["--data", str(data), "--out", str(out), "--no-progress"]) == 0
    assert "8 of 8 train labels redrawn" in capsys.readouterr().out
    assert (out / "train" / "image").resolve() == (data / "train" / "image").resolve()
    assert (out / "val").resolve() == (data / "val").resolve()
    log = [json.loads(line) for line in (out / "refit.jsonl").read_text().splitlines()]
    assert len(log) == 8 and all(r["redrawn"] for r in log)
    for i in range(8):  # the split's rows meet exactly: redrawn, they stay where they were
        old = read_label(data / "train" / "label" / f"{i}.jpg", (512, 512))
        new = read_label(out / "train" / "label" / f"{i}.png", (512, 512))
        assert (old & new).sum() / (old | new).sum() > 0.6
    from export.data import list_pairs

    assert len(list_pairs(out / "train")) == 8 and len(list_pairs(out / "val")) == 4
    # again into the same folder, a missing root, a bad bound: one line each, exit 2
    for argv, word in ((["--data", str(data), "--out", str(out)], "not empty"),
                       (["--data", str(tmp_path / "none"), "--out", str(tmp_path / "o2")], "none"),
                       (["--data", str(data), "--out", str(tmp_path / "o3"), "--max-shift-px", "0"], "--max-shift-px")):
        assert refit.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert word in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("bad", ["empty", "junk"])
def test_an_unreadable_label_is_named(data: Path, tmp_path: Path, bad: str, capsys) -> None:
    import shutil

    root = tmp_path / "crdld"
    shutil.copytree(data, root)
    lab = root / "train" / "label" / "3.jpg"
    lab.write_bytes(b"" if bad == "empty" else b"not an image")
    assert refit.main(["--data", str(root), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "3.jpg" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()  # nothing half-made


def test_the_docstring_example_runs() -> None:
    import doctest

    result = doctest.testmod(refit, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
