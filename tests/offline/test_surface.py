"""lab.surface: rendered frames on a real frame's soil and plant colours, their geometry kept."""

from __future__ import annotations

import doctest

import cv2
import numpy as np
from support.surfaces import real_frame, stylised_render

from lab import surface
from lab.surface import retone


def test_the_docstring_example_runs() -> None:
    assert doctest.testmod(surface, raise_on_error=False).failed == 0


def test_soil_takes_the_references_colour_and_plants_stay_where_the_render_put_them() -> None:
    render, real = stylised_render(), real_frame()
    out = retone(render, real)
    veg_in, veg_out = surface.vegetation(render), surface.vegetation(out)
    assert (veg_in & veg_out).sum() > 0.9 * veg_in.sum()  # the labelled rows are still vegetation
    assert (veg_out & ~cv2.dilate(veg_in.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)).sum() == 0
    soil = ~veg_in
    # the render's reddish soil (R - B = 80) now has the reference's grey (R - B about 13)
    rb = out[soil][:, 2].astype(float).mean() - out[soil][:, 0].astype(float).mean()
    assert abs(rb - 13) < 10
    # the reference's own rows (x = 44, 86) left no green in the soil between the render's rows
    assert not surface.vegetation(out)[:, 40:48].any() and not surface.vegetation(out)[:, 82:90].any()
    # leaves take the reference plants' hue: more red in them than the render's pure green had
    assert out[veg_in][:, 2].mean() > render[veg_in][:, 2].mean() + 40


def test_a_cast_shadow_keeps_its_sharp_edge_on_the_new_soil() -> None:
    render, real = stylised_render(shadow=True), real_frame()
    out = cv2.cvtColor(retone(render, real), cv2.COLOR_BGR2GRAY).astype(float)
    shade, lit = out[:, 5:15].mean(), out[:, 45:55].mean()
    assert shade < 0.5 * lit
    edge = out[:, 36:39].mean() - out[:, 41:44].mean()  # 3 px either side of the shadow's edge at x = 40
    assert edge < -0.3 * lit


def test_a_rendered_sky_is_kept() -> None:
    render = stylised_render()
    render[:20] = (220, 170, 140)  # bright blue-grey sky along the top
    out = retone(render, real_frame())
    assert np.array_equal(out[:20], render[:20])


def test_references_leave_out_frames_the_plants_cover() -> None:
    coarse = np.clip(np.array((40, 170, 60)) + np.random.default_rng(2).normal(0, 15, (16, 16, 3)), 0, 255)
    leafy = cv2.resize(coarse.astype(np.uint8), (128, 128), interpolation=cv2.INTER_LINEAR)  # leaves edge to edge
    assert surface.vegetation(leafy).mean() > 0.3
    assert surface.references([real_frame(), leafy, real_frame()]) == [0, 2]

