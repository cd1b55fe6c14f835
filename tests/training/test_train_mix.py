"""edge-train with rendered frames mixed in at a fixed share, mount / hard-sun / camera augmentation, and resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the train extra (torch) is not installed")

from support.splits import make_split as _make_split  # noqa: E402

from export import train  # noqa: E402
from export.data import AugmentSpec, augment, label_rows, load_split  # noqa: E402


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("mix")
    _make_split(root / "crdld" / "train", 6, 0)
    _make_split(root / "crdld" / "val", 2, 1)
    _make_split(root / "extra", 9, 2)
    return root


def test_mount_augmentation_moves_the_label_with_the_image(data: Path) -> None:
    imgs, labs = load_split(data / "crdld" / "train", limit=2)
    rows = label_rows(labs)
    spec = AugmentSpec(out_size=128, mount=1.0, hard_sun=1.0, camera=1.0, crop_area=(1.0, 1.0), crop_aspect=(1.0, 1.0),
                       rotate_deg=0.0, hflip=0.0, plant_size=0.0, shadow=0.0, grey=0.0, blur=0.0, noise=0.0, jpeg=0.0)
    a = augment(imgs[0], labs[0], spec, np.random.default_rng(4), rows[0])
    b = augment(imgs[0], labs[0], spec, np.random.default_rng(4), rows[0])
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    img, lab = a
    assert lab.any() and not np.array_equal(lab, (labs[0][::4, ::4] > 0).astype(np.uint8))
    # the image's green lines lie under the moved label (the test images draw rows green)
    f = img.astype(np.float32)
    exg = 2 * f[..., 1] - f[..., 0] - f[..., 2]
    assert exg[lab > 0].mean() > exg[lab == 0].mean()


def test_extra_share_sets_the_epoch_mix_and_resumes(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    common = ["--data", str(data / "crdld"), "--extra", str(data / "extra"), "--extra-share", "0.25", "--mount", "0.5",
              "--hard-sun", "0.5", "--camera", "0.5", "--out", str(out), "--spec", "tiny", "--batch", "4",
              "--no-progress", "--seed", "3", "--note", "mix test"]
    assert train.main([*common, "--epochs", "1"]) == 0
    args = json.loads((out / "args.json").read_text())
    assert args["extra_images"] == 9 and args["extra_per_epoch"] == 2 and args["note"] == "mix test"
    assert train.main([*common, "--epochs", "2"]) == 0
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2] and all(np.isfinite(r["val_loss"]) for r in log)


def test_extra_share_without_extras_is_refused(data: Path, tmp_path: Path, capsys) -> None:
    rc = train.main(["--data", str(data / "crdld"), "--extra-share", "0.3", "--out", str(tmp_path / "r"),
                     "--spec", "tiny", "--no-progress"])
    assert rc == 2
    assert "--extra-share" in capsys.readouterr().err


@pytest.fixture
def crop_aspects(monkeypatch) -> list[tuple[float, float]]:
    """The crop w/h range of every training view edge-train makes (a spy on its view maker)."""
    seen: list[tuple[float, float]] = []
    real = train.augment_geometry

    def spy(img, lab, spec, rng, rows=None):
        seen.append(spec.crop_aspect)
        return real(img, lab, spec, rng, rows)

    monkeypatch.setattr(train, "augment_geometry", spy)
    return seen


def test_extra_aspect_crops_only_the_extra_views_at_their_own_aspect(data: Path, tmp_path: Path,
                                                                     crop_aspects: list) -> None:
    seen = crop_aspects
    out = tmp_path / "run"
    assert train.main(["--data", str(data / "crdld"), "--extra", str(data / "extra"), "--extra-share", "0.25",
                       "--extra-aspect", "0.5625", "0.5625", "--out", str(out), "--spec", "tiny", "--batch", "4",
                       "--epochs", "1", "--no-progress", "--seed", "3"]) == 0
    # 6 CRDLD views at the default range, 2 extra views (a quarter of the epoch) at the tiles' aspect
    assert sorted(seen) == sorted([AugmentSpec.crop_aspect] * 6 + [(0.5625, 0.5625)] * 2)
    assert json.loads((out / "args.json").read_text())["extra_aspect"] == [0.5625, 0.5625]


def test_crop_aspect_sets_every_view_and_extra_aspect_overrides_the_extras(data: Path, tmp_path: Path,
                                                                           crop_aspects: list) -> None:
    seen = crop_aspects
    common = ["--data", str(data / "crdld"), "--extra", str(data / "extra"), "--extra-share", "0.25",
              "--crop-aspect", "0.5", "0.6", "--spec", "tiny", "--batch", "4", "--epochs", "1", "--no-progress",
              "--seed", "3"]
    assert train.main([*common, "--out", str(tmp_path / "a")]) == 0
    assert seen == [(0.5, 0.6)] * 8  # the 6 CRDLD views and the 2 extra ones
    assert json.loads((tmp_path / "a" / "args.json").read_text())["crop_aspect"] == [0.5, 0.6]
    seen.clear()
    assert train.main([*common, "--extra-aspect", "0.7", "0.7", "--out", str(tmp_path / "b")]) == 0
    assert sorted(seen) == sorted([(0.5, 0.6)] * 6 + [(0.7, 0.7)] * 2)


def test_extra_grey_sets_the_greyscale_share_of_the_extra_views_only(data: Path, tmp_path: Path, monkeypatch) -> None:
    seen: list[float] = []
    real = train.augment_appearance

    def spy(img, spec, rng):
        seen.append(spec.grey)
        return real(img, spec, rng)

    monkeypatch.setattr(train, "augment_appearance", spy)
    out = tmp_path / "run"
    assert train.main(["--data", str(data / "crdld"), "--extra", str(data / "extra"), "--extra-share", "0.25",
                       "--grey", "1.0", "--extra-grey", "0.25", "--out", str(out), "--spec", "tiny", "--batch", "4",
                       "--epochs", "1", "--no-progress", "--seed", "3"]) == 0
    # 6 CRDLD views always grey, 2 extra views (a quarter of the epoch) grey a quarter of the time
    assert sorted(seen) == [0.25] * 2 + [1.0] * 6
    assert json.loads((out / "args.json").read_text())["extra_grey"] == 0.25


@pytest.mark.parametrize("argv", [["--extra-grey", "1.5"], ["--extra-grey", "nan"], ["--extra-grey", "0.5", "--no-extra"]])
def test_a_bad_extra_grey_is_refused(data: Path, tmp_path: Path, capsys, argv: list[str]) -> None:
    extra = [] if "--no-extra" in argv else ["--extra", str(data / "extra")]
    rc = train.main(["--data", str(data / "crdld"), *extra, *[a for a in argv if a != "--no-extra"],
                     "--out", str(tmp_path / "r"), "--spec", "tiny", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "--extra-grey" in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()  # refused before anything is written


@pytest.mark.parametrize("bad", [("0.8", "0.5"), ("0", "0.5"), ("0.5", "inf")])
def test_a_bad_crop_aspect_is_refused(data: Path, tmp_path: Path, capsys, bad: tuple[str, str]) -> None:
    assert train.main(["--data", str(data / "crdld"), "--crop-aspect", *bad, "--out", str(tmp_path / "r"),
                       "--spec", "tiny", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--crop-aspect" in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()  # refused before anything is written


@pytest.mark.parametrize("extra", [True, False])
def test_a_bad_extra_aspect_is_refused(data: Path, tmp_path: Path, capsys, extra: bool) -> None:
    argv = ["--data", str(data / "crdld"), "--extra-aspect", *(("0.8", "0.5") if extra else ("0.5", "0.6")),
            "--out", str(tmp_path / "r"), "--spec", "tiny", "--no-progress"]
    if extra:
        argv += ["--extra", str(data / "extra")]
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    assert "--extra-aspect" in err and "Traceback" not in err


@pytest.mark.parametrize("flag,value", [("--grey", "1.5"), ("--mount", "-0.1"), ("--hard-sun", "nan"),
                                        ("--camera", "2")])
def test_a_probability_out_of_range_is_refused(data: Path, tmp_path: Path, capsys, flag: str, value: str) -> None:
    assert train.main(["--data", str(data / "crdld"), flag, value, "--out", str(tmp_path / "r"),
                       "--spec", "tiny", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag in err and "[0, 1]" in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()  # refused before anything is written
