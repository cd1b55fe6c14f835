"""edge-render-set: rendered sets in the CRDLD layout with exact labels, the same on every run."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from lab.render_set import main, render_one


def _lines(lab: np.ndarray) -> int:
    n, _ = cv2.connectedComponents((lab[300:] > 127).astype(np.uint8))
    return n - 1


def test_frames_are_a_function_of_seed_profile_and_index() -> None:
    a_img, a_lab, a_rec = render_one("dr", 5, 3)
    b_img, b_lab, b_rec = render_one("dr", 5, 3)
    assert np.array_equal(a_img, b_img) and np.array_equal(a_lab, b_lab) and a_rec == b_rec
    c_img, _, _ = render_one("dr", 5, 4)
    assert not np.array_equal(a_img, c_img)


def test_narrow_rows_show_a_dozen_rows_and_labels_stay_separate() -> None:
    img, lab, rec = render_one("narrow-rows", 0, 0)
    assert img.shape == (512, 512, 3) and lab.shape == (512, 512)
    assert rec["rows_in_view"] >= 12
    assert _lines(lab) >= 6            # labelled rows stay apart in the lower image
    assert 0.01 < (lab > 127).mean() < 0.2


def test_labels_lie_on_the_plants(tmp_path: Path) -> None:
    """The row labels run along vegetation: more green under the label than beside it."""
    img, lab, _ = render_one("maize", 0, 1)
    f = img.astype(np.float32)
    exg = 2 * f[..., 1] - f[..., 0] - f[..., 2]
    on = lab > 127
    near = cv2.dilate(on.astype(np.uint8), np.ones((1, 41), np.uint8)).astype(bool) & ~cv2.dilate(
        on.astype(np.uint8), np.ones((1, 15), np.uint8)).astype(bool)
    assert exg[on].mean() > exg[near].mean() + 5


def test_cli_writes_the_crdld_layout(tmp_path: Path) -> None:
    assert main(["--out", str(tmp_path / "s"), "--profile", "lettuce", "--count", "2", "--seed", "1"]) == 0
    imgs = sorted((tmp_path / "s" / "image").glob("*.jpg"))
    labs = sorted((tmp_path / "s" / "label").glob("*.png"))
    assert len(imgs) == len(labs) >= 1
    assert cv2.imread(str(imgs[0])).shape == (512, 512, 3)
    assert (tmp_path / "s" / "params.jsonl").read_text().count("\n") == 2
    assert main(["--out", str(tmp_path / "t"), "--count", "0"]) == 2


def test_sparse_frames_are_young_gappy_beet_with_labels_on_the_plants() -> None:
    """``sparse``: small, often missing beet among stones; the labels still run along the plants."""
    for i in range(3):
        img, lab, rec = render_one("sparse", 0, i)
        f = rec["field"]
        assert rec["mode"] == "sparse" and f["crop"] == "sugar_beet"
        assert f["plant_scale"] <= 1.0 and f["missing_prob"] >= 0.1 and f["stones"] >= 1.2
        assert rec["rows_labelled"] >= 2 and img.shape == (512, 512, 3)
    f = img.astype(np.float32)
    exg = 2 * f[..., 1] - f[..., 0] - f[..., 2]
    on = lab > 127
    beside = np.roll(on, 60, axis=1) & ~on   # the soil strip between rows, about half a spacing away
    assert exg[on].mean() > exg[beside].mean()


def test_headland_labels_stop_at_the_last_plant() -> None:
    """``headland``: the rows end ``end_ahead_m`` ahead of the camera and their labels stop there; the same
    frame with the end moved out of sight labels the rows on, and is the same image near the camera."""
    img, lab, rec = render_one("headland", 1, 0)   # the end 3.5 m ahead: in view
    assert 0.5 <= rec["end_ahead_m"] <= 12.0 and rec["field"]["row_end_s"] is not None
    img_far, lab_far, rec_far = render_one("headland", 1, 0, end_ahead_m=1000.0)
    on, on_far = lab > 127, lab_far > 127
    assert on.sum() < 0.8 * on_far.sum()             # the labels are cut ...
    assert (on & ~on_far).sum() < 0.01 * on.sum()    # ... not moved
    top = np.nonzero(on.any(axis=1))[0].min()
    assert top > np.nonzero(on_far.any(axis=1))[0].min() + 40
    near = slice(top + 60, None)                     # well below the end: the same frame
    assert np.abs(img[near].astype(int) - img_far[near]).mean() < 1.0
    f = img.astype(np.float32)                       # past the end: no plants along the rows' line
    exg = 2 * f[..., 1] - f[..., 0] - f[..., 2]
    beyond = on_far & ~on
    assert exg[beyond].mean() < exg[on].mean()


def test_canopy_labels_move_side_rows_outward_by_the_leaves_parallax(tmp_path: Path, capsys) -> None:
    """--label-height canopy: the same image, each row drawn at the crop's mean leaf height, so side rows move
    outward (a line above the ground seen from a camera above it spreads from the point below the camera) and the
    row under the camera barely moves; --labels-from redraws a rendered set's labels only, byte for byte for
    ground labels, and refuses a set of another seed in one line."""
    from lab import metrics

    img_g, lab_g, rec_g = render_one("beet-late", 3, 0)
    img_c, lab_c, rec_c = render_one("beet-late", 3, 0, label_height="canopy")
    assert np.array_equal(img_g, img_c) and rec_g["label_height_m"] == 0 and rec_c["label_height_m"] > 0.05
    g = sorted(float(r.x_at(450.0)) for r in metrics.gt_rows_from_label((lab_g > 127).astype(np.uint8)))
    c = sorted(float(r.x_at(450.0)) for r in metrics.gt_rows_from_label((lab_c > 127).astype(np.uint8)))
    assert len(g) == len(c) >= 3
    spread_g, spread_c = g[-1] - g[0], c[-1] - c[0]
    assert spread_c > 1.05 * spread_g
    centre = int(np.argmin([abs(x - 255.5) for x in g]))
    assert abs(c[centre] - g[centre]) < 0.25 * abs(c[0] - g[0])
    src = tmp_path / "src"
    assert main(["--out", str(src), "--profile", "lettuce", "--count", "3", "--seed", "2"]) == 0
    assert main(["--out", str(tmp_path / "g"), "--profile", "lettuce", "--seed", "2", "--labels-from", str(src)]) == 0
    for p in sorted((src / "label").glob("*.png")):
        assert (tmp_path / "g" / "label" / p.name).read_bytes() == p.read_bytes()
    assert (tmp_path / "g" / "image").resolve() == (src / "image").resolve()
    assert main(["--out", str(tmp_path / "c"), "--profile", "lettuce", "--seed", "2", "--label-height", "canopy",
                 "--labels-from", str(src)]) == 0
    capsys.readouterr()
    assert main(["--out", str(tmp_path / "x"), "--profile", "lettuce", "--seed", "9", "--labels-from", str(src)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--seed 9" in err[0] and not (tmp_path / "x").exists()
    assert main(["--out", str(tmp_path / "y"), "--profile", "lettuce", "--labels-from", str(tmp_path / "none")]) == 2


def test_the_renderers_docstring_examples_run() -> None:
    import doctest

    import lab.render

    result = doctest.testmod(lab.render, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
