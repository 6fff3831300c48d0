"""The planner's fused fingertip kernel (issue 21, speed): the same contacts as the per-shape
path of `grid_map` bit for bit, and the same maps to 1e-12."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.estimators._grid_nodes import shape_profile
from planargrasp.estimators._tip_nodes import tip_center_contacts, tip_contacts
from planargrasp.estimators.grid import grid_map
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.gripper import Gripper

FIELDS = (
    "point",
    "normal",
    "nsub",
    "start",
    "node_point",
    "node_normal",
    "tip",
    "reach",
    "node_tip",
    "node_reach",
)


@pytest.fixture(scope="module")
def bottles(mpeg7_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pg.load_class(mpeg7_dir, "bottle")[:6]


def _outline(spline: pg.ClosedBSpline) -> np.ndarray:
    return spline.evaluate(np.linspace(0, spline.period, 200, endpoint=False))


def _centers(spline: pg.ClosedBSpline) -> np.ndarray:
    pts = _outline(spline)
    lo, hi = pts.min(0), pts.max(0)
    return lo + np.array([[0.5, 0.5], [0.3, 0.6], [0.7, 0.2], [0.5, 0.9], [1.3, 0.5]]) * (hi - lo)


@pytest.mark.parametrize("k", [180, 90, 54])
@pytest.mark.parametrize("parallel", [False, True])
def test_the_fused_kernel_gives_the_contacts_of_tip_contacts_bit_for_bit(bottles, k, parallel):
    for aligned in bottles[:3]:
        spline = aligned.spline
        profile = shape_profile(spline)
        for center in _centers(spline):
            for radius in (0.01, 0.05, 0.2):
                ref = tip_contacts(spline, center, (k,), parallel, radius, profile)[0]
                got = tip_center_contacts(
                    spline.polys,
                    spline.coef,
                    spline.span_circles,
                    spline.span_bounds,
                    spline.knot_spacing,
                    spline.period,
                    profile,
                    center[0],
                    center[1],
                    k,
                    parallel,
                    radius,
                )
                for name, value in zip(FIELDS, got, strict=True):
                    np.testing.assert_array_equal(value, getattr(ref, name), err_msg=name)


@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_the_planner_maps_with_fingertips_are_the_grid_maps(bottles, kind):
    model = pg.ShapeSet.from_aligned(bottles)
    scale = np.asarray(model.length_scale, float)
    extent = [np.ptp(_outline(s), axis=0).max() for s in model.shapes]
    size = float(np.median(np.array(extent) / scale))  # the object's size in pixels
    gripper = Gripper(kind, 0.05, 0.03 * size, (0.0, 0.8 * size))
    centers = np.array([[0.0, 0.0], [0.1, -0.2], [-0.3, 0.15], [0.05, 0.4]])
    k = 72
    cm = center_maps(
        list(model.shapes),
        np.asarray(model.weights),
        centers,
        resolution=k,
        mu=1.0,
        gripper=gripper,
        keep_maps=True,
        threads=1,
        length_scale=scale,
    )
    for center, got in zip(centers, cm.maps, strict=True):
        ref = grid_map(model, center, gripper=gripper, resolution=k, error_estimate=False)
        # The same contacts bit for bit (above); the sums of the two paths' accumulation
        # order differ in the last bits (as for point fingers).
        np.testing.assert_allclose(got, ref.probability, rtol=0, atol=1e-12)
        assert np.ptp(got) > 0.1  # a map with something to compare
