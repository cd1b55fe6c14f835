"""edge-train's consistency distillation (--teacher, --distill) and the two halves of the augmentation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the train extra (torch) is not installed")

from export import train  # noqa: E402
from export.conditions import greyscale  # noqa: E402
from export.data import AugmentSpec, augment, augment_appearance, augment_geometry, eval_view, load_split  # noqa: E402
from export.model import UNet, load_net  # noqa: E402
from export.model_card import _parent_run  # noqa: E402


def test_augment_is_the_scene_then_light_and_camera_from_one_stream(data: Path) -> None:
    imgs, labs = load_split(data / "train", limit=1)
    spec = AugmentSpec(out_size=128, hard_sun=1.0, camera=1.0, grey=0.5)
    for seed in range(4):
        img, lab = augment(imgs[0], labs[0], spec, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        scene, lab2 = augment_geometry(imgs[0], labs[0], spec, rng)
        assert np.array_equal(augment_appearance(scene, spec, rng), img) and np.array_equal(lab2, lab)
        assert not np.array_equal(scene, img)  # the light-and-camera half changed the scene's pixels


@torch.no_grad()
def _probs(net: UNet, data: Path) -> np.ndarray:
    imgs, labs = load_split(data / "val")
    size = net.spec.input_size
    x = torch.from_numpy(train.preprocess([eval_view(i, lb, size)[0] for i, lb in zip(imgs, labs, strict=True)], size))
    return torch.sigmoid(net(x)).numpy()


def _blank_labels(data: Path, root: Path) -> Path:
    """The split's images with empty labels: whatever rows a net learns from it come from the teacher."""
    import shutil

    import cv2

    shutil.copytree(data / "val", root / "val")
    shutil.copytree(data / "train" / "image", root / "train" / "image")
    (root / "train" / "label").mkdir()
    for p in (data / "train" / "label").iterdir():
        cv2.imwrite(str(root / "train" / "label" / p.name), np.zeros((256, 256), np.uint8))
    return root


def test_the_teacher_target_pulls_the_net_towards_the_teacher(data: Path, tmp_path: Path) -> None:
    common = ["--spec", "tiny", "--batch", "4", "--no-progress", "--lr", "5e-3", "--epochs", "20"]
    assert train.main([*common, "--data", str(data), "--out", str(tmp_path / "teacher"), "--seed", "1"]) == 0
    teacher = tmp_path / "teacher" / "last.pt"
    blank = _blank_labels(data, tmp_path / "blank")
    # nets of another seed on images with empty labels: the label alone teaches "no rows"; with W = 1 (no
    # label term) under strong light and camera changes, the teacher's rows are learnt
    student = ["--data", str(blank), "--seed", "9", "--grey", "0.5", "--camera", "0.5", "--hard-sun", "0.5"]
    assert train.main([*common, *student, "--out", str(tmp_path / "labels")]) == 0
    assert train.main([*common, *student, "--out", str(tmp_path / "student"), "--teacher", str(teacher),
                       "--distill", "1"]) == 0
    t = _probs(load_net(teacher)[0], data)
    from_labels = np.abs(_probs(load_net(tmp_path / "labels" / "last.pt")[0], data) - t).mean()
    s = _probs(load_net(tmp_path / "student" / "last.pt")[0], data)
    from_teacher = np.abs(s - t).mean()
    assert from_teacher < 0.6 * from_labels, (from_labels, from_teacher)
    # and the teacher's rows, not a blur: its row pixels stand out in the student's output
    assert s[t > 0.7].mean() > s[t < 0.3].mean() + 0.2


def test_a_bad_teacher_or_weight_is_one_line_and_exit_2(data: Path, tmp_path: Path, capsys) -> None:
    common = ["--data", str(data), "--spec", "tiny", "--no-progress", "--epochs", "1", "--out", str(tmp_path / "r")]
    assert train.main([*common, "--teacher", str(tmp_path / "missing.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert "missing.pt" in err and "--teacher" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r" / "args.json").exists()  # refused before the run folder gets a record
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    assert train.main([*common, "--teacher", str(tmp_path / "junk.pt")]) == 2
    assert "junk.pt" in capsys.readouterr().err
    assert train.main([*common, "--teacher", str(tmp_path / "junk.pt"), "--distill", "0"]) == 2
    assert "--distill" in capsys.readouterr().err


def test_val_transform_grey_scores_and_chooses_on_grey_val(data: Path, tmp_path: Path) -> None:
    """--val-transform grey: the epoch's val figures (and so best.pt) are the net's on the greyscale val images,
    and the model card says so."""
    common = ["--data", str(data), "--spec", "tiny", "--batch", "4", "--no-progress", "--epochs", "1", "--seed", "3"]
    assert train.main([*common, "--out", str(tmp_path / "grey"), "--val-transform", "grey"]) == 0
    rec = json.loads((tmp_path / "grey" / "log.jsonl").read_text().splitlines()[-1])
    assert json.loads((tmp_path / "grey" / "args.json").read_text())["val_transform"] == "grey"
    net = load_net(tmp_path / "grey" / "last.pt")[0]
    imgs, labs = load_split(data / "val")
    size = net.spec.input_size
    grey = train.evaluate(net, np.stack([greyscale(i) for i in imgs]), labs, size, "bce_dice", 3.0)
    colour = train.evaluate(net, imgs, labs, size, "bce_dice", 3.0)
    assert rec["val_loss"] == pytest.approx(grey["val_loss"], rel=1e-5)
    assert abs(colour["val_loss"] - grey["val_loss"]) > 1e-4  # the transform changed what was scored
    assert "(greyscale val IoU" in "\n".join(_parent_run(tmp_path / "grey" / "last.pt"))


def test_each_view_takes_its_own_teachers_target() -> None:
    """--extra-teacher: the views from the --extra folders are taught by the extra teacher, the others by
    --teacher, each teacher seeing its views at its own input size; one teacher is one batch."""
    from export.model import SPECS

    torch.manual_seed(0)
    a, b = UNet(SPECS["tiny"]).eval(), UNet(SPECS["tiny"]).eval()
    with torch.no_grad():
        for p in b.parameters():
            p.add_(0.3 * torch.randn_like(p))
    rng = np.random.default_rng(0)
    scenes = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8) for _ in range(5)]
    is_extra = np.array([False, True, True, False, True])
    got = train._teacher_targets(a, b, scenes, is_extra)
    with torch.no_grad():
        want_a = torch.sigmoid(a(train._to_tensor(scenes, 64)))
        want_b = torch.sigmoid(b(train._to_tensor(scenes, 64)))
    assert got.shape == want_a.shape
    for i, e in enumerate(is_extra):
        torch.testing.assert_close(got[i], (want_b if e else want_a)[i])
    assert not torch.allclose(want_a, want_b, atol=1e-3)  # the two teachers differ, so the choice was seen
    assert torch.equal(train._teacher_targets(a, a, scenes, is_extra), want_a)


def test_the_extra_teacher_needs_a_teacher_and_extra_folders(data: Path, tmp_path: Path, capsys) -> None:
    common = ["--data", str(data), "--spec", "tiny", "--batch", "4", "--no-progress", "--epochs", "1", "--seed", "2"]
    assert train.main([*common, "--out", str(tmp_path / "t")]) == 0
    teacher = str(tmp_path / "t" / "last.pt")
    capsys.readouterr()
    assert train.main([*common, "--out", str(tmp_path / "r"), "--extra-teacher", teacher,
                       "--extra", str(data / "val")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--extra-teacher" in err and len(err.splitlines()) == 1
    assert train.main([*common, "--out", str(tmp_path / "r"), "--teacher", teacher, "--extra-teacher", teacher]) == 2
    assert "--extra" in capsys.readouterr().err
    assert train.main([*common, "--out", str(tmp_path / "r"), "--teacher", teacher, "--extra", str(data / "val"),
                       "--extra-teacher", str(tmp_path / "missing.pt")]) == 2
    assert "missing.pt" in capsys.readouterr().err
    assert not (tmp_path / "r" / "args.json").exists()
    # both teachers in one run: it trains, and the record names both
    assert train.main([*common, "--out", str(tmp_path / "two"), "--teacher", teacher, "--extra", str(data / "val"),
                       "--extra-teacher", teacher, "--distill", "0.7"]) == 0
    args = json.loads((tmp_path / "two" / "args.json").read_text())
    assert args["teacher"] == teacher and args["extra_teacher"] == teacher


def test_the_card_names_the_extra_teacher() -> None:
    from export.model_card import _extras

    base = {"extra": ["renders"], "extra_share": 0.2, "teacher": "runs/gds-50/best.pt", "distill": 0.7}
    assert "taught by" not in _extras(base)
    assert "taught by" not in _extras({**base, "extra_teacher": "runs/gds-50/best.pt"})
    line = _extras({**base, "extra_teacher": "runs/sparse4/last.pt"})
    assert "`runs/gds-50/best.pt`" in line and "views taught by `runs/sparse4/last.pt` instead" in line


def test_the_batch_loss_ignores_the_labels_of_unlabelled_views() -> None:
    """--unlabelled: the label loss is over the labelled views only, the teacher's over all of them; the
    placeholder label of an unlabelled view changes nothing."""
    torch.manual_seed(0)
    logits = torch.randn(4, 1, 16, 16)
    y = (torch.rand(4, 1, 16, 16) > 0.8).float()
    target = torch.rand(4, 1, 16, 16)
    labelled = np.array([True, False, True, False])
    keep = torch.from_numpy(labelled)
    got = train.batch_loss(logits, y, labelled, target, "bce_dice", 3.0, 0.7)
    want = (0.3 * train.loss_fn(logits[keep], y[keep], "bce_dice", 3.0)
            + 0.7 * torch.nn.functional.binary_cross_entropy_with_logits(logits, target))
    torch.testing.assert_close(got, want)
    y2 = y.clone()
    y2[~keep] = 1 - y2[~keep]
    torch.testing.assert_close(train.batch_loss(logits, y2, labelled, target, "bce_dice", 3.0, 0.7), got)
    everything = np.ones(4, bool)
    torch.testing.assert_close(train.batch_loss(logits, y, everything, None, "bce_dice", 3.0, 0.7),
                               train.loss_fn(logits, y, "bce_dice", 3.0))
    torch.testing.assert_close(train.batch_loss(logits, y, ~everything, target, "bce_dice", 3.0, 0.7),
                               0.7 * torch.nn.functional.binary_cross_entropy_with_logits(logits, target))


def test_unlabelled_frames_are_taught_by_the_teacher(data: Path, tmp_path: Path, capsys) -> None:
    """--unlabelled DIR: refused in one line (exit 2) without --teacher, with a share but no folders, or with an
    empty folder; with a teacher its frames join each epoch (the share of the views asked for) and the record
    counts them."""
    common = ["--data", str(data), "--spec", "tiny", "--batch", "4", "--no-progress", "--epochs", "1", "--seed", "4"]
    unl = tmp_path / "unl" / "image"
    unl.mkdir(parents=True)
    import shutil
    for p in (data / "val" / "image").iterdir():
        shutil.copy(p, unl / p.name)
    assert train.main([*common, "--out", str(tmp_path / "r"), "--unlabelled", str(unl.parent)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--unlabelled" in err and "--teacher" in err and len(err.splitlines()) == 1
    assert train.main([*common, "--out", str(tmp_path / "t")]) == 0
    teacher = str(tmp_path / "t" / "last.pt")
    assert train.main([*common, "--out", str(tmp_path / "r"), "--teacher", teacher, "--unlabelled-share", "0.2"]) == 2
    assert "--unlabelled-share" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert train.main([*common, "--out", str(tmp_path / "r"), "--teacher", teacher,
                       "--unlabelled", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert "empty" in err and len(err.splitlines()) == 1
    (tmp_path / "empty" / "junk.jpg").write_bytes(b"not an image")
    assert train.main([*common, "--out", str(tmp_path / "r"), "--teacher", teacher,
                       "--unlabelled", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert "junk.jpg" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r" / "args.json").exists()
    # 8 train images + a third of the views from the 4 frames (round(0.33 / 0.67 * 8) = 4)
    assert train.main([*common, "--out", str(tmp_path / "s"), "--teacher", teacher, "--distill", "0.5",
                       "--unlabelled", str(unl.parent), "--unlabelled-share", "0.33"]) == 0
    args = json.loads((tmp_path / "s" / "args.json").read_text())
    assert (args["unlabelled_images"], args["unlabelled_per_epoch"], args["train_images"]) == (4, 4, 8)
    from export.model_card import _extras

    assert "4 of 4 unlabelled frames from" in _extras(args) and "taught by the teacher alone" in _extras(args)
