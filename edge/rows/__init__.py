"""Row mask -> crop rows (de Silva, Cielniak, Gao, ICRA 2022, extended to curved rows and to the
thick, fragmented, probabilistic masks a small U-Net outputs).

The paper's structure -- centre lines -> Hough -> clustering -> one line per cluster -- is kept; each
departure is marked [departure] and can be switched back where noted.  Everything runs at a reduced
working height (``RowsConfig.work_height``) and is scaled back:

1. threshold the mask (probabilities > ``threshold``; the pipeline passes ``threshold_share`` x the
   model card's value; uint8 0/255 > 255 x threshold; 0/1 and bool as is).  [departure] Hysteresis for probability masks: blobs above
   ``low_threshold_ratio`` x threshold count where they touch a pixel above the threshold (the faint
   flanks and bridges of a row; faint specks alone do not).  Area-resized to the working height (a
   working pixel is on when a quarter of it is covered);
2. centre lines.  [departure] (``centres="runs"``; ``"skeleton"`` is the paper's skeletonize) a thick
   blob's skeleton is a tree of spurs, so instead each run of on pixels along an image row gives one
   centre point, its probability-weighted mean x (sub-pixel); runs wider than ``max_run_frac`` of the
   height (merged rows, bands) give none.  Runs are chained to the run below them; x is smoothed along
   the chain and the chain gives each point a local direction (none for specks under 2 image rows tall:
   they never shape a row); gaps between linked centres are filled at 1 px steps for the votes (an
   oblique row then gets one vote per pixel of length, as a skeleton) and the fits use the run centres;
3. Hough transform (1 px x 1 degree, rows at most ``max_angle_deg`` from vertical).  [departure] With
   run centres it is direction-aware: a point votes only for lines within ``hough_dir_tol_deg`` of its
   own direction, so lines that cross rows (through the blobs of several of them) get no votes; the
   accumulator is summed over +-1 px of rho (ragged centres) and its 3 x 3 local maxima are the
   candidates, the ``max_candidates`` strongest kept (votes >= ``hough_votes_frac`` of the height);
4. clustering of the candidates: two lines are neighbours when their angles differ by less than
   ``cluster_angle_deg`` AND their horizontal gap, measured at the mean height of their support, is
   under ``cluster_gap_frac`` of the width (angle alone, the paper, cannot split the parallel rows of a
   top-down view).  [departure] (``clustering="leaders"``; ``"dbscan"`` is the paper's DBSCAN with
   min_samples 1) leader clustering, strongest first: single-linkage DBSCAN chains neighbouring rows
   together through the candidates that bridge them where rows converge and loses rows;
5. each cluster's strongest line seeds a row; centre points go to the nearest row and each row is
   refitted by least squares, x(y) a line, in ``refine_iterations`` rounds with a band that narrows
   from ``refine_tol_frac`` to ``fit_tol_frac`` of the height [departure: the band starts wide so that a
   seed a few degrees off still gathers its whole fragmented row], never fitting points near two rows,
   on the border, or whose direction differs from the row's by more than ``dir_tol_deg``.  Two rows one
   line (or curve) explains together about as well as each alone, with ``absorb_share`` of the smaller
   in the band of the larger, are joined; near-duplicates are merged.  With ``allow_curves``, rounds
   in which a row may become a quadratic follow when any row would: it must fit clearly better
   (``curve_gain``), bend by more than ``curve_min_dev_frac`` of the height, at most
   ``curve_max_dev_frac``, and more than ``curve_snr`` x its points' scatter (ragged blobs fit curves);
6. support: a row's covered length is the number of 1 px steps along its visible extent with mask on
   within ``cover_tol_frac`` of the height [departure: measured on the mask along the row, not by
   counting skeleton pixels, so it counts a thick blob once and a gap as a gap]; rows with less than
   ``min_length_frac`` of the height, or less than ``min_support`` of their visible length, are dropped
   (weak short fragments are not rows).  Strongest first (covered length x support share), a row is
   kept when it crosses no kept row below ``no_cross_top_frac`` of the height (real rows only meet
   near the vanishing point) and, [departure] when at least ``min_own_share`` of its covered length lies
   outside the ``claim_tol_frac`` band of the kept rows (duplicates and lines bridging two rows);
7. each row is extended to the image border at both ends (the CRDLD labelling convention draws rows
   continuously across plant gaps out to the border); ``confidence`` is its support share;
8. [departure] vanishing point (``vanishing_point``, on by default): straight rows on flat ground
   meet at one image point.  When at least 3 straight rows pass near a common point above the
   image's upper part, holding ``vp_min_inlier_share`` of the support, the fan of
   lines through that point is searched instead: each line is scored by the mean mask strength along
   it below ``fan_top_frac`` of the height, and its peaks are the rows (then refitted to their own
   centre points in a narrow band).  A weak row that the Hough stage missed is found, and a line
   crossing the rows through plant blobs is not a candidate at all.  Curved fields (curved rows
   holding more than ``vp_max_curved_share`` of the support; a lone curved fragment among straight
   rows is clutter and is replaced) and top-down views (nearly parallel rows) keep step 7's rows.

Between frames of one stream the pipeline first tries ``edge.rows.track.follow_rows``: the last frame's
rows refitted near where they were, used only when this frame's mask confirms every one
(``rows.track``); steps 1-8 run otherwise, and at least every ``track_redetect_every`` frames.

Coordinates: image pixels, x right, y down, origin top-left, pixel centres at integers.
Angles are degrees from vertical, POSITIVE when the row's far (top) end lies to the RIGHT of its near
(bottom) end.  All thresholds are fractions of the image size (or angles); none is tuned per image.

Benchmark: ``python -m edge.rows --bench [--n 200]`` (512 x 512 masks from real CRDLD val labels).
"""

from edge.rows.clustering import dbscan_precomputed
from edge.rows.extract import extract_rows
from edge.rows.row import MaskError, Row
from edge.rows.threshold import binarize

__all__ = ["MaskError", "Row", "extract_rows", "binarize", "dbscan_precomputed"]
