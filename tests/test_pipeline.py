"""Image -> blur -> chain -> spline -> alignment, end to end on shapes with known answers."""

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage.transform import rescale, rotate

from planargrasp.shape.analytic import render_ellipse
from planargrasp.shape.classes import align_spline, fit_contour
from planargrasp.shape.contour import contour_from_image
from planargrasp.shape.masks import blur_mask, clean_mask
from planargrasp.shape.synthetic import bottle_mask


def spline_from_mask(mask: np.ndarray, order: int = 4):
    contour = contour_from_image(blur_mask(clean_mask(mask), order=order))
    return fit_contour(contour)


@pytest.mark.parametrize(("a", "b", "angle"), [(20, 20, 0.0), (50, 30, 0.3), (150, 60, 1.1)])
def test_rendered_ellipses_fit_to_a_fraction_of_a_pixel(a, b, angle):
    size = int(2 * a + 40)
    mask = render_ellipse(a, b, angle=angle, image_size=size)
    spline, report = spline_from_mask(mask)
    # The spline follows its boundary chain to a fraction of a pixel (its knots are about
    # sqrt(area) / 20 apart, so it smooths the chain's pixel steps) ...
    assert report.max_error < 0.5 and report.rms_error < 0.15
    # ... and the true ellipse: distance to a dense sampling of it (spacing < 0.01 px).
    c = np.array([(size - 1) / 2, (size - 1) / 2])
    t = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    truth = np.c_[a * np.cos(t), b * np.sin(t)] @ rot.T + c
    dist, _ = cKDTree(truth).query(spline.sample(2000))
    # Rendering by pixel centres (no anti-aliasing) puts single boundary pixels up to 0.5 px
    # off on shallow slopes; the blur spreads but cannot remove that.
    assert dist.max() < 0.6 and np.sqrt(np.mean(dist**2)) < 0.2
    # Exact area and second moments of the spline against the analytic values. Rendering by
    # pixel centres and the blur (curved edges shrink by order / (8 R) px) bias the area by
    # well under 1 %.
    assert spline.area == pytest.approx(np.pi * a * b, rel=0.01)
    np.testing.assert_allclose(spline.centroid, c, atol=0.1)
    evals = np.linalg.eigvalsh(spline.second_moment)
    np.testing.assert_allclose(evals, [b * b / 4, a * a / 4], rtol=0.02)


@pytest.mark.parametrize("seed", [3, 11])
def test_alignment_invariant_under_image_rotation_translation_scale(seed):
    mask = bottle_mask(seed, size=300)
    ref, _, _ = align_spline(spline_from_mask(mask)[0])
    variants = [
        np.rot90(mask),
        np.roll(np.rot90(mask, 2), (7, -5), axis=(0, 1)),
        rotate(mask.astype(float), 37.0, order=1) > 0.5,
        rescale(mask.astype(float), 1.7, order=1) > 0.5,
        np.fliplr(rotate(mask.astype(float), -110.0, order=1) > 0.5)[:, ::-1],
    ]
    theta = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    for variant in variants:
        aligned, _, _ = align_spline(spline_from_mask(variant)[0])
        np.testing.assert_allclose(aligned.second_moment, ref.second_moment, atol=0.01)
        assert aligned.central_moment_along([1.0, 0.0], 3) > 0
        # The aligned outlines coincide: compare radii from the centroid on 90 rays.
        from planargrasp.grasp.contacts import outermost_hit

        r_ref, _ = outermost_hit(ref, np.zeros(2), theta)
        r_var, _ = outermost_hit(aligned, np.zeros(2), theta)
        assert np.median(np.abs(r_var - r_ref)) < 0.01
        assert np.max(np.abs(r_var - r_ref)) < 0.08
