"""The row-mask U-Net (Ronneberger et al. 2015, as used by de Silva et al. 2022).

Input (N, 3, S, S) float32 from ``edge.inference.preprocess``; output (N, 1, S, S) logits
(``UNet.forward``) or probabilities (``ProbabilityHead``, what is exported to ONNX), (N, 1, S/2, S/2)
behind a fold stem (``UNetSpec.fold``).
"""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import asdict, dataclass
from pathlib import Path

import torch
from torch import nn


@dataclass(frozen=True)
class UNetSpec:
    """Width and depth of the U-Net. ``levels`` counts encoder resolutions (incl. the bottleneck)."""

    base: int = 16
    levels: int = 4
    input_size: int = 256
    context: int = 0  # dilated residual layers after the bottleneck (dilations 2, 4, 8, ...): wider receptive field
    strips: int = 0  # strip-pooling residual layers after those (whole-column and whole-row context)
    fold: int = 0  # > 0: a learned 2 x 2 stride-2 stem with this many output planes reads the input_size px
    #               image at full resolution; the U-Net behind it (and its output) is at input_size / 2

    @property
    def output_size(self) -> int:
        """Side of the output mask, px: ``input_size``, or half of it behind a fold stem."""
        return self.input_size // 2 if self.fold else self.input_size

    def to_dict(self) -> dict:
        return asdict(self)


#: Named configurations. ``edge`` is the shipped default; ``paper`` is the ICRA 2022 network.
SPECS: dict[str, UNetSpec] = {
    "edge": UNetSpec(base=16, levels=4, input_size=256),
    "edge-wide": UNetSpec(base=24, levels=4, input_size=256),
    "edge-ctx": UNetSpec(base=16, levels=4, input_size=256, context=3),
    "edge-ctx4": UNetSpec(base=16, levels=4, input_size=256, context=4),  # + dilation 16: the whole tile
    "edge-ctx4s": UNetSpec(base=16, levels=4, input_size=256, context=4, strips=1),  # + strip pooling
    "wide-ctx4": UNetSpec(base=24, levels=4, input_size=256, context=4),  # a teacher: edge-ctx4 at 1.5x width
    # edge-ctx4 behind a fold stem of 4 planes (the colour block means + 1 learned): it reads full-size 512 px
    # tiles at the 256 px net's INT8 session cost (measured 1.00x; 6 planes: 1.07-1.10x; issue 15 item 4)
    "edge-ctx4f": UNetSpec(base=16, levels=4, input_size=512, context=4, fold=4),
    "paper": UNetSpec(base=64, levels=5, input_size=512),
    "tiny": UNetSpec(base=8, levels=3, input_size=64),  # smoke tests only
    "tiny-fold": UNetSpec(base=8, levels=3, input_size=128, fold=4),  # smoke tests only
}


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
    )


def _zero_conv(cin: int, cout: int) -> nn.Conv2d:
    """A 1x1 conv whose weights and bias start at zero: the last layer of a residual branch that a
    trained net gains as the identity."""
    conv = nn.Conv2d(cin, cout, 1)
    nn.init.zeros_(conv.weight)
    nn.init.zeros_(conv.bias)
    return conv


class _Context(nn.Module):
    """x + 1x1(ReLU(BN(dilated 3x3(x)))): one residual layer of bottleneck context. The 1x1 conv starts
    at zero, so a net that gains these layers computes what it computed without them."""

    def __init__(self, ch: int, dilation: int) -> None:
        super().__init__()
        mid = max(ch // 2, 1)
        self.body = nn.Sequential(nn.Conv2d(ch, mid, 3, padding=dilation, dilation=dilation, bias=False),
                                  nn.BatchNorm2d(mid), nn.ReLU(inplace=True), _zero_conv(mid, ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class _Strips(nn.Module):
    """Strip pooling (Hou et al., CVPR 2020) as a residual layer: x + 1x1(ReLU(BN(conv along x of the
    column means + conv along y of the row means))), the two means broadcast back over the map.

    Every bottleneck cell sees its whole column (a crop row runs down the image: is this column a row
    from the near border to the far one?) and its whole image row (the row spacing at that distance)
    at the cost of two means and two 1-D convolutions. The last 1x1 conv starts at zero: a net that
    gains this layer computes what it computed without it."""

    def __init__(self, ch: int) -> None:
        super().__init__()
        mid = max(ch // 2, 1)
        self.reduce = nn.Sequential(nn.Conv2d(ch, mid, 1, bias=False), nn.BatchNorm2d(mid), nn.ReLU(inplace=True))
        self.along_x = nn.Conv2d(mid, mid, (1, 3), padding=(0, 1), bias=False)  # on the (N, mid, 1, W) column means
        self.along_y = nn.Conv2d(mid, mid, (3, 1), padding=(1, 0), bias=False)  # on the (N, mid, H, 1) row means
        self.mix = nn.Sequential(nn.BatchNorm2d(mid), nn.ReLU(inplace=True), _zero_conv(mid, ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        r = self.reduce(x)
        strips = self.along_x(r.mean(dim=2, keepdim=True)) + self.along_y(r.mean(dim=3, keepdim=True))
        return x + self.mix(strips)


class UNet(nn.Module):
    """Encoder of ``levels`` double-conv blocks (channels base * 2**i), max-pool down, ``context``
    dilated residual layers and ``strips`` strip-pooling layers at the bottleneck, bilinear up + concat
    skip + double-conv, 1x1 conv to one logit channel; with ``fold``, a 2 x 2 stride-2 convolution to
    ``fold`` planes in front (every input pixel is read; the net runs at half the input side)."""

    def __init__(self, spec: UNetSpec = SPECS["edge"]) -> None:
        super().__init__()
        self.spec = spec
        ch = [spec.base * 2**i for i in range(spec.levels)]
        self.fold = nn.Conv2d(3, spec.fold, 2, stride=2, bias=False) if spec.fold else None
        self.down = nn.ModuleList([_block(spec.fold or 3, ch[0])] + [_block(ch[i - 1], ch[i]) for i in range(1, len(ch))])
        self.pool = nn.MaxPool2d(2)
        self.context = nn.Sequential(*[_Context(ch[-1], 2 ** (i + 1)) for i in range(spec.context)])
        self.strips = nn.Sequential(*[_Strips(ch[-1]) for _ in range(spec.strips)])
        self.up = nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False)
        self.dec = nn.ModuleList([_block(ch[i + 1] + ch[i], ch[i]) for i in reversed(range(len(ch) - 1))])
        self.head = nn.Conv2d(ch[0], 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.fold is not None:
            x = self.fold(x)
        skips = []
        for i, blk in enumerate(self.down):
            x = blk(x if i == 0 else self.pool(x))
            skips.append(x)
        skips.pop()
        x = self.strips(self.context(x))
        for blk in self.dec:
            x = blk(torch.cat([self.up(x), skips.pop()], dim=1))
        return self.head(x)


class ProbabilityHead(nn.Module):
    """Wraps a UNet so the exported graph outputs probabilities in [0, 1]."""

    def __init__(self, net: UNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(x))


#: what ``torch.load``, ``UNetSpec(**spec)`` and ``load_state_dict`` raise on a file that is missing, truncated
#: or not an edge-train checkpoint
CHECKPOINT_ERRORS = (OSError, EOFError, KeyError, RuntimeError, TypeError, ValueError, pickle.UnpicklingError)


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message starts with the file's path, for one line on stderr."""


def read_checkpoint(path: Path) -> dict:
    """The dict of an edge-train / edge-soup checkpoint (``spec``, ``model`` and, from edge-train, ``optim``,
    ``epoch``, ...) on the CPU. Raises CheckpointError naming ``path`` when the file is missing, truncated, not
    a torch file or not a checkpoint of these tools."""
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: checkpoint not found") from None
    except IsADirectoryError:
        raise CheckpointError(f"{path}: a folder, not a checkpoint file") from None
    except CHECKPOINT_ERRORS as e:
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(ck, dict) or not isinstance(ck.get("model"), dict) or not isinstance(ck.get("spec"), dict):
        raise CheckpointError(f"{path}: not an edge-train checkpoint (no model weights and spec)")
    return ck


def load_net(path: Path) -> tuple[UNet, dict]:
    """The U-Net of an edge-train / edge-soup checkpoint (its ``spec`` and ``model`` weights) in eval mode,
    and the checkpoint dict. Raises CheckpointError naming ``path``."""
    ck = read_checkpoint(path)
    try:
        net = UNet(UNetSpec(**ck["spec"]))
        net.load_state_dict(ck["model"])
    except CHECKPOINT_ERRORS as e:
        raise CheckpointError(f"{path}: its weights do not fit its spec {ck['spec']} ({load_reason(e)})") from None
    return net.eval(), ck


def load_reason(e: BaseException) -> str:
    """One line for why a checkpoint did not load: torch's ``load_state_dict`` puts its reasons (missing keys,
    a shape mismatch) on the lines after a header, cut here to the first of them."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    why = lines[1] if len(lines) > 1 and lines[0].startswith("Error(s) in loading") else (lines[0] if lines else "")
    return f"{type(e).__name__}: {why[:160]}{'...' if len(why) > 160 else ''}"


def count_parameters(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


def _fresh_state(spec: UNetSpec, seed: int) -> dict[str, torch.Tensor]:
    """A new net's initial weights drawn from ``seed``, leaving torch's global RNG as it was."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return {k: v.clone() for k, v in UNet(spec).state_dict().items()}


def widen_state(old_state: dict[str, torch.Tensor], old: UNetSpec, new: UNetSpec, seed: int = 0) -> dict[str, torch.Tensor]:
    """Weights of a wider U-Net (``new.base >= old.base``, same levels and context layers) that computes
    exactly what the old one computes: old channels keep their weights, new channels start random with
    zero weights into every old channel (and into the head), so training grows them from a working net.
    A context layer's new residual channels start as the identity (its last conv is zero there).
    """
    if (new.levels != old.levels or new.base < old.base or new.context != old.context or old.strips or new.strips
            or old.fold or new.fold):
        raise ValueError(f"cannot widen {old} to {new}: same levels and context layers, no strip layers or fold "
                         "stem and a base at least as wide are needed")
    oc = [old.base * 2**i for i in range(old.levels)]
    nc = [new.base * 2**i for i in range(new.levels)]
    state = _fresh_state(new, seed)

    def put(prefix: str, in_idx: list[int], n_out: int) -> None:
        w_old = old_state[f"{prefix}.weight"]
        w = state[f"{prefix}.weight"]
        w[:n_out] = 0.0
        w[:n_out, in_idx] = w_old
        if f"{prefix}.bias" in old_state:
            state[f"{prefix}.bias"][:n_out] = old_state[f"{prefix}.bias"]

    def put_bn(prefix: str, n_out: int) -> None:
        for name in ("weight", "bias", "running_mean", "running_var"):
            state[f"{prefix}.{name}"][:n_out] = old_state[f"{prefix}.{name}"]

    def block(prefix: str, in_idx: list[int], o: int) -> None:
        put(f"{prefix}.0", in_idx, o)
        put_bn(f"{prefix}.1", o)
        put(f"{prefix}.3", list(range(o)), o)
        put_bn(f"{prefix}.4", o)

    for i in range(old.levels):
        block(f"down.{i}", list(range(3 if i == 0 else oc[i - 1])), oc[i])
    omid = max(oc[-1] // 2, 1)
    for i in range(old.context):  # x + 1x1(ReLU(BN(dilated 3x3(x)))) at the bottleneck
        put(f"context.{i}.body.0", list(range(oc[-1])), omid)
        put_bn(f"context.{i}.body.1", omid)
        put(f"context.{i}.body.3", list(range(omid)), oc[-1])
    for j, i in enumerate(reversed(range(old.levels - 1))):  # decoder input: cat(up(level i+1), skip i)
        block(f"dec.{j}", list(range(oc[i + 1])) + [nc[i + 1] + c for c in range(oc[i])], oc[i])
    put("head", list(range(oc[0])), 1)
    return state


def fold_state(old_state: dict[str, torch.Tensor], planes: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """Weights for the same net behind a fold stem of ``planes`` (>= 3) planes that compute, on an image of
    twice the side, exactly what the old net computes on its 2 x 2 block means (the runtime's area resize):
    the stem's first 3 planes are the colour block means; the others start small and random, with zero
    weight into the first convolution, so training can grow them into what the block means lose."""
    state = {k: v.clone() for k, v in old_state.items()}
    g = torch.Generator().manual_seed(seed)
    fold = torch.randn(planes, 3, 2, 2, generator=g) * 0.1
    fold[:3] = 0.0
    for c in range(3):
        fold[c, c] = 0.25
    state["fold.weight"] = fold
    w = old_state["down.0.0.weight"]
    first = torch.zeros(w.shape[0], planes, *w.shape[2:], dtype=w.dtype)
    first[:, :3] = w
    state["down.0.0.weight"] = first
    return state


def init_state(old_state: dict[str, torch.Tensor], old: UNetSpec, new: UNetSpec, seed: int = 0) -> dict[str, torch.Tensor]:
    """Weights for ``new`` from a trained ``old`` net that compute exactly what the old one computes:
    as is for the same spec; widened (``widen_state``) for a wider base; behind a fold stem (``fold_state``:
    on twice the input side, the same function of the block means) when ``new`` adds one; context layers that ``new``
    adds (``new.context > old.context``) and strip-pooling layers (``new.strips > old.strips``) start as
    the identity (their last conv is zero).  Depth must match (the input size may differ: the net is
    fully convolutional); a net with strip layers cannot be widened."""
    if new.levels != old.levels or new.context < old.context or new.strips < old.strips:
        raise ValueError(f"cannot initialise {new} from {old}: the same levels and no fewer context or strip "
                         "layers are needed")
    if old.fold != new.fold and (old.fold or new.fold < 3 or new.base != old.base):
        raise ValueError(f"cannot initialise {new} from {old}: a fold stem is added (at least 3 planes, the same "
                         "base) to a net without one, or kept as it is")
    if new.fold and not old.fold:
        old_state = fold_state(old_state, new.fold, seed)
        old = dataclasses.replace(old, input_size=2 * old.input_size, fold=new.fold)
    if new.base != old.base and old.strips:
        raise ValueError(f"cannot widen {old}: its strip layers would need widening too")
    if new.base == old.base:
        body = dict(old_state)
    else:
        body = widen_state(old_state, old, UNetSpec(new.base, new.levels, old.input_size, context=old.context), seed)
    state = _fresh_state(new, seed)
    for k, v in body.items():
        if k not in state or state[k].shape != v.shape:
            raise ValueError(f"cannot initialise {new} from {old}: weight {k} does not fit")
        state[k] = v.clone()
    return state
