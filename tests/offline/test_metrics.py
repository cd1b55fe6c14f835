"""lab.metrics: known answers for every metric, bad input, real CRDLD labels."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from edge.rows import MaskError, Row
from lab.metrics import (
    ImageMetrics,
    aggregate,
    gt_rows_from_label,
    hough_row_angles,
    image_metrics,
    label_limit_crda,
    paper_angle_error,
    pixel_scores,
    row_scores,
    rows_through_one_point,
)

H = W = 512
SPACING = 100


def vertical_rows(xs, size=(H, W), thickness=7):
    m = np.zeros(size, np.uint8)
    for x in xs:
        cv2.line(m, (int(x), 0), (int(x), size[0] - 1), 255, thickness)
    return m


def straight(x_bottom: float, x_top: float, h: int = H) -> Row:
    pts = np.array([[x_bottom, h - 1], [x_top, 0]], np.float32)
    return Row(points=pts, angle_deg=math.degrees(math.atan2(x_top - x_bottom, h - 1)), x_bottom=x_bottom,
               confidence=1.0, curved=False)


GT_XS = [56, 156, 256, 356, 456]


def test_pixel_scores_by_hand():
    gt = np.zeros((10, 10), bool)
    gt[0] = True                      # 10 pixels
    pred = np.zeros((10, 10), bool)
    pred[0, :5] = True                # 5 of them
    pred[1, :5] = True                # 5 false positives
    acc, iou = pixel_scores(pred, gt)
    assert acc == pytest.approx(0.9)  # 5 missed + 5 extra of 100
    assert iou == pytest.approx(5 / 15)
    assert pixel_scores(np.zeros((4, 4), bool), np.zeros((4, 4), bool)) == (1.0, 1.0)
    with pytest.raises(MaskError, match="shape"):
        pixel_scores(np.zeros((4, 4), bool), np.zeros((4, 5), bool))


def test_identical_prediction_scores_perfectly():
    gt = vertical_rows(GT_XS)
    m = image_metrics(gt.astype(np.float32) / 255.0, gt)
    assert m.accuracy == 1.0 and m.iou == 1.0
    assert m.angle_error_deg == 0.0 and m.angle_pairs >= 1
    assert m.crda == pytest.approx(1.0, abs=1e-4)  # predicted rows (edge.rows) vs the label fit (lab.labels)
    assert m.row_precision == 1.0 and m.row_recall == 1.0
    assert m.centre_hit is True and m.centre_angle_err_deg == pytest.approx(0.0, abs=0.1)
    assert m.centre_x_err_px == pytest.approx(0.0, abs=0.5)
    assert m.n_gt_rows == m.n_pred_rows == 5


@pytest.mark.parametrize("shift", [2, 4, 7])
def test_crda_of_a_known_shift(shift):
    """Rows shifted by k px, spacing d: s = 1 - (k / (0.1 d))^2 at every point (hand computed)."""
    gt = vertical_rows(GT_XS)
    pred = vertical_rows([x + shift for x in GT_XS])
    m = image_metrics(pred, gt)
    want = max(0.0, 1.0 - (shift / (0.1 * SPACING)) ** 2)  # 0.96, 0.84, 0.51
    assert m.crda == pytest.approx(want, abs=0.02)
    # within 0.2 d = 20 px: every point counts for precision and recall
    assert m.row_precision == 1.0 and m.row_recall == 1.0
    assert m.centre_hit and m.centre_x_err_px == pytest.approx(shift, abs=0.5)
    assert m.centre_angle_err_deg == pytest.approx(0.0, abs=0.3)


def test_crda_by_rows_directly():
    gt = [straight(x, x) for x in GT_XS]
    pred = [straight(x + 5, x + 5) for x in GT_XS]
    rs = row_scores(pred, gt, H, W)
    assert rs.crda == pytest.approx(1 - (5 / 10) ** 2)
    # a shift beyond 0.1 d scores 0 for CRDA, beyond 0.2 d misses precision and recall
    rs = row_scores([straight(x + 25, x + 25) for x in GT_XS], gt, H, W)
    assert rs.crda == 0.0 and rs.precision == 0.0 and rs.recall == 0.0
    assert rs.centre_hit is False


def test_missing_and_extra_rows():
    gt = [straight(x, x) for x in GT_XS]
    rs = row_scores(gt[:2], gt, H, W)          # 2 of 5 rows found
    assert rs.crda == pytest.approx(2 / 5)
    assert rs.recall == pytest.approx(2 / 5) and rs.precision == 1.0
    assert rs.centre_hit is False              # the centre row (x = 256) is missing
    extra = gt + [straight(206, 206)]          # a false row half-way between two rows
    rs = row_scores(extra, gt, H, W)
    assert rs.crda == pytest.approx(1.0) and rs.recall == 1.0
    assert rs.precision == pytest.approx(5 / 6)
    rs = row_scores([], gt, H, W)
    assert rs.crda == 0.0 and rs.recall == 0.0 and rs.precision is None and rs.centre_hit is False


def test_crda_lower_half_only():
    """Only image rows v >= H/2 count: a row that is right at the bottom and wrong at the top is perfect."""
    gt = [straight(x, x) for x in GT_XS]
    # each predicted row matches below y = 255 and departs above it (a polyline with a kink)
    pred = []
    for x in GT_XS:
        pts = np.array([[x, H - 1], [x, 256], [x + 40, 0]], np.float32)
        pred.append(Row(points=pts, angle_deg=0.0, x_bottom=float(x), confidence=1.0, curved=True))
    rs = row_scores(pred, gt, H, W)
    assert rs.crda == pytest.approx(1.0) and rs.precision == 1.0 and rs.recall == 1.0


def test_undefined_row_metrics():
    one = [straight(256, 256)]
    rs = row_scores(one, one, H, W)  # a single ground-truth row: no spacing d*
    assert rs.crda is None and rs.precision is None and rs.recall is None
    assert rs.centre_hit is None or isinstance(rs.centre_hit, bool)
    rs = row_scores([straight(100, 100)], [], H, W)  # rows predicted on a label without rows
    assert rs.precision == 0.0 and rs.recall is None and rs.crda is None and rs.centre_hit is None


def test_paper_angle_error_of_a_rotated_line():
    gt = np.zeros((H, W), np.uint8)
    cv2.line(gt, (256, H - 1), (256, 0), 255, 7)
    pred = np.zeros((H, W), np.uint8)
    dx = round(math.tan(math.radians(10.0)) * (H - 1))
    cv2.line(pred, (256 - dx // 2, H - 1), (256 + dx - dx // 2, 0), 255, 7)
    assert list(hough_row_angles(gt > 0)) == pytest.approx([0.0], abs=1.01)
    err, pairs = paper_angle_error(pred > 0, gt > 0, pair_eps_deg=15.0)
    assert pairs == 1
    # Hough at 1 degree and the candidate nearest vertical: 10 degrees within one resolution step
    assert 9.0 - 1e-6 <= err <= 10.0 + 1e-6
    # the default pairing eps (5 degrees) leaves it unmatched: undefined, not zero
    err, pairs = paper_angle_error(pred > 0, gt > 0)
    assert err is None and pairs == 0


def test_paper_angle_error_skips_empty_predictions_and_aggregate_reports_it():
    gt = vertical_rows(GT_XS)
    empty = np.zeros_like(gt)
    m_empty = image_metrics(empty, gt)
    assert m_empty.angle_error_deg is None and m_empty.angle_pairs == 0
    assert m_empty.crda == 0.0 and m_empty.row_recall == 0.0 and m_empty.row_precision is None
    assert m_empty.iou == 0.0 and m_empty.centre_hit is False
    m_good = image_metrics(gt, gt)
    agg = aggregate([m_good, m_empty])
    assert agg["n_images"] == 2
    assert agg["angle_error_deg"] == 0.0 and agg["angle_defined_share"] == 0.5
    assert agg["crda"] == pytest.approx(0.5, abs=1e-4) and agg["crda_defined_share"] == 1.0
    assert agg["row_precision"] == 1.0 and agg["row_precision_defined_share"] == 0.5
    assert agg["centre_hit_rate"] == 0.5
    assert agg["iou"] == pytest.approx(0.5)
    assert aggregate([]) == {"n_images": 0}


def test_prediction_at_another_resolution():
    gt = vertical_rows([x // 2 for x in GT_XS], size=(256, 256), thickness=4)
    pred = cv2.resize(gt, (512, 512), interpolation=cv2.INTER_NEAREST).astype(np.float32) / 255.0
    m = image_metrics(pred, gt)
    assert m.iou > 0.95 and m.crda > 0.95 and m.row_precision == 1.0 and m.row_recall == 1.0
    assert m.n_gt_rows == m.n_pred_rows == 5
    # given rows are in the prediction's frame and get scaled to the label's
    rows512 = [straight(x, x, h=512) for x in GT_XS]
    m = image_metrics(pred, gt, pred_rows=rows512)
    assert m.crda > 0.95 and m.n_pred_rows == 5


def test_threshold_is_applied_to_probabilities():
    gt = vertical_rows(GT_XS)
    p = gt.astype(np.float32) / 255.0 * 0.45
    assert image_metrics(p, gt, threshold=0.5).iou == 0.0
    assert image_metrics(p, gt, threshold=0.4).iou == pytest.approx(1.0)


@pytest.mark.parametrize(("pred", "gt", "words"), [
    (np.zeros((64, 64), np.int64), np.zeros((64, 64), np.uint8), "pred"),
    (np.zeros((64, 64), np.float32), np.zeros((64, 64, 3), np.uint8), "gt_mask"),
    (np.full((64, 64), 3.0, np.float32), np.zeros((64, 64), np.uint8), "pred"),
])
def test_bad_input_names_the_mask(pred, gt, words):
    with pytest.raises(MaskError, match=words):
        image_metrics(pred, gt)


def test_image_metrics_is_a_plain_record():
    gt = vertical_rows(GT_XS)
    m = image_metrics(gt, gt, name="a.jpg", category="sunlight")
    assert isinstance(m, ImageMetrics)
    d = m.as_dict()
    assert d["name"] == "a.jpg" and d["category"] == "sunlight" and d["crda"] == pytest.approx(1.0, abs=1e-4)


@pytest.mark.crdld
def test_real_labels_against_themselves(crdld):
    items, extracted = [], []
    for f in sorted((crdld / "val" / "label").glob("*.jpg"))[:12]:
        lab = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        rows = gt_rows_from_label(lab)
        assert 3 <= len(rows) <= 13, f.name
        items.append(image_metrics(lab, lab, pred_rows=rows, gt_rows=rows, name=f.name))
        extracted.append(image_metrics(lab, lab, gt_rows=rows, name=f.name))  # the runtime's own extraction
        shifted = image_metrics(np.roll(lab, 3, axis=1), lab, gt_rows=rows)
        assert shifted.crda < 0.95 and shifted.iou < 0.6  # a 3 px shift costs CRDA and IoU
    agg = aggregate(items)
    assert agg["iou"] == 1.0 and agg["angle_error_deg"] == 0.0 and agg["angle_defined_share"] == 1.0
    assert agg["crda"] == pytest.approx(1.0) and agg["row_precision"] == 1.0 and agg["row_recall"] == 1.0
    assert agg["centre_hit_rate"] == 1.0
    # the runtime's extraction (a common vanishing point for straight rows) reproduces the label's own
    # rows almost exactly: hand-drawn label lines do not meet at exactly one point
    ext = aggregate(extracted)
    assert ext["crda"] > 0.98 and ext["row_precision"] > 0.98 and ext["row_recall"] > 0.98
    assert ext["centre_hit_rate"] == 1.0 and ext["centre_angle_err_deg"] < 0.5


def test_rows_through_one_point_meet_and_keep_their_slopes():
    # a fan through (256, -40), the middle row moved 6 px: redrawn, all pass one point again
    vp = (256.0, -40.0)
    xs_b = [20.0, 140.0, 262.0, 380.0, 500.0]
    rows = [straight(xb, vp[0] + (xb - vp[0]) * 40.0 / (H - 1 + 40.0)) for xb in xs_b]
    met = rows_through_one_point(rows, H, W)
    assert met is not None and len(met) == 5
    y = np.linspace(-60.0, -20.0, 41)  # where they meet now: the spread of x is smallest at one height
    spread = np.ptp(np.stack([[float(r.x_at(v)) for v in y] for r in met]), axis=0)
    assert spread.min() < 1e-3
    for r, o in zip(met, rows, strict=True):  # each keeps its own slope
        slope = lambda q: (float(q.x_at(0.0)) - float(q.x_at(H - 1.0))) / (H - 1.0)  # noqa: E731
        assert slope(r) == pytest.approx(slope(o), abs=1e-6)
    assert label_limit_crda(rows, H, W) < 1.0  # the moved row costs CRDA
    exact = [straight(xb, vp[0] + (xb - vp[0]) * 40.0 / (H - 1 + 40.0)) for xb in (20.0, 140.0, 256.0, 380.0, 500.0)]
    assert label_limit_crda(exact, H, W) == pytest.approx(1.0, abs=1e-6)


def test_rows_through_one_point_undefined_cases():
    assert rows_through_one_point([straight(100, 200), straight(300, 250)], H, W) is None  # fewer than 3
    curved = Row(points=np.array([[200, 511], [230, 256], [300, 0]], np.float32), angle_deg=10.0,
                 x_bottom=200.0, confidence=1.0, curved=True)
    assert rows_through_one_point([straight(100, 200), curved, straight(400, 300)], H, W) is None
    assert label_limit_crda([straight(100, 200), straight(300, 250)], H, W) is None
    # parallel in the image (the vanishing point at infinity): returned as they are
    par = [straight(x, x + 30) for x in (100.0, 250.0, 400.0)]
    met = rows_through_one_point(par, H, W)
    assert [round(float(r.x_at(0.0)), 3) for r in met] == [130.0, 280.0, 430.0]
    assert label_limit_crda(par, H, W) == pytest.approx(1.0, abs=1e-6)


def test_metrics_docstring_examples():
    import doctest

    import lab.metrics

    result = doctest.testmod(lab.metrics, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
