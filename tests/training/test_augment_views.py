"""Training views look like the frames the model gets at run time: shrunk views are area averaged
(not aliased), and the image and its label stay aligned."""

from __future__ import annotations

import cv2
import numpy as np

from export.data import AugmentSpec, _random_crop, _warp_shrunk


def test_a_view_shrunk_three_times_is_area_averaged_not_aliased():
    noise = np.random.default_rng(0).integers(0, 256, (768, 768, 3), dtype=np.uint8)
    third = np.array([[1 / 3, 0.0, 0.0], [0.0, 1 / 3, 0.0]])
    view = _warp_shrunk(noise, third, 256, 1 / 3, 1 / 3)
    aliased = cv2.warpAffine(noise, third, (256, 256), flags=cv2.INTER_AREA)  # what warpAffine alone gives
    area = cv2.resize(noise, (256, 256), interpolation=cv2.INTER_AREA)      # the runtime's scale_frame
    assert aliased.std() > 2.5 * area.std()  # warpAffine's INTER_AREA is bilinear: every third pixel
    assert view.std() <= 1.05 * area.std()
    assert abs(float(view.mean()) - float(noise.mean())) < 1.0
    whole = AugmentSpec(crop_area=(1.0, 1.0), crop_aspect=(1.0, 1.0), rotate_deg=0.0, area_views=True)
    crop, _ = _random_crop(noise, np.zeros((768, 768), np.uint8), whole, np.random.default_rng(0))
    assert crop.std() <= 1.05 * area.std()


def test_without_area_views_the_crop_is_the_lineage_bilinear_warp():
    """Off by default: the views the shipped models were trained on, bit for bit (reproducible lineage)."""
    img = np.random.default_rng(2).integers(0, 256, (512, 512, 3), dtype=np.uint8)
    lab = np.zeros((512, 512), np.uint8)
    spec = AugmentSpec()
    a, _ = _random_crop(img, lab, spec, np.random.default_rng(5))
    b, _ = _random_crop(img, lab, AugmentSpec(area_views=True), np.random.default_rng(5))
    assert not spec.area_views and a.shape == b.shape == (256, 256, 3)
    assert a.std() > b.std()  # the same view, aliased vs area averaged


def test_a_view_near_one_to_one_is_the_plain_warp():
    img = np.random.default_rng(1).integers(0, 256, (300, 300, 3), dtype=np.uint8)
    mm = np.array([[0.9, 0.0, 3.0], [0.0, 0.9, -2.0]])
    plain = cv2.warpAffine(img, mm, (256, 256), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    np.testing.assert_array_equal(_warp_shrunk(img, mm, 256, 0.9, 0.9), plain)


def test_shrunk_views_keep_the_image_on_its_label():
    img = np.zeros((720, 1280, 3), np.uint8)
    lab = np.zeros((720, 1280), np.uint8)
    cv2.circle(img, (640, 400), 20, (255, 255, 255), -1)
    cv2.circle(lab, (640, 400), 20, 1, -1)
    spec = AugmentSpec(crop_area=(0.8, 1.0), crop_aspect=(1.2, 1.8), rotate_deg=8.0, area_views=True)
    for seed in range(6):
        view, label = _random_crop(img, lab, spec, np.random.default_rng(seed))
        ys, xs = np.nonzero(view[:, :, 0] > 127)
        yl, xl = np.nonzero(label)
        assert xs.size and xl.size
        assert abs(xs.mean() - xl.mean()) < 0.5 and abs(ys.mean() - yl.mean()) < 0.5
