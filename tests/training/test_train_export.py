"""Smoke runs of edge-train and edge-export on a handful of synthetic images (full training never runs here)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the train extra (torch) is not installed")

from export import onnx_export, train  # noqa: E402
from export.data import AugmentSpec, augment, load_split  # noqa: E402
from export.model import SPECS, ProbabilityHead, UNet  # noqa: E402


def test_augment_keeps_label_aligned_and_sized(data: Path) -> None:
    imgs, labs = load_split(data / "train", limit=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        im, lb = augment(imgs[0], labs[0], AugmentSpec(out_size=128), rng)
        assert im.shape == (128, 128, 3) and im.dtype == np.uint8
        assert lb.shape == (128, 128) and set(np.unique(lb)) <= {0, 1}
        assert 0.005 < lb.mean() < 0.3  # the thin lines survive crops and resizes
    # a label at half the view's side (a fold stem's output): the same crop, the same lines
    for seed in range(5):
        im, lb = augment(imgs[0], labs[0], AugmentSpec(out_size=128), np.random.default_rng(seed))
        im2, half = augment(imgs[0], labs[0], AugmentSpec(out_size=128, label_size=64), np.random.default_rng(seed))
        assert np.array_equal(im, im2) and half.shape == (64, 64)
        down = cv2.resize(lb.astype(np.float32), (64, 64), interpolation=cv2.INTER_AREA)
        assert 0.7 < half.sum() / (lb.sum() / 4) < 1.3
        fit = {(dy, dx): np.corrcoef(np.roll(down, (dy, dx), (0, 1)).ravel(), half.ravel())[0, 1]
               for dy in (-1, 0, 1) for dx in (-1, 0, 1)}
        assert max(fit, key=fit.get) == (0, 0) and fit[(0, 0)] > 0.8  # aligned to the pixel, not shifted


@pytest.mark.parametrize("loss", train.LOSSES)
def test_loss_falls_on_a_fixed_batch(data: Path, loss: str) -> None:
    torch.manual_seed(0)
    imgs, labs = load_split(data / "train", limit=4, size=64)
    x = torch.from_numpy(train.preprocess(list(imgs), 64))
    y = torch.from_numpy(labs[:, None].astype(np.float32))
    net = UNet(SPECS["tiny"])
    opt = torch.optim.Adam(net.parameters(), lr=5e-3)
    first = float(train.loss_fn(net(x), y, loss, 3.0).detach())
    for _ in range(25):
        lo = train.loss_fn(net(x), y, loss, 3.0)
        opt.zero_grad()
        lo.backward()
        opt.step()
    assert float(train.loss_fn(net(x), y, loss, 3.0).detach()) < 0.8 * first


def test_train_resume_export_and_quantise(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    common = ["--data", str(data), "--out", str(out), "--spec", "tiny", "--batch", "4", "--no-progress", "--seed", "3"]
    assert train.main([*common, "--epochs", "2"]) == 0
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2]
    assert (out / "last.pt").is_file() and (out / "best.pt").is_file()
    # resume: the same command with more epochs continues at epoch 3 instead of starting over
    assert train.main([*common, "--epochs", "3"]) == 0
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2, 3]
    assert all(np.isfinite(r["val_loss"]) for r in log)

    models = tmp_path / "models"
    rc = onnx_export.main([str(out / "best.pt"), "--out", str(models), "--calib", str(data / "train" / "image"),
                           "--calib-n", "6", "--val", str(data / "val")])
    assert rc == 0
    from edge.inference import RowModel

    card = json.loads((models / "model_card.json").read_text())
    assert card["torch_onnx_max_abs_diff"] < 1e-3
    assert 0.0 <= card["parity"]["mask_iou_pooled"] <= 1.0
    for name in (onnx_export.FP32_NAME, onnx_export.INT8_NAME):
        m = RowModel(models / name)
        assert m.input_size == 64
        p = m.predict(np.zeros((3, 100, 100, 3), np.uint8))  # dynamic batch, any tile size
        assert p.shape == (3, 64, 64) and float(p.min()) >= 0.0 and float(p.max()) <= 1.0
    # the INT8 graph really is quantised
    import onnx

    ops = {n.op_type for n in onnx.load(str(models / onnx_export.INT8_NAME)).graph.node}
    assert {"QuantizeLinear", "DequantizeLinear"} <= ops


def test_fine_tune_from_init_and_card_names_both_runs(data: Path, tmp_path: Path, capsys) -> None:
    """--init starts from a checkpoint's weights (fresh optimiser); the model card describes both runs."""
    base = ["--data", str(data), "--spec", "tiny", "--batch", "4", "--no-progress", "--seed", "3"]
    first, second = tmp_path / "first", tmp_path / "second"
    assert train.main([*base, "--out", str(first), "--epochs", "1"]) == 0
    ck = torch.load(first / "best.pt", map_location="cpu", weights_only=False)
    assert train.main([*base, "--out", str(second), "--epochs", "1", "--init", str(first / "best.pt"),
                       "--grey", "0.5", "--steps-per-epoch", "1", "--lr", "1e-9"]) == 0
    ck2 = torch.load(second / "best.pt", map_location="cpu", weights_only=False)
    # one step at lr 1e-9: the weights are the first run's, not a fresh initialisation
    key = next(k for k, v in ck["model"].items() if v.dtype.is_floating_point and v.ndim == 4)
    w1, w2 = ck["model"][key], ck2["model"][key]
    assert torch.allclose(w1, w2, atol=1e-5)
    args = json.loads((second / "args.json").read_text())
    assert args["init"] == str(first / "best.pt") and args["grey"] == 0.5
    assert train.main([*base, "--out", str(tmp_path / "bad"), "--init", str(tmp_path / "missing.pt")]) == 2

    models = tmp_path / "models"
    assert onnx_export.main([str(second / "best.pt"), "--out", str(models), "--calib", str(data / "train" / "image"),
                             "--calib-n", "4", "--val", str(data / "val")]) == 0
    ev = {"data": "val", "size": 512, "notes": "", "model": {"path": "m.onnx", "sha256": "x"},
          "tables": {"all": {"unet-tiles": {"crda": 0.5, "n_images": 4}}}}
    (tmp_path / "ev.json").write_text(json.dumps(ev))
    from export import model_card

    assert model_card.main(["--models", str(models), "--run", str(second), "--eval", str(tmp_path / "ev.json")]) == 0
    md = (models / "MODEL_CARD.md").read_text()
    assert f"Initialised from `{first / 'best.pt'}`" in md and f"### Initialisation: `{first}`" in md
    assert "greyscale (50 % of views)" in md

    # bad inputs: one line naming the file, exit 2, and neither card file touched
    before = {f: (models / f).read_bytes() for f in ("MODEL_CARD.md", "model_card.json")}
    capsys.readouterr()
    (tmp_path / "cut.json").write_text(json.dumps(ev)[:40])
    (tmp_path / "other.json").write_text(json.dumps({"data": "val"}))
    for extra, named in ((["--eval", str(tmp_path / "cut.json")], "cut.json"),
                         (["--eval", str(tmp_path / "other.json")], "other.json"),
                         (["--eval", str(tmp_path / "ev.json"), "--run", str(tmp_path / "no-run")], "no-run"),
                         (["--eval", str(tmp_path / "ev.json"), "--eval-extra", "grey"], "--eval-extra"),
                         (["--eval", str(tmp_path / "ev.json"), "--commands", str(tmp_path / "none.sh")], "none.sh")):
        argv = ["--models", str(models), "--run", str(second), *extra]
        assert model_card.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and named in err and "Traceback" not in err, err
    assert before == {f: (models / f).read_bytes() for f in before}


def test_export_names_a_missing_checkpoint(tmp_path: Path, capsys) -> None:
    assert onnx_export.main([str(tmp_path / "nope.pt"), "--out", str(tmp_path)]) == 2
    assert "nope.pt" in capsys.readouterr().err


def test_probability_head_is_bounded() -> None:
    net = ProbabilityHead(UNet(SPECS["tiny"])).eval()
    with torch.no_grad():
        y = net(torch.randn(2, 3, 64, 64) * 5)
    assert y.shape == (2, 1, 64, 64) and float(y.min()) >= 0 and float(y.max()) <= 1


def _random_net(spec) -> UNet:
    """A net with random weights and batch-norm statistics, in eval mode (not an all-zeros start)."""
    torch.manual_seed(0)
    net = UNet(spec)
    for p in net.parameters():
        torch.nn.init.normal_(p, std=0.3)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.normal_()
            m.running_var.uniform_(0.5, 2.0)
    return net.eval()


def _same_function(a: UNet, spec, state: dict) -> tuple[UNet, torch.Tensor]:
    """The net of ``spec`` loaded with ``state`` (eval mode), checked to compute what ``a`` computes on
    a random batch; returns it and that batch."""
    b = UNet(spec)
    b.load_state_dict(state)
    b.eval()
    x = torch.randn(2, 3, 64, 64)
    with torch.no_grad():
        assert torch.allclose(a(x), b(x), atol=1e-5)
    return b, x


def test_widened_net_computes_the_same_function() -> None:
    """widen_state: a wider net (same depth) starts as the narrow one, then its new channels can train."""
    from export.model import UNetSpec, widen_state

    narrow, wide = UNetSpec(base=8, levels=3, input_size=64), UNetSpec(base=12, levels=3, input_size=64)
    a = _random_net(narrow)
    b, x = _same_function(a, wide, widen_state(a.state_dict(), narrow, wide))
    assert sum(p.numel() for p in b.parameters()) > 2 * sum(p.numel() for p in a.parameters())
    # the new channels are live: a gradient step changes the output
    b.train()
    loss = b(x).square().mean()
    loss.backward()
    assert b.head.weight.grad[0, 8:].abs().sum() > 0
    with pytest.raises(ValueError, match="cannot widen"):
        widen_state(a.state_dict(), narrow, UNetSpec(base=12, levels=4, input_size=64))


def test_init_from_a_net_of_another_depth_is_refused(data: Path, tmp_path: Path, capsys) -> None:
    base = ["--data", str(data), "--batch", "4", "--no-progress", "--epochs", "1", "--steps-per-epoch", "1"]
    assert train.main([*base, "--spec", "tiny", "--out", str(tmp_path / "a")]) == 0
    assert train.main([*base, "--spec", "edge", "--out", str(tmp_path / "b"), "--init", str(tmp_path / "a" / "best.pt")]) == 2
    assert "cannot initialise" in capsys.readouterr().err


def test_context_layers_start_as_the_identity_then_train() -> None:
    """init_state: a net gaining bottleneck context layers (and a wider base), or one more context layer
    (as the shipped edge-ctx4 did from edge-ctx), computes what the old one computed, without touching
    torch's global RNG; a gradient step then reaches the new layers, and they widen the receptive field."""
    from export.model import UNetSpec, init_state

    old, new = UNetSpec(base=8, levels=3, input_size=64), UNetSpec(base=12, levels=3, input_size=64, context=2)
    a = _random_net(old)
    rng = torch.get_rng_state()
    state = init_state(a.state_dict(), old, new)
    assert torch.equal(torch.get_rng_state(), rng)
    b, x = _same_function(a, new, state)
    more = UNetSpec(base=12, levels=3, input_size=64, context=3)
    _same_function(_random_net(new), more, init_state(_random_net(new).state_dict(), new, more))
    b.train()
    b(x).square().mean().backward()
    assert b.context[0].body[3].weight.grad.abs().sum() > 0  # the zero conv gets a gradient
    with pytest.raises(ValueError, match="fewer context"):
        init_state(b.state_dict(), new, old)
    # a net with context layers widens too (a wider teacher grown from the shipped edge-ctx4), the context
    # layers' new channels starting as the identity; strip layers refuse to be widened
    wider = UNetSpec(base=16, levels=3, input_size=64, context=3)
    trained = _random_net(new)  # every context weight non-zero
    c, _ = _same_function(trained, wider, init_state(trained.state_dict(), new, wider))
    assert c.context[0].body[0].weight.shape[:2] == (32, 64)
    with pytest.raises(ValueError, match="cannot widen"):
        init_state(_random_net(UNetSpec(base=8, levels=3, input_size=64, context=1, strips=1)).state_dict(),
                   UNetSpec(base=8, levels=3, input_size=64, context=1, strips=1),
                   UNetSpec(base=12, levels=3, input_size=64, context=1, strips=1))

    # receptive field: a pixel change 28 px away from the centre reaches the centre output only with context
    def reach(net: UNet) -> float:
        z = torch.zeros(1, 3, 64, 64)
        z2 = z.clone()
        z2[0, :, 32, 60] = 10.0
        with torch.no_grad():
            return float((net(z2) - net(z))[0, 0, 32, 32].abs())

    c = _random_net(UNetSpec(base=8, levels=3, input_size=64, context=2))
    assert reach(_random_net(old)) == 0.0 and reach(c) > 0.0


def test_strip_pooling_starts_as_the_identity_sees_whole_columns_and_exports(tmp_path: Path) -> None:
    """A strip-pooling layer (edge-ctx4s) added to a trained net computes what the net computed; a gradient
    step reaches it; once trained it carries a change at the top of a column to the bottom of that column
    (a distance the net alone does not reach); and the exported ONNX graph runs in onnxruntime as in torch."""
    import onnxruntime as ort

    from export.model import UNetSpec, init_state

    old, new = UNetSpec(base=8, levels=3, input_size=64), UNetSpec(base=8, levels=3, input_size=64, strips=1)
    a = _random_net(old)
    b, x = _same_function(a, new, init_state(a.state_dict(), old, new))
    b.train()
    b(x).square().mean().backward()
    assert b.strips[0].mix[2].weight.grad.abs().sum() > 0  # the zero conv gets a gradient
    with pytest.raises(ValueError, match="fewer context or strip"):
        init_state(b.state_dict(), new, old)

    def reach(net: UNet) -> float:  # a change at (row 2, col 32) seen in rows 48-63: 46 px down and more
        z = torch.zeros(1, 3, 64, 64)
        z2 = z.clone()
        z2[0, :, 2, 32] = 10.0
        with torch.no_grad():  # the band, not one pixel: a ReLU of the random net may zero any single one
            return float((net(z2) - net(z))[0, 0, 48:, :].abs().max())

    c = _random_net(new)
    assert reach(_random_net(old)) == 0.0 and reach(c) > 0.0

    ck = tmp_path / "strips.pt"
    torch.save({"model": c.state_dict(), "spec": new.to_dict(), "epoch": 0}, ck)
    path = tmp_path / "strips.onnx"
    onnx_export.export_fp32(ck, path)  # the project's exporter (dynamic batch)
    xs = torch.rand(3, 3, 64, 64)
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    with torch.no_grad():
        want = ProbabilityHead(c).eval()(xs).numpy()
    assert np.abs(sess.run(None, {"image": xs.numpy()})[0] - want).max() < 1e-4


def test_fold_stem_starts_as_the_net_on_block_means_then_trains_and_runs(data: Path, tmp_path: Path) -> None:
    """A fold stem (edge-ctx4f: a learned 2 x 2 stride-2 conv in front) added to a trained net computes, on an
    image of twice the side, exactly what the net computes on its 2 x 2 block means (the runtime's area
    resize); its extra planes get a gradient; edge-train fine-tunes it from a plain checkpoint with labels at
    the half-size output (and a plain teacher at its own input size); the export runs in the runtime, which
    reads the tile at the model's input size and returns masks at the output's."""
    import torch.nn.functional as F

    from edge.inference import RowModel
    from export.model import UNetSpec, fold_state, init_state

    old, new = UNetSpec(base=8, levels=3, input_size=64), UNetSpec(base=8, levels=3, input_size=128, fold=4)
    a = _random_net(old)
    b = UNet(new)
    b.load_state_dict(init_state(a.state_dict(), old, new, seed=5))
    b.eval()
    x = torch.rand(2, 3, 128, 128)
    with torch.no_grad():
        assert torch.allclose(b(x), a(F.avg_pool2d(x, 2)), atol=1e-5)
    assert new.output_size == 64 and old.output_size == 64
    assert torch.equal(fold_state(a.state_dict(), 4, 5)["fold.weight"], fold_state(a.state_dict(), 4, 5)["fold.weight"])
    b.train()
    b(x).square().mean().backward()
    assert b.down[0][0].weight.grad[:, 3:].abs().sum() > 0  # the zero weights from the extra planes train
    for bad in (UNetSpec(base=8, levels=3, input_size=128, fold=2), UNetSpec(base=12, levels=3, input_size=128, fold=4)):
        with pytest.raises(ValueError, match="fold stem"):
            init_state(a.state_dict(), old, bad)
    with pytest.raises(ValueError, match="fold stem"):
        init_state(b.state_dict(), new, old)  # a stem is never taken away

    base = ["--data", str(data), "--batch", "4", "--no-progress", "--epochs", "1", "--steps-per-epoch", "2"]
    assert train.main([*base, "--spec", "tiny", "--out", str(tmp_path / "plain")]) == 0
    plain = tmp_path / "plain" / "best.pt"
    assert train.main([*base, "--spec", "tiny-fold", "--out", str(tmp_path / "fold"), "--init", str(plain),
                       "--teacher", str(plain), "--distill", "0.5"]) == 0
    log = json.loads((tmp_path / "fold" / "log.jsonl").read_text().splitlines()[0])
    assert np.isfinite(log["val_loss"]) and 0.0 <= log["val_iou"] <= 1.0
    models = tmp_path / "models"
    assert onnx_export.main([str(tmp_path / "fold" / "best.pt"), "--out", str(models), "--calib",
                             str(data / "train" / "image"), "--calib-n", "4", "--val", str(data / "val")]) == 0
    m = RowModel(models / onnx_export.INT8_NAME)
    assert m.input_size == 128
    p = m.predict(np.zeros((2, 200, 200, 3), np.uint8))
    assert p.shape == (2, 64, 64) and float(p.min()) >= 0.0 and float(p.max()) <= 1.0


def test_centre_target_peaks_on_the_label_centre_line() -> None:
    y = np.zeros((2, 1, 64, 64), np.float32)
    y[0, 0, :, 30:35] = 1.0                                  # a 5 px band, centre column 32; label 1 is empty
    t = train.centre_target(torch.from_numpy(y), sigma=1.5).numpy()
    assert t.shape == y.shape and float(t[1].max()) == 0.0
    row = t[0, 0, 32]
    assert int(np.argmax(row)) == 32 and row[32] == pytest.approx(1.0)
    assert row[30] == pytest.approx(np.exp(-4 / 4.5), abs=1e-3) and row[20] < 1e-6


# real processes / closed-loop drives / training: seconds to minutes each (deselect with -m "not slow")
pytestmark = pytest.mark.slow


def test_a_bad_checkpoint_is_one_line_naming_it_in_every_tool(data: Path, tmp_path: Path, capsys) -> None:
    """A truncated file, a torch file that is not a checkpoint, or weights that do not fit their spec: each tool
    that reads checkpoints (edge-export, edge-soup, edge-train's resume, --init and --teacher) exits 2 with one
    line on stderr that names the file, never a traceback."""
    from export import soup

    good = tmp_path / "good"
    base = ["--data", str(data), "--spec", "tiny", "--batch", "4", "--no-progress", "--epochs", "1",
            "--steps-per-epoch", "1"]
    assert train.main([*base, "--out", str(good)]) == 0
    ck = torch.load(good / "last.pt", map_location="cpu", weights_only=False)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes((good / "last.pt").read_bytes()[:2000])
    not_ck = tmp_path / "not_checkpoint.pt"
    torch.save({"weights": [1, 2, 3]}, not_ck)
    misfit = tmp_path / "misfit.pt"  # the tiny net's weights under the edge spec's name
    torch.save({**ck, "spec": SPECS["edge"].to_dict()}, misfit)
    capsys.readouterr()

    def one_line(rc: int, path: Path) -> str:
        err = capsys.readouterr().err.strip()
        assert rc == 2, err
        assert "Traceback" not in err and len(err.splitlines()) == 1 and str(path) in err, err
        return err

    for bad in (truncated, not_ck, misfit):
        one_line(onnx_export.main([str(bad), "--out", str(tmp_path / "m"), "--calib", str(data / "train" / "image")]),
                 bad)
        one_line(soup.main([str(good / "last.pt"), str(bad), "--out", str(tmp_path / "s"), "--data", str(data)]), bad)
        one_line(train.main([*base, "--out", str(tmp_path / f"init-{bad.stem}"), "--init", str(bad)]), bad)
        one_line(train.main([*base, "--out", str(tmp_path / f"t-{bad.stem}"), "--teacher", str(bad)]), bad)
        run = tmp_path / f"resume-{bad.stem}"
        run.mkdir()
        (run / "last.pt").write_bytes(bad.read_bytes())
        assert "move it away" in one_line(train.main([*base, "--out", str(run)]), run / "last.pt")
    # a run resumed under another --spec than it was started with is refused, not silently continued
    assert "this run asks for" in one_line(train.main([*base, "--spec", "tiny-fold", "--out", str(good)]), good / "last.pt")
    assert not (tmp_path / "m").exists() or not any((tmp_path / "m").glob("*int8*"))
