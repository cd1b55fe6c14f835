"""CRDLD val as a 4:3 camera would have seen it (docs/accuracy.md, "Images that are not square").

    python runs/make_val43.py ../shared/crdld/val /work/tmp/val43

Each squashed 512x512 image and its label are restored to the 16:9 frame (910x512) and the centre
683x512 (4:3) is kept; written as PNG (outside the repository: these are CRDLD's images).
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2


def main() -> None:
    src, dst = Path(sys.argv[1]), Path(sys.argv[2])
    for sub in ("image", "label"):
        (dst / sub).mkdir(parents=True, exist_ok=True)
    n = 0
    for ip in sorted((src / "image").iterdir()):
        labels = sorted((src / "label").glob(ip.stem + ".*"))
        im = cv2.imread(str(ip), cv2.IMREAD_COLOR)
        lb = cv2.imread(str(labels[0]), cv2.IMREAD_GRAYSCALE) if labels else None
        if im is None or lb is None:
            continue
        im = cv2.resize(im, (910, 512), interpolation=cv2.INTER_LINEAR)
        lb = cv2.resize(lb, (910, 512), interpolation=cv2.INTER_LINEAR)
        x0 = (910 - 683) // 2
        cv2.imwrite(str(dst / "image" / f"{ip.stem}.png"), im[:, x0:x0 + 683])
        cv2.imwrite(str(dst / "label" / f"{ip.stem}.png"), lb[:, x0:x0 + 683])
        n += 1
    print(f"wrote {n} images to {dst}")


if __name__ == "__main__":
    main()
