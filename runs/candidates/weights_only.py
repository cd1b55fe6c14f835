"""A training checkpoint's weights without its optimiser state (as the lineage's ``final.pt`` files are kept):

    python runs/candidates/weights_only.py runs/RUN/last.pt OUT.pt   (venv active)
"""
from __future__ import annotations

import sys

import torch

if __name__ == "__main__":
    src, dst = sys.argv[1:3]
    c = torch.load(src, map_location="cpu", weights_only=False)
    torch.save({k: v for k, v in c.items() if k != "optim"}, dst)
    print(f"weights_only: {dst}: epoch {c['epoch'] + 1} of {src}, without the optimiser")
