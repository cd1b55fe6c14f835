"""edge-soup: weight averaging of two checkpoints of one lineage, BN re-estimation, and its failures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the train extra (torch) is not installed")

from support.splits import make_split as _make_split  # noqa: E402

from export import soup, train  # noqa: E402
from export.model import UNet, UNetSpec  # noqa: E402


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory) -> tuple[Path, Path, Path]:
    """A tiny run (A) and a fine-tune of it with different data (B), both by edge-train itself."""
    root = tmp_path_factory.mktemp("soup")
    _make_split(root / "crdld" / "train", 6, 0)
    _make_split(root / "crdld" / "val", 2, 1)
    _make_split(root / "extra", 6, 2)
    common = ["--spec", "tiny", "--batch", "4", "--epochs", "1", "--threads", "1", "--no-progress"]
    assert train.main(["--data", str(root / "crdld"), "--out", str(root / "a"), "--seed", "0", *common]) == 0
    assert train.main(["--data", str(root / "crdld"), "--out", str(root / "b"), "--seed", "1",
                       "--init", str(root / "a" / "best.pt"), "--extra", str(root / "extra"),
                       "--extra-share", "0.5", "--lr", "0.01", *common]) == 0
    return root, root / "a" / "best.pt", root / "b" / "best.pt"


def test_alpha_ends_reproduce_the_parents_and_the_middle_is_between(two_runs) -> None:
    _, a, b = two_runs
    sa = torch.load(a, weights_only=False)["model"]
    sb = torch.load(b, weights_only=False)["model"]
    k = next(k for k, v in sa.items() if v.is_floating_point() and not torch.equal(v, sb[k]))
    assert torch.equal(soup.average_states(sa, sb, 0.0)[k], sa[k])
    assert torch.equal(soup.average_states(sa, sb, 1.0)[k], sb[k])
    mid = soup.average_states(sa, sb, 0.5)[k]
    assert torch.allclose(mid, (sa[k] + sb[k]) / 2)


def test_soup_writes_a_checkpoint_edge_export_can_read_with_bn_re_estimated(two_runs, tmp_path: Path) -> None:
    root, a, b = two_runs
    out = tmp_path / "soup"
    assert soup.main([str(a), str(b), "--alpha", "0.5", "--out", str(out), "--data", str(root / "crdld"),
                      "--extra", str(root / "extra"), "--recalib", "8", "--threads", "1"]) == 0
    ck = torch.load(out / "best.pt", weights_only=False)
    assert ck["soup"]["alpha"] == 0.5 and ck["soup"]["recalib_views"] == 8
    assert 0.3 <= ck["threshold"] <= 0.7
    net = UNet(UNetSpec(**ck["spec"]))
    net.load_state_dict(ck["model"])  # loads: same layers
    plain = soup.average_states(torch.load(a, weights_only=False)["model"], torch.load(b, weights_only=False)["model"], 0.5)
    bn_mean = next(k for k in plain if k.endswith("running_mean"))
    assert not torch.allclose(ck["model"][bn_mean], plain[bn_mean])  # re-estimated, not averaged
    w = next(k for k in plain if k.endswith("weight") and plain[k].ndim == 4)
    assert torch.equal(ck["model"][w], plain[w])  # weights are the average
    meta = json.loads((out / "args.json").read_text())
    assert meta["alpha"] == 0.5 and meta["soup_of"] == [str(a), str(b)]
    assert json.loads((out / "log.jsonl").read_text())["val_iou"] == ck["metrics"]["val_iou"]


def test_a_fine_tune_that_added_layers_is_averaged_with_its_parent_lifted(two_runs, tmp_path: Path) -> None:
    """B = A with a strip-pooling layer added (as edge-train --init does), then trained: A is lifted to B's
    layers as B's fine-tune started (init_state with B's seed), so alpha 0 computes A's function exactly and
    alpha 1 is B's weights."""
    from export.model import init_state

    root, a, _ = two_runs
    cka = torch.load(a, weights_only=False)
    spec_a = UNetSpec(**cka["spec"])
    spec_b = UNetSpec(**{**cka["spec"], "strips": 1})
    start = init_state(cka["model"], spec_a, spec_b, 5)
    trained = {k: v + 0.05 * torch.randn_like(v) if v.is_floating_point() and "running" not in k else v.clone()
               for k, v in start.items()}
    b = tmp_path / "b.pt"
    torch.save({"model": trained, "spec": spec_b.to_dict(), "seed": 5, "epoch": 0, "loss": "bce_dice"}, b)
    x = torch.rand(2, 3, 64, 64)
    net_a = UNet(spec_a)
    net_a.load_state_dict(cka["model"])
    for alpha, want in (("0", None), ("1", trained)):
        out = tmp_path / f"soup{alpha}"
        assert soup.main([str(a), str(b), "--alpha", alpha, "--out", str(out), "--data", str(root / "crdld"),
                          "--recalib", "0", "--threads", "1"]) == 0
        ck = torch.load(out / "best.pt", weights_only=False)
        assert ck["spec"] == spec_b.to_dict() and ck["soup"]["a_lifted"] is True
        if want is None:
            net = UNet(spec_b)
            net.load_state_dict(ck["model"])
            with torch.no_grad():
                assert torch.allclose(net.eval()(x), net_a.eval()(x), atol=1e-5)  # A's function, B's layers
            # and exactly B's starting point (the new layer drawn with B's seed), not another draw
            assert all(torch.equal(ck["model"][k], start[k]) for k in start if k.startswith("strips."))
        else:
            assert all(torch.equal(ck["model"][k], want[k]) for k in want)


def test_bn_views_are_drawn_by_the_extra_share_with_the_training_augmentation(two_runs, tmp_path: Path) -> None:
    """--extra-share sets where the BN views come from (here: all from black frames, or none), and the
    augmentation flags are the ones the views are drawn with (recorded in args.json)."""
    from export.data import AugmentSpec, load_split

    root, a, b = two_runs
    ck = torch.load(b, weights_only=False)
    imgs, labs = load_split(root / "crdld" / "train")
    black = np.zeros_like(imgs)
    pool, pool_labs = np.concatenate([imgs, black]), np.concatenate([labs, labs])
    first_mean = next(k for k in ck["model"] if k.endswith("running_mean"))
    means = {}
    for name, p in (("fields", np.r_[np.ones(len(imgs)), np.zeros(len(imgs))]),
                    ("black", np.r_[np.zeros(len(imgs)), np.ones(len(imgs))])):
        net = UNet(UNetSpec(**ck["spec"]))
        net.load_state_dict(ck["model"])
        soup.recalibrate_bn(net, pool, pool_labs, 8, AugmentSpec(out_size=net.spec.input_size, grey=0.0, brightness=(1, 1),
                                                                  noise=0.0, jpeg=0.0, shadow=0.0), 0, p=p)
        means[name] = net.state_dict()[first_mean].clone()
    assert not torch.allclose(means["fields"], means["black"], atol=1e-3)
    out = tmp_path / "soup"
    assert soup.main([str(a), str(b), "--out", str(out), "--data", str(root / "crdld"), "--extra", str(root / "extra"),
                      "--extra-share", "0.35", "--hard-sun", "0.3", "--camera", "0.4", "--mount", "0.2", "--grey", "0.4",
                      "--recalib", "8", "--threads", "1"]) == 0
    meta = json.loads((out / "args.json").read_text())
    assert (meta["extra_share"], meta["hard_sun"], meta["camera"], meta["mount"], meta["grey"]) == (0.35, 0.3, 0.4, 0.2, 0.4)


def test_bad_inputs_are_one_line_and_exit_2(two_runs, tmp_path: Path, capsys) -> None:
    root, a, _ = two_runs
    other = tmp_path / "other.pt"
    torch.save({"model": UNet(UNetSpec(base=4, levels=2, input_size=64)).state_dict(),
                "spec": UNetSpec(base=4, levels=2, input_size=64).to_dict()}, other)
    for argv, needle in (
        ([str(a), str(tmp_path / "missing.pt")], "missing.pt"),
        ([str(a), str(other)], "different specs"),
        ([str(a), str(a), "--alpha", "1.5"], "--alpha"),
        ([str(a), str(a), "--camera", "1.5"], "--camera"),
        ([str(a), str(a), "--extra-share", "0.3"], "--extra-share"),
    ):
        assert soup.main([*argv, "--out", str(tmp_path / "o"), "--data", str(root / "crdld")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and needle in err, err


def test_model_card_of_a_soup_names_the_average_and_both_parents(two_runs, tmp_path: Path) -> None:
    """A shipped soup's card says it is a weight average (no epochs of its own) and describes both runs."""
    from export import model_card, onnx_export

    root, a, b = two_runs
    out = tmp_path / "soup"
    assert soup.main([str(a), str(b), "--alpha", "0.7", "--out", str(out), "--data", str(root / "crdld"),
                      "--extra", str(root / "extra"), "--recalib", "4", "--threads", "1", "--note", "for the card"]) == 0
    models = tmp_path / "models"
    assert onnx_export.main([str(out / "best.pt"), "--out", str(models), "--calib", str(root / "crdld" / "train" / "image"),
                             "--calib-n", "2", "--val", str(root / "crdld" / "val")]) == 0
    ev = {"data": "val", "size": 512, "notes": "", "model": {"path": "m.onnx", "sha256": "x", "threshold": 0.5},
          "tables": {"all": {"unet-tiles": {"crda": 0.5, "n_images": 2}}}}
    (tmp_path / "ev.json").write_text(json.dumps(ev))
    assert model_card.main(["--models", str(models), "--run", str(out), "--eval", str(tmp_path / "ev.json")]) == 0
    md = (models / "MODEL_CARD.md").read_text()
    assert f"0.3 x `{a}` + 0.7 x `{b}`" in md and "batch-norm statistics re-estimated on 4" in md
    assert f"### Initialisation: `{a.parent}`" in md and f"### Initialisation: `{b.parent}`" in md
    assert "50 % of each epoch from" in md  # B's extra data is described
    assert "Run note: for the card." in md
    card = json.loads((models / "model_card.json").read_text())
    assert card["training"]["epochs_run"] == 0 and card["training"]["alpha"] == 0.7


def test_model_card_says_how_a_soups_bn_statistics_were_made() -> None:
    from export.model_card import _soup_sentence

    base = {"soup_of": ["a.pt", "b.pt"], "alpha": 0.3, "data": "crdld", "extra": ["pseudo"], "grey": 0.3, "seed": 1}
    assert "averaged with the weights (not re-estimated)" in _soup_sentence({**base, "recalib": 0}, [])
    text = _soup_sentence({**base, "recalib": 2048, "extra_share": 0.35, "hard_sun": 0.3, "camera": 0.0}, [])
    assert "re-estimated on 2048 augmented training views" in text and "`pseudo` (35 % of the views)" in text
    assert "hard sun 30 %" in text and "other cameras" not in text and "greyscale 30 %" in text


def test_model_card_names_a_parents_distillation_and_view_aspect() -> None:
    """A parent trained with --teacher/--distill and --crop-aspect is described as such on the card."""
    from export import model_card

    args = {"extra": ["/data/pseudo1"], "extra_share": 0.1, "hard_sun": 0.4, "mount": 0.0,
            "crop_aspect": [0.45, 0.7], "extra_aspect": None, "teacher": "runs/wise/best.pt", "distill": 0.7}
    text = model_card._extras(args)
    assert "10 % of each epoch from `/data/pseudo1`" in text and "hard sun 0.4" in text and "mount" not in text
    assert "every view cropped at width / height 0.45-0.7" in text
    assert "consistency distillation from `runs/wise/best.pt` (70 % of the loss" in text
    assert model_card._extras({"extra": [], "mount": 0.0}) == ""


def test_model_card_describes_a_shared_ancestor_once(tmp_path: Path) -> None:
    """Two parents fine-tuned from one run (the shipped soup's lineage) describe that run once, then point to it."""
    from export import model_card

    def run(name: str, init: str | None) -> Path:
        d = tmp_path / name
        d.mkdir()
        args = {"spec": "edge-ctx4", "spec_dict": {"base": 16}, "loss": "bce_dice", "pos_weight": 3.0, "lr": 1e-4,
                "batch": 8, "seed": 1, "grey": 0.3, "init": init, "extra": []}
        (d / "args.json").write_text(json.dumps(args))
        (d / "log.jsonl").write_text(json.dumps({"epoch": 1, "train_loss": 1.0, "val_loss": 1.0, "val_iou": 0.25,
                                                 "val_threshold": 0.5, "seconds": 100}) + "\n")
        return d / "best.pt"

    base = run("base", None)
    a, b = run("a", str(base)), run("b", str(base))
    seen: set[str] = set()
    md = [*model_card._parent_run(a, seen=seen), *model_card._parent_run(b, seen=seen)]
    assert sum(f"### Initialisation: `{base.parent}`" == line for line in md) == 1
    assert f"`{base}`: its run `{base.parent}` is described above." in md
    assert f"### Initialisation: `{b.parent}`" in md  # a sibling is still described in full
    assert model_card._parent_run(base)[0] == f"### Initialisation: `{base.parent}`"  # no shared state between cards


def test_model_card_describes_a_fold_stem_and_its_output_side() -> None:
    """A fold-stem net (the shipped edge-ctx4f) reads 512 px and writes a 256 px mask: the card says both."""
    from export.model import SPECS
    from export.model_card import _architecture

    text = _architecture(SPECS["edge-ctx4f"].to_dict())
    assert "input 3x512x512" in text and "fold stem to 4 planes" in text and "(256x256)" in text
    assert "4 dilated residual context layers" in text
    plain = _architecture(SPECS["edge-ctx4"].to_dict())
    assert "fold" not in plain and "at the same size" in plain and "input 3x256x256" in plain
