"""edge-suite: the model and the baseline side by side under named conditions, on a tiny set."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lab.evaluate import main as eval_main
from lab.render_set import render_set
from lab.suite import main


@pytest.fixture(scope="module")
def tiny_val(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("val")
    render_set(root, "dr", 2, seed=3, progress=False)
    return root


def test_suite_scores_model_and_baseline_per_condition(tiny_val: Path, tmp_path: Path) -> None:
    out = tmp_path / "suite"
    rc = main([str(tiny_val), "--out", str(out), "--rendered", "1", "--render-dir", str(tmp_path / "r"),
               "--conditions", "clean,greyscale,height-1.5m,render:lettuce,crop:onion", "--no-progress", "--threads", "1"])
    assert rc == 0
    s = json.loads((out / "suite.json").read_text())
    assert [c["condition"] for c in s["conditions"]] == ["clean", "greyscale", "height-1.5m", "render:lettuce",
                                                         "crop:onion"]
    assert [c["group"] for c in s["conditions"]][-2:] == ["rendered", "held-out crop"]
    assert len(s["methods"]) == 2 and s["methods"][-1] == "exg-otsu-hough"
    for c in s["conditions"]:
        assert c["n_images"] >= 1
        for m in s["methods"]:
            assert {"crda", "row_precision", "row_recall", "centre_hit_rate", "centre_angle_err_deg"} <= set(c["methods"][m])
        lim = c["label_limit"]  # the labels' own limit: defined on the images with 3+ straight label rows
        assert set(lim) == {"crda", "n_images"} and 0 <= lim["n_images"] <= c["n_images"]
        assert (lim["crda"] is None) == (lim["n_images"] == 0)
        assert lim["crda"] is None or 0.0 <= lim["crda"] <= 1.0
    md = (out / "report.md").read_text()
    assert "| condition | group | n | CRDA model / base" in md and "| height-1.5m | mount |" in md
    assert "labels' limit (CRDA) |" in md
    # the same run gives the same numbers (conditions and rendered sets are deterministic)
    rc = eval_main(["--suite", str(tiny_val), "--out", str(tmp_path / "again"), "--rendered", "1",
                    "--render-dir", str(tmp_path / "r2"), "--conditions",
                    "clean,greyscale,height-1.5m,render:lettuce,crop:onion",
                    "--no-progress", "--threads", "1"])
    assert rc == 0
    t = json.loads((tmp_path / "again" / "suite.json").read_text())
    assert [c["methods"] for c in t["conditions"]] == [c["methods"] for c in s["conditions"]]


def test_unknown_condition_is_one_clear_line(tiny_val: Path, tmp_path: Path, capsys) -> None:
    assert main([str(tiny_val), "--out", str(tmp_path / "x"), "--conditions", "clean,fog"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fog" in err[0]


def test_the_held_out_crops_are_in_no_training_profile() -> None:
    """crop:onion and crop:brassica measure crops no model saw rendered: no randomised (training) profile draws
    them, over many frames of each."""
    import numpy as np

    from lab.render_set import PROFILES, RANDOM_PROFILES
    from lab.suite import HELD_OUT, RENDERED

    assert set(HELD_OUT) <= set(PROFILES) and not set(HELD_OUT) & set(RENDERED)
    for name, (sample, _) in RANDOM_PROFILES.items():
        crops = {sample(np.random.default_rng([7, k]))[0].crop for k in range(300)}
        assert not crops & set(HELD_OUT), name
        assert "sugar_beet" in crops


def test_the_rendered_crops_on_real_soil_are_the_same_frames_retoned_from_the_val_images(tiny_val: Path,
                                                                                        tmp_path: Path) -> None:
    """soil:lettuce scores render:lettuce's frames and labels, each frame on one val image's soil and plant
    colours: the same reference every run, the frame itself changed (its soil is the reference's)."""
    import numpy as np

    from lab.suite import load_item, on_real_soil, rendered_set

    args = ["--rendered", "2", "--render-dir", str(tmp_path / "r"), "--no-progress", "--threads", "1"]
    assert main([str(tiny_val), "--out", str(tmp_path / "s"), "--conditions", "render:lettuce,soil:lettuce", *args]) == 0
    s = json.loads((tmp_path / "s" / "suite.json").read_text())
    rendered, soil = s["conditions"]
    assert soil["group"] == "rendered, real soil" and soil["n_images"] == rendered["n_images"] == 2
    assert soil["label_limit"] == rendered["label_limit"]  # the same labels
    assert "val images" in soil["description"]
    folder = rendered_set("lettuce", 2, tmp_path / "r")
    from lab.evaluate import list_labelled

    items = [(*load_item(i, lab), i.name) for i, lab in list_labelled(folder)]
    real = [load_item(i, lab)[0] for i, lab in list_labelled(tiny_val)]
    a, b = on_real_soil(items, real, "lettuce"), on_real_soil(items, real, "lettuce")
    for (x, lx, _), (y, _, _), (orig, lo, _) in zip(a, b, items, strict=True):
        assert np.array_equal(x, y) and np.array_equal(lx, lo)  # deterministic; labels untouched
        assert np.abs(x.astype(int) - orig.astype(int)).mean() > 5  # the surface did change
    assert main([str(tmp_path / "empty"), "--out", str(tmp_path / "e"), "--conditions", "soil:lettuce", *args]) == 2
