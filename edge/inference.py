"""The onnxruntime session and the one preprocessing function shared with training.

Tensors: NCHW float32, RGB order, ``(x / 255 - MEAN) / STD``. Model output: NCHW (N, 1, h, w)
float32 row probabilities in [0, 1] (the sigmoid is inside the exported graph).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:
    from edge.config import ModelConfig

MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
DEFAULT_THRESHOLD = 0.5

log = logging.getLogger(__name__)


class ModelError(Exception):
    """The model file is missing, unreadable or of the wrong shape (message names the file)."""


def preprocess(tiles_bgr: np.ndarray | list[np.ndarray], size: int) -> np.ndarray:
    """BGR uint8 tiles -> the model's input tensor.

    Parameters
    ----------
    tiles_bgr : (N, H, W, 3) uint8 array or list of (H, W, 3) uint8 arrays, BGR (OpenCV order).
    size : model input side, px; tiles of another size are resized with INTER_AREA.

    Returns
    -------
    (N, 3, size, size) float32, RGB, normalised by MEAN/STD.
    """
    return preprocess_into(tiles_bgr, size, None)


def _norm_lut() -> np.ndarray:
    """(1, 256, 3) float32 table: BGR byte value -> the normalised value of its channel, the same
    float32 arithmetic as ``(v * (1 / 255) - MEAN) / STD`` (so the table is exact, not approximate)."""
    v = np.arange(256, dtype=np.float32)[:, None] * (1.0 / 255.0)
    rgb = (v - MEAN[None, :]) / STD[None, :]                # (256, 3) RGB order
    return np.ascontiguousarray(rgb[:, ::-1].reshape(1, 256, 3), dtype=np.float32)  # BGR order


_LUT = _norm_lut()


def preprocess_into(tiles_bgr: np.ndarray | list[np.ndarray], size: int, out: np.ndarray | None) -> np.ndarray:
    """``preprocess`` writing into ``out`` when it is a float32 (N, 3, size, size) array (a reused
    buffer: no allocation per frame), else into a new one.

    One table look-up per pixel (``cv2.LUT``: byte -> normalised float, per channel) and one strided
    copy to planar RGB, instead of four float passes; the values are bit-identical to the formula. The
    look-ups of all tiles share one scratch image: a new 0.8-3 MB result per tile cost more than the
    look-up itself (2 tiles of 512 px: 4.3 -> 1.7 ms; of 256 px: 1.5 -> 0.6 ms, on a 2-core EPYC)."""
    n = len(tiles_bgr)
    if out is None or out.shape != (n, 3, size, size) or out.dtype != np.float32:
        out = np.empty((n, 3, size, size), dtype=np.float32)
    norm = np.empty((size, size, 3), dtype=np.float32)      # BGR order, reused for every tile
    for i, t in enumerate(tiles_bgr):
        if t.shape[0] != size or t.shape[1] != size:
            t = cv2.resize(t, (size, size), interpolation=cv2.INTER_AREA)
        cv2.LUT(np.ascontiguousarray(t), _LUT, dst=norm)
        np.copyto(out[i], norm.transpose(2, 0, 1)[::-1])     # planar RGB
    return out


def file_sha256(path: Path, n: int = 12) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:n]


@dataclass
class ModelInfo:
    path: Path
    name: str
    sha256: str
    input_size: int
    threshold: float


class RowModel:
    """An onnxruntime session over a row-mask model with a square, fixed spatial input."""

    @classmethod
    def from_config(cls, m: ModelConfig, path: Path | str | None = None) -> RowModel:
        """The model the ``[model]`` config section names (``path`` overrides ``m.path``).

        The one place a runtime model is built from config (pipeline, daemon, evaluation, bench).
        """
        return cls(m.path if path is None else path, threads=m.threads, allow_spinning=m.allow_spinning,
                   graph_optimization=m.graph_optimization, threshold=m.threshold, providers=m.providers,
                   thread_affinity=m.thread_affinity, optimized_cache=m.optimized_cache)

    def __init__(self, path: Path | str, threads: int = 2, allow_spinning: bool = False,
                 graph_optimization: str = "all", threshold: float | None = None,
                 providers: list[str] | None = None, thread_affinity: str | None = None,
                 optimized_cache: Path | str | None = None) -> None:
        import onnxruntime as ort

        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: model file not found")
        providers = check_providers(providers or ["CPUExecutionProvider"])
        so = ort.SessionOptions()
        so.intra_op_num_threads = threads
        so.inter_op_num_threads = 1
        so.graph_optimization_level = _OPT_LEVELS[graph_optimization](ort)
        so.add_session_config_entry("session.intra_op.allow_spinning", "1" if allow_spinning else "0")
        if thread_affinity:
            if len(thread_affinity.split(";")) != threads - 1:
                raise ModelError(f"model.thread_affinity: {thread_affinity!r} needs one ';'-separated entry per "
                                 f"intra-op thread after the first (threads - 1 = {threads - 1})")
            so.add_session_config_entry("session.intra_op_thread_affinities", thread_affinity)
        so.log_severity_level = 3
        load, tmp = path, None
        self.optimized_path: Path | None = None  # the cached optimised model, when one is used or written
        if optimized_cache is not None and graph_optimization != "disable":
            cached = _cache_path(Path(optimized_cache), path, graph_optimization, providers, ort.__version__)
            if cached.is_file():
                load = cached  # already optimised: load it as it is
                so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
            else:
                try:
                    cached.parent.mkdir(parents=True, exist_ok=True)
                    tmp = cached.with_name(f".{cached.name}.{os.getpid()}.tmp")
                    so.optimized_model_filepath = str(tmp)
                except OSError as e:
                    log.warning("model.optimized_cache: %s: not writable (%s); optimising at every start",
                                cached.parent, e.strerror or e)
                    tmp = None
            self.optimized_path = cached
        try:
            self.session = ort.InferenceSession(str(load), so, providers=providers)
        except Exception as e:  # onnxruntime raises its own Fail/InvalidGraph/... types
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ModelError(f"{load}: cannot load ONNX model: {first}") from None
        if tmp is not None:
            try:  # written by onnxruntime during the session's creation; renamed so readers see it whole
                os.replace(tmp, self.optimized_path)
            except OSError as e:
                log.warning("model.optimized_cache: cannot store %s: %s", self.optimized_path, e.strerror or e)
        inputs = self.session.get_inputs()
        if len(inputs) != 1:
            raise ModelError(f"{path}: expected one input, found {len(inputs)}")
        shape = inputs[0].shape
        if len(shape) != 4 or shape[1] != 3 or not isinstance(shape[2], int) or shape[2] != shape[3]:
            raise ModelError(f"{path}: expected input (N, 3, S, S) with a fixed square S, found {shape}")
        if inputs[0].type != "tensor(float)":
            raise ModelError(f"{path}: expected a float32 input (normalised RGB), found {inputs[0].type}")
        self.input_name = inputs[0].name
        self.input_size = int(shape[2])
        self.batch_dynamic = not isinstance(shape[0], int)
        outputs = self.session.get_outputs()
        oshape = outputs[0].shape
        if len(oshape) != 4 or oshape[1] != 1:
            raise ModelError(f"{path}: expected output (N, 1, H, W), found {oshape}")
        if outputs[0].type != "tensor(float)":
            raise ModelError(f"{path}: expected a float32 output (row probabilities), found {outputs[0].type}")
        card = _read_card(path)
        self.info = ModelInfo(
            path=path,
            name=card.get("name", path.stem),
            sha256=file_sha256(path),
            input_size=self.input_size,
            threshold=float(threshold if threshold is not None else card.get("threshold", DEFAULT_THRESHOLD)),
        )

    def predict(self, tiles_bgr: np.ndarray | list[np.ndarray]) -> np.ndarray:
        """BGR uint8 tiles (any size) -> (N, S, S) float32 row probabilities at model resolution."""
        x = self._input = preprocess_into(tiles_bgr, self.input_size, getattr(self, "_input", None))
        if self.batch_dynamic or x.shape[0] == 1:
            y = self.session.run(None, {self.input_name: x})[0]
        else:
            y = np.concatenate([self.session.run(None, {self.input_name: x[i:i + 1]})[0] for i in range(len(x))])
        return y[:, 0]


def _OPT(name: str):
    return lambda ort: getattr(ort.GraphOptimizationLevel, name)


_OPT_LEVELS = {"disable": _OPT("ORT_DISABLE_ALL"), "basic": _OPT("ORT_ENABLE_BASIC"),
               "extended": _OPT("ORT_ENABLE_EXTENDED"), "all": _OPT("ORT_ENABLE_ALL")}


def check_providers(providers: list[str]) -> list[str]:
    """The configured execution providers, each checked against this onnxruntime build.

    Raises
    ------
    ModelError
        One line naming ``model.providers``, the missing provider and the ones this build has.
    """
    import onnxruntime as ort

    have = ort.get_available_providers()
    for p in providers:
        if p not in have:
            raise ModelError(f"model.providers: {p!r} is not in this onnxruntime build "
                             f"(onnxruntime {ort.__version__} has: {', '.join(have)})")
    return list(providers)


def _cache_path(folder: Path, model: Path, level: str, providers: list[str], ort_version: str) -> Path:
    """Where the optimised copy of ``model`` lives: keyed by the model's bytes, the optimisation
    level, the providers and the onnxruntime version (an optimised graph is specific to all four)."""
    key = hashlib.sha256(f"{file_sha256(model, 64)}|{level}|{','.join(providers)}|{ort_version}".encode()).hexdigest()[:16]
    return folder / f"{model.stem}.{level}.{key}.onnx"


def _read_card(model_path: Path) -> dict:
    """Model metadata beside the model: ``<stem>.json`` or ``model_card.json`` in its folder."""
    for p in (model_path.with_suffix(".json"), model_path.parent / "model_card.json"):
        if p.is_file():
            try:
                data = json.loads(p.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            models = data.get("models", {})
            entry = models.get(model_path.name, {}) if isinstance(models, dict) else {}
            return {**{k: v for k, v in data.items() if k != "models"}, **entry}
    return {}
