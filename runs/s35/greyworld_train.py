"""Round 35 probe: edge-train with the grey-world colour correction on every image the net sees.

    python runs/s35/greyworld_train.py EDGE_TRAIN_ARGS...      (repository root, venv active)

``export.train``'s model input (``_to_tensor``: training views, teacher scenes, the epoch's val scoring) is given
per-channel gains (clipped to 0.6-1.6) that make its three channel means equal, as ``runs/s35/greyworld_probe.py``
does before the model at evaluation; the rest is ``edge-train`` exactly. A probe, not a training option: a model so
trained needs the same correction in the runtime's input stage, which does not exist.
"""
import sys

import numpy as np

import export.train as T


def grey_world(bgr: np.ndarray) -> np.ndarray:
    m = bgr.reshape(-1, 3).astype(np.float32).mean(0) + 1e-3
    g = np.clip(m.mean() / m, 0.6, 1.6)
    return np.clip(bgr.astype(np.float32) * g, 0, 255).astype(np.uint8)


_orig = T._to_tensor
T._to_tensor = lambda imgs, size: _orig([grey_world(im) for im in imgs], size)
sys.exit(T.main(sys.argv[1:]))
