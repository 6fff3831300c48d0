"""The followed grid directions of the fingertip contacts (issue 21, speed): only every
`coarse_step`-th grid direction is traced, the others are roots along the offset curve. Their
contacts are the exact first touches (`contacts_from_rays(..., radius=)`) to 1e-9, for both
grippers' paths, and the maps are those of tracing every direction far below the grid's own
discretization estimate."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.estimators import _tip_nodes
from planargrasp.estimators._grid_nodes import shape_profile
from planargrasp.estimators._tip_nodes import COARSE, coarse_step, tip_center_contacts
from planargrasp.estimators.grid import grid_map
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper

TOL = 1e-9  # the stated tolerance (docs/conventions.md, "Fingertips and opening")


@pytest.fixture(scope="module")
def bottles(mpeg7_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pg.load_class(mpeg7_dir, "bottle")[:4]


def test_the_coarse_step_divides_the_resolution():
    assert coarse_step(180) == COARSE == 6
    assert coarse_step(100) == 4  # the fallback
    assert coarse_step(98) == 1  # every direction traced
    for k in range(2, 400):
        assert k % coarse_step(k) == 0


@pytest.mark.parametrize("k", [180, 100, 54])
@pytest.mark.parametrize("parallel", [True, False])
def test_the_fused_contacts_are_the_traced_first_touches(bottles, k, parallel):
    rng = np.random.default_rng(3)
    for aligned in bottles[:3]:
        spline = aligned.spline
        profile = shape_profile(spline)
        pts = spline.evaluate(np.linspace(0, spline.period, 200, endpoint=False))
        lo, hi = pts.min(0), pts.max(0)
        for center in lo + rng.uniform(0.2, 0.8, size=(3, 2)) * (hi - lo):
            for radius in (0.02, 0.1):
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
                point, _, nsub, start, node_point, _, tip, reach, node_tip, node_reach = got
                grid = contacts_from_rays(
                    spline, center, 2 * np.pi * np.arange(k) / k, radius=radius
                )
                np.testing.assert_allclose(point, grid.point, rtol=0, atol=TOL)
                np.testing.assert_allclose(reach, grid.distance, rtol=0, atol=TOL)
                angles, rows = [], []
                for i in np.flatnonzero(start >= 0):
                    for q in range(nsub[i] + 1):
                        angles.append(2 * np.pi / k * (i + q / nsub[i]))
                        rows.append(start[i] + q)
                hit = contacts_from_rays(spline, center, np.array(angles), radius=radius)
                np.testing.assert_allclose(node_point[rows], hit.point, rtol=0, atol=TOL)
                np.testing.assert_allclose(node_reach[rows], hit.distance, rtol=0, atol=TOL)
                assert np.isfinite(reach).sum() > k // 2  # rays that hit, to compare


@pytest.mark.parametrize("kind", ["parallel", "independent"])
def test_the_maps_are_those_of_tracing_every_direction(bottles, kind, monkeypatch):
    model = pg.ShapeSet.from_aligned(bottles)
    scale = np.asarray(model.length_scale, float)
    extent = [np.ptp(s.evaluate(np.linspace(0, s.period, 200)), axis=0).max() for s in model.shapes]
    size = float(np.median(np.array(extent) / scale))
    gripper = Gripper(kind, 0.05, 0.03 * size, (0.0, 0.5 * size))
    k = 180 if kind == "parallel" else 120
    fast = grid_map(model, [0.0, 0.0], gripper=gripper, resolution=k)
    monkeypatch.setattr(_tip_nodes, "coarse_step", lambda k: 1)  # the Python path: trace all
    full = grid_map(model, [0.0, 0.0], gripper=gripper, resolution=k, error_estimate=False)
    diff = np.abs(fast.probability - full.probability).max()
    assert np.ptp(full.probability) > 0.1  # a map with something to compare
    assert diff <= 1e-6
    assert diff <= 1e-3 * fast.discretization_error
