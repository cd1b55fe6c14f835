"""export.retone: training sets of rendered frames on real soil, a seeded share re-toned, labels linked."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.surfaces import real_frame, stylised_render

from export import retone


def _set(root: Path, n: int) -> None:
    (root / "image").mkdir(parents=True)
    (root / "label").mkdir()
    for i in range(n):
        cv2.imwrite(str(root / "image" / f"{i}.jpg"), stylised_render(shadow=i % 2 == 1))
        cv2.imwrite(str(root / "label" / f"{i}.png"), np.zeros((128, 128), np.uint8))


def test_the_command_retones_a_seeded_share_links_the_rest_and_the_labels(tmp_path: Path, capsys) -> None:
    _set(tmp_path / "r", 10)
    ref = tmp_path / "ref" / "image"
    ref.mkdir(parents=True)
    cv2.imwrite(str(ref / "a.jpg"), real_frame())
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
    cv2.imwrite(str(ref / "a.jpg"), real_frame())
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
