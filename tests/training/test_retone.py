"""export.retone: rendered frames given a real field's soil and plant colours, their geometry and labels kept."""

from __future__ import annotations

import doctest
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from export import retone


def _render(shadow: bool = False) -> np.ndarray:
    """A stylised frame: reddish soil with clods, three saturated green rows, optionally a hard cast shadow."""
    rng = np.random.default_rng(0)
    img = np.clip(np.array((50, 70, 130), np.float32) + rng.normal(0, 12, (128, 128, 1)), 0, 255)
    for x in (24, 64, 104):
        img[:, x - 4:x + 4] = (30, 190, 50)
    if shadow:
        img[:, :40] *= 0.35
    return img.astype(np.uint8)


def _real() -> np.ndarray:
    """A 'real' frame: grey stony soil and yellow-green plants in two rows elsewhere than the render's."""
    rng = np.random.default_rng(1)
    img = np.clip(np.array((105, 112, 118), np.float32) + rng.normal(0, 20, (128, 128, 1)), 0, 255)
    for x in (44, 86):
        img[10:120, x - 3:x + 3] = (40, 165, 140)
    return img.astype(np.uint8)


def test_the_docstring_example_runs() -> None:
    assert doctest.testmod(retone, raise_on_error=False).failed == 0


def test_soil_takes_the_references_colour_and_plants_stay_where_the_render_put_them() -> None:
    render, real = _render(), _real()
    out = retone.retone(render, real)
    veg_in, veg_out = retone.vegetation(render), retone.vegetation(out)
    assert (veg_in & veg_out).sum() > 0.9 * veg_in.sum()  # the labelled rows are still vegetation
    assert (veg_out & ~cv2.dilate(veg_in.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)).sum() == 0
    soil = ~veg_in
    # the render's reddish soil (R - B = 80) now has the reference's grey (R - B about 13)
    rb = out[soil][:, 2].astype(float).mean() - out[soil][:, 0].astype(float).mean()
    assert abs(rb - 13) < 10
    # the reference's own rows (x = 44, 86) left no green in the soil between the render's rows
    assert not retone.vegetation(out)[:, 40:48].any() and not retone.vegetation(out)[:, 82:90].any()
    # leaves take the reference plants' hue: more red in them than the render's pure green had
    assert out[veg_in][:, 2].mean() > render[veg_in][:, 2].mean() + 40


def test_a_cast_shadow_keeps_its_sharp_edge_on_the_new_soil() -> None:
    render, real = _render(shadow=True), _real()
    out = cv2.cvtColor(retone.retone(render, real), cv2.COLOR_BGR2GRAY).astype(float)
    shade, lit = out[:, 5:15].mean(), out[:, 45:55].mean()
    assert shade < 0.5 * lit
    edge = out[:, 36:39].mean() - out[:, 41:44].mean()  # 3 px either side of the shadow's edge at x = 40
    assert edge < -0.3 * lit


def test_a_rendered_sky_is_kept() -> None:
    render = _render()
    render[:20] = (220, 170, 140)  # bright blue-grey sky along the top
    out = retone.retone(render, _real())
    assert np.array_equal(out[:20], render[:20])


def _set(root: Path, n: int) -> None:
    (root / "image").mkdir(parents=True)
    (root / "label").mkdir()
    for i in range(n):
        cv2.imwrite(str(root / "image" / f"{i}.jpg"), _render(shadow=i % 2 == 1))
        cv2.imwrite(str(root / "label" / f"{i}.png"), np.zeros((128, 128), np.uint8))


def test_the_command_retones_a_seeded_share_links_the_rest_and_the_labels(tmp_path: Path, capsys) -> None:
    _set(tmp_path / "r", 10)
    ref = tmp_path / "ref" / "image"
    ref.mkdir(parents=True)
    cv2.imwrite(str(ref / "a.jpg"), _real())
    leafy = np.clip(np.array((40, 170, 60)) + np.random.default_rng(2).normal(0, 15, (128, 128, 3)), 0, 255)
    cv2.imwrite(str(ref / "b.jpg"), leafy.astype(np.uint8))  # plants cover the frame: not drawn
    args = ["--data", str(tmp_path / "r"), "--ref", str(tmp_path / "ref"), "--share", "0.5", "--seed", "3", "--no-progress"]
    assert retone.main([*args, "--out", str(tmp_path / "o1")]) == 0
    assert "of 10 frames re-toned from 1 references" in capsys.readouterr().out
    assert retone.main([*args, "--out", str(tmp_path / "o2")]) == 0
    log = [json.loads(s) for s in (tmp_path / "o1" / "retone.jsonl").read_text().splitlines()]
    assert log == [json.loads(s) for s in (tmp_path / "o2" / "retone.jsonl").read_text().splitlines()]  # seeded
    toned = [r for r in log if r["ref"] is not None]
    assert 0 < len(toned) < 10 and {r["ref"] for r in toned} == {"a.jpg"}
    out = tmp_path / "o1"
    assert (out / "label").is_symlink() and (out / "label").resolve() == (tmp_path / "r" / "label").resolve()
    for r in log:
        p = out / "image" / r["frame"]
        assert p.is_symlink() == (r["ref"] is None)
        assert p.is_file()


@pytest.mark.parametrize("case", ["no-data", "no-ref", "bad-share", "not-empty", "unreadable-ref"])
def test_bad_input_is_one_line_and_status_2(tmp_path: Path, capsys, case: str) -> None:
    _set(tmp_path / "r", 2)
    ref = tmp_path / "ref"
    ref.mkdir()
    cv2.imwrite(str(ref / "a.jpg"), _real())
    args = {"data": tmp_path / "r", "ref": ref, "out": tmp_path / "o"}
    extra: list[str] = []
    if case == "no-data":
        args["data"] = tmp_path / "missing"
    elif case == "no-ref":
        args["ref"] = tmp_path / "nothing"
    elif case == "bad-share":
        extra = ["--share", "1.5"]
    elif case == "not-empty":
        (tmp_path / "o").mkdir()
        (tmp_path / "o" / "x").write_text("x")
    else:
        (ref / "b.jpg").write_bytes(b"not a jpeg")
    rc = retone.main(["--data", str(args["data"]), "--ref", str(args["ref"]), "--out", str(args["out"]), *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and err.startswith("edge-retone: ")
    if case == "unreadable-ref":
        assert "b.jpg" in err
