"""Fingertips and an opening range in the grid estimator, the multi-center maps and the planner
(issue 21): known answers, agreement with Monte Carlo, monotonicity and the physical check on
the masks.

Units: a `Gripper`'s lengths are in source units (pixels of each image for `load_class`);
shape ``i`` uses them times ``ShapeSet.length_scale[i]``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage.measure import points_in_poly

import planargrasp as pg
from planargrasp.errors import ShapeWarning
from planargrasp.estimators._tip_nodes import tip_contacts
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.images import read_mask
from test_fingertips import _spline, _square

R = 2.0


@pytest.fixture(scope="module")
def disc():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    return fit_closed_spline(np.c_[R * np.cos(t), R * np.sin(t)], n_ctrl=96)[0]


@pytest.fixture(scope="module")
def slotted():
    """A 10 x 4 rectangle centred at 0 with a slot of width 1, x in [-0.5, 0.5], down to y = 0."""
    h = 0.01
    x, y = np.meshgrid(np.arange(-6, 6, h), np.arange(-3, 3, h))
    mask = (np.abs(x) <= 5) & (np.abs(y) <= 2) & ~((np.abs(x) < 0.5) & (y > 0))
    return _spline(mask, h, np.array([-6.0, -3.0]))


@pytest.fixture(scope="module")
def dumbbell():
    """Two unit discs at (+-1.5, 0) joined by a neck 0.4 high."""
    h = 0.005
    x, y = np.meshgrid(np.arange(-3, 3, h), np.arange(-1.5, 1.5, h))
    mask = (
        ((x - 1.5) ** 2 + y**2 <= 1)
        | ((x + 1.5) ** 2 + y**2 <= 1)
        | ((np.abs(x) <= 1.5) & (np.abs(y) <= 0.2))
    )
    return _spline(mask, h, np.array([-3.0, -1.5]))


# ------------------------------------------------------------------------- known answers


@pytest.mark.parametrize("kind", ["independent", "parallel"])
@pytest.mark.parametrize("radius", [0.1, 0.5])
def test_a_disc_has_the_point_fingers_map(disc, kind, radius):
    point = Gripper(kind, 0.05)
    tip = Gripper(kind, 0.05, radius)
    a = pg.grid_map(disc, [0.0, 0.0], gripper=point, resolution=72)
    b = pg.grid_map(disc, [0.0, 0.0], gripper=tip, resolution=72)
    np.testing.assert_allclose(b.probability, a.probability, atol=1e-9)
    # the indicator differs only at exact ties (pairs 90 degrees apart sit on the cone's edge
    # at mu = 1), where the contacts' last bits decide
    assert np.mean(b.raw != a.raw) < 0.01


def test_zero_radius_and_no_opening_limit_is_todays_path_bit_for_bit():
    keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    for kind in ("independent", "parallel"):
        same = Gripper(kind, 0.05, 0.0, (0.0, np.inf))
        assert same.is_point and same == Gripper(kind)
        a = pg.grid_map(keys, [0.0, 0.0], gripper=Gripper(kind), resolution=36)
        b = pg.grid_map(keys, [0.0, 0.0], gripper=same, resolution=36)
        np.testing.assert_array_equal(b.probability, a.probability)


@pytest.mark.parametrize(("radius", "floor"), [(0.3, True), (0.7, False)])
def test_the_grid_contacts_in_a_slot(slotted, radius, floor):
    k = 360
    (part,) = tip_contacts(slotted, np.array([0.0, -1.0]), (k,), False, radius)
    up = k // 4  # theta = pi/2: the fingertip comes down the slot's axis
    assert np.isfinite(part.reach[up])
    if floor:  # 2 r < 1: it reaches the floor, y = 0
        np.testing.assert_allclose(part.point[up], [0.0, 0.0], atol=2e-2)
        np.testing.assert_allclose(part.tip[up], [0.0, radius], atol=2e-2)
    else:  # 2 r > 1: it rests on a rim, at (+-0.5, 2)
        np.testing.assert_allclose(np.abs(part.point[up]), [0.5, 2.0], atol=3e-2)
        assert part.tip[up][1] > 2.0
    # every interval near the slot whose contact jumps (rim to floor, rim to rim) is refined
    step = np.linalg.norm(np.roll(part.point, -1, axis=0) - part.point, axis=-1)
    near = np.arange(up - 20, up + 20)
    jumps = near[step[near] > 0.2]
    assert jumps.size >= (2 if floor else 1)
    assert np.all(part.nsub[jumps] > 1)


def test_a_fingertip_wider_than_the_gap_cannot_reach_the_neck_in_the_grid(dumbbell):
    k = 360
    center = np.array([0.0, 0.0])
    (thin,) = tip_contacts(dumbbell, center, (k,), True, 0.1)
    (wide,) = tip_contacts(dumbbell, center, (k,), True, 1.2)
    up = k // 4
    assert abs(thin.point[up][1] - 0.2) < 2e-2  # on the neck
    assert abs(wide.point[up][1]) > 0.5  # on a lobe
    jaw_thin = Gripper.parallel(variance=0.01, finger_radius=0.1)
    jaw_wide = Gripper.parallel(variance=0.01, finger_radius=1.2)
    p_thin = pg.grid_map(dumbbell, center, gripper=jaw_thin, resolution=k).at(np.pi / 2, 0)
    p_wide = pg.grid_map(dumbbell, center, gripper=jaw_wide, resolution=k).at(np.pi / 2, 0)
    assert p_thin > 0.9  # the neck's flat faces close
    assert p_wide < p_thin


@pytest.mark.parametrize("radius", [0.0, 0.1])
def test_a_jaw_narrower_than_the_square_never_grasps_it_in_the_grid(radius):
    square = _square(2.0)
    base = pg.grid_map(
        square,
        [0.0, 0.0],
        gripper=Gripper.parallel(variance=0.01, finger_radius=radius),
        resolution=180,
    )
    limit = 2.0 + 2 * radius
    narrow = Gripper.parallel(variance=0.01, finger_radius=radius, opening=(0.0, limit - 0.02))
    gm = pg.grid_map(square, [0.0, 0.0], gripper=narrow, resolution=180)
    np.testing.assert_array_equal(gm.probability, 0.0)
    np.testing.assert_array_equal(gm.raw, 0.0)
    # above the square's diagonal plus two radii every approach fits: the same map
    wide = Gripper.parallel(
        variance=0.01, finger_radius=radius, opening=(0.0, 2.0 * np.sqrt(2) + 2 * radius + 0.1)
    )
    gw = pg.grid_map(square, [0.0, 0.0], gripper=wide, resolution=180)
    np.testing.assert_array_equal(gw.raw, base.raw)  # the same indicator; the cell averages
    # may differ by the grid's error (r = 0: the point path's nodes against the fingertips')
    bound = max(gw.discretization_error, base.discretization_error)
    np.testing.assert_allclose(gw.probability, base.probability, atol=bound)
    # and just above a + 2 r the plans across the faces are unchanged
    just = Gripper.parallel(variance=0.01, finger_radius=radius, opening=(0.0, limit + 0.3))
    gj = pg.grid_map(square, [0.0, 0.0], gripper=just, resolution=180)
    for t in (0.0, np.pi / 2):
        assert abs(gj.at(t, t + np.pi) - base.at(t, t + np.pi)) < 2e-3


# ------------------------------------------------------------------------------- monotone


@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_the_grid_map_never_increases_when_the_opening_shrinks(kind):
    keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    size = 1 / pg.ShapeSet.from_aligned(keys).length_scale.mean()  # pixels per class unit
    previous = None
    for w_max in (np.inf, 3.0, 2.0, 1.5, 1.0, 0.5):
        g = Gripper(kind, 0.05, 0.02 * size, (0.0, w_max * size))
        p = pg.grid_map(keys, [0.0, 0.0], gripper=g, resolution=72).probability
        if previous is not None:
            assert np.all(p <= previous + 1e-12)
        previous = p
    assert previous.max() < 0.5


def test_on_average_the_probability_does_not_grow_with_the_fingertip():
    keys = pg.synthetic_class("key", n=4, rng=1, size=128)
    size = 1 / pg.ShapeSet.from_aligned(keys).length_scale.mean()
    means, errors = [], []
    for r in (0.0, 0.05, 0.1, 0.2):
        gm = pg.grid_map(keys, [0.0, 0.0], gripper=Gripper.independent(finger_radius=r * size))
        means.append(gm.probability.mean())
        errors.append(gm.discretization_rms)
    for a, b, e in zip(means, means[1:], errors[1:], strict=False):
        assert b <= a + 2 * e + 1e-6


# ------------------------------------------------------------------------------- units


def test_lengths_are_in_source_units_per_shape():
    keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    scales = pg.ShapeSet.from_aligned(keys).length_scale
    expected = [1 / np.sqrt(abs(np.linalg.det(a.matrix))) for a in keys]
    np.testing.assert_allclose(scales, expected)
    assert not np.allclose(scales, scales[0])  # the shapes differ in pixel scale
    # one shape with the gripper in pixels is that shape's spline with it in class units
    jaw = Gripper.parallel(finger_radius=4.0, opening=(0.0, 70.0))
    a = pg.grid_map([keys[1]], [0.0, 0.0], gripper=jaw, resolution=36)
    in_class = jaw.in_class_units(scales[1])
    b = pg.grid_map(keys[1].spline, [0.0, 0.0], gripper=in_class, resolution=36)
    np.testing.assert_array_equal(a.probability, b.probability)
    assert in_class.finger_radius == pytest.approx(4.0 * scales[1])


def test_a_model_carries_the_class_length_scale():
    keys = pg.synthetic_class("key", n=4, rng=0, size=96)
    model = pg.PCAShapeModel.fit(keys)
    assert model.length_scale == pytest.approx(pg.ShapeSet.from_aligned(keys).length_scale.mean())
    assert pg.PCAShapeModel.fit([k.spline for k in keys]).length_scale == 1.0


# ------------------------------------------------------------------------ agreement (MPEG-7)


def _class(mpeg7_dir, name, n):
    with warnings.catch_warnings():  # a few MPEG-7 files have specks and pinholes
        warnings.simplefilter("ignore", ShapeWarning)
        shapes = pg.load_class(mpeg7_dir, name)[:n]
    return shapes, pg.ShapeSet.from_aligned(shapes)


def _size_px(shapes) -> float:
    """The median object size in pixels (the extent of each aligned shape over its scale)."""
    out = []
    for a in shapes:
        pts = a.spline.evaluate(np.linspace(0, a.spline.period, 400, endpoint=False))
        ext = np.linalg.norm(pts.max(0) - pts.min(0))
        out.append(ext * np.sqrt(abs(np.linalg.det(a.matrix))))
    return float(np.median(out))


@pytest.mark.parametrize("name", ["bottle", "key", "fork"])
@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_monte_carlo_and_the_grid_agree(mpeg7_dir, name, kind):
    """Bound: the Monte Carlo 99.9% interval widened by the grid's discretization estimate
    (its ``discretization_error``, the largest difference to the map on K/2 directions)."""
    shapes, model = _class(mpeg7_dir, name, 5)
    size = _size_px(shapes)
    k = 180
    theta = 2 * np.pi * np.arange(0, k, 15) / k  # grid directions: no interpolation
    t1 = theta
    t2 = theta + np.pi if kind == "parallel" else np.roll(theta, 5)
    for radius, opening in ((0.03 * size, (0.0, np.inf)), (0.03 * size, (0.0, 0.5 * size))):
        g = Gripper(kind, 0.05, radius, opening)
        grid = pg.estimate_grid(model, [0.0, 0.0], t1, t2, gripper=g, resolution=k)
        mc = pg.estimate_mc(
            model, [0.0, 0.0], t1, t2, gripper=g, n_samples=4000, rng=3, confidence=0.999
        )
        err = grid.extra["discretization_error"]
        assert np.all(grid.probability >= mc.lower - err - 1e-9), (name, kind, opening)
        assert np.all(grid.probability <= mc.upper + err + 1e-9), (name, kind, opening)


# ---------------------------------------------------------------------------- physical


def _outline_px(aligned) -> np.ndarray:
    """The spline's outline in the image, (4000, 2) (row, col)."""
    s = np.linspace(0, aligned.spline.period, 4000, endpoint=False)
    return aligned.to_image(aligned.spline.evaluate(s))


def _fit_excess(aligned, mask) -> float:
    """How far (px) the mask sticks out of the planner's spline anywhere: the largest distance
    of a mask outline pixel center outside it (where the blur rounded a sharp tip)."""
    padded = np.pad(mask, 1)
    inner = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    pixels = np.argwhere(mask & ~inner).astype(float)
    outline = _outline_px(aligned)
    outside = ~points_in_poly(pixels, outline)
    return float(cKDTree(outline).query(pixels[outside])[0].max()) if outside.any() else 0.0


@pytest.mark.parametrize("name", ["deer", "fork", "device0"])
def test_no_top_plan_fingertip_overlaps_a_shape(mpeg7_dir, name):
    """Each top plan's fingertip disc is tangent to the planner's spline (to 1e-3 px) and
    overlaps the mask by at most ``max(1.5, 0.75 + e)`` px, ``e`` the shape's fit excess, fixed
    per shape before any plan (device0's star tips are rounded by the blur: ``e`` about 3 px)."""
    shapes, model = _class(mpeg7_dir, name, 5)
    radius = 0.03 * _size_px(shapes)
    jaw = Gripper.parallel(finger_radius=radius)
    res = pg.plan_grasps(
        shapes,
        gripper=jaw,
        top=3,
        rng=0,
        resolution=120,
        search=pg.PlanSearch(n_centers=25, mc_samples=0),
    )
    assert len(res.plans) == 3
    for a, scale in zip(shapes, model.length_scale, strict=True):
        mask = read_mask(a.source)
        tol = max(1.5, 0.75 + _fit_excess(a, mask))  # pixels: the fit and the pixel grid
        rows, cols = np.nonzero(mask)
        outline = _outline_px(a)
        for plan in res.plans:
            theta = np.array([plan.theta1, plan.theta2])
            hit = contacts_from_rays(a.spline, plan.center, theta, radius=radius * scale)
            for f in np.flatnonzero(hit.hit):
                u = np.array([np.cos(theta[f]), np.sin(theta[f])])
                rc = a.to_image((plan.center + hit.distance[f] * u)[None])[0]
                gap = np.min(np.hypot(*(outline - rc).T)) - radius
                assert gap >= -1e-3, (a.source, f, gap)
                depth = radius - np.min(np.hypot(rows - rc[0], cols - rc[1]))
                assert depth <= tol, (a.source, f, depth, tol)


@pytest.mark.parametrize("name", ["fork", "deer"])
def test_the_nodes_found_along_the_arc_are_the_traced_first_touches(mpeg7_dir, name):
    """`fill_tip_nodes` (a root along the offset curve) against a fingertip trace at every node
    angle and grid direction, also for fingertips so wide that the contact jumps over concave
    parts."""
    shapes, model = _class(mpeg7_dir, name, 3)
    center = np.array([0.05, 0.02])
    for a, scale in zip(shapes, model.length_scale, strict=True):
        for r_px in (5.0, 15.0):
            radius = r_px * scale
            (g,) = tip_contacts(a.spline, center, (360,), False, radius)
            refined = np.flatnonzero(g.start >= 0)
            angles, rows = [], []
            for i in refined:
                for q in range(g.nsub[i] + 1):
                    angles.append(2 * np.pi / 360 * (i + q / g.nsub[i]))
                    rows.append(g.start[i] + q)
            hit = contacts_from_rays(a.spline, center, np.array(angles), radius=radius)
            np.testing.assert_allclose(g.node_point[rows], hit.point, atol=1e-9)
            np.testing.assert_allclose(g.node_reach[rows], hit.distance, atol=1e-9)
            # the grid directions too (every COARSE-th traced, the others followed)
            grid = contacts_from_rays(
                a.spline, center, 2 * np.pi * np.arange(360) / 360, radius=radius
            )
            np.testing.assert_allclose(g.point, grid.point, atol=1e-9)
            np.testing.assert_allclose(g.reach, grid.distance, atol=1e-9)


def test_the_conventions_figure_is_made_by_its_script(tmp_path):
    """docs/fingertips.png is what docs/fingertips_figure.py draws (same size, same pixels up
    to anti-aliasing)."""
    import subprocess
    import sys
    from pathlib import Path

    from matplotlib.image import imread

    docs = Path(__file__).resolve().parents[1] / "docs"
    out = tmp_path / "fingertips.png"
    subprocess.run([sys.executable, str(docs / "fingertips_figure.py"), str(out)], check=True)
    new, committed = imread(out), imread(docs / "fingertips.png")
    assert new.shape == committed.shape
    assert np.mean(np.abs(new - committed)) < 0.01
    assert "fingertips.png" in (docs / "conventions.md").read_text()


def test_the_batch_settings_record_the_fingertips_and_the_opening(mpeg7_dir):
    import json

    from planargrasp.batch.settings import batch_settings, gripper_from_settings
    from planargrasp.errors import InputError

    jaw = Gripper.parallel(finger_radius=3.0, opening=(0.0, 80.0))
    fingers = Gripper.independent(finger_radius=3.0, opening=(0.0, 80.0))
    settings = batch_settings(mpeg7_dir, classes=["bottle"], grippers=[fingers, jaw])
    assert settings["finger_radius"] == 3.0 and settings["opening"] == [0.0, 80.0]
    again = json.loads(json.dumps(settings, allow_nan=False))  # strict JSON
    assert gripper_from_settings("parallel", again) == jaw
    unlimited = batch_settings(mpeg7_dir, classes=["bottle"])
    assert unlimited["opening"] == [0.0, None] and unlimited["finger_radius"] == 0.0
    assert gripper_from_settings("independent", unlimited) == Gripper.independent()
    old = {k: v for k, v in unlimited.items() if k not in ("finger_radius", "opening")}
    assert gripper_from_settings("parallel", old) == Gripper.parallel()  # older stores
    with pytest.raises(InputError, match="^grippers: expected one or more grippers"):
        batch_settings(mpeg7_dir, classes=["bottle"], grippers=[jaw, Gripper.independent()])


def test_refused_metrics_say_what_they_need(disc):
    from planargrasp.errors import InputError

    tip = Gripper.independent(finger_radius=0.1)
    with pytest.raises(InputError, match="^metric: expected closure maps"):
        pg.grid_map(disc, [0.0, 0.0], gripper=tip, metric=pg.Metric.epsilon(1.0), resolution=16)
    with pytest.raises(InputError, match=r"^metric: expected Metric.closure\(mu\)"):
        pg.plan_grasps(disc, gripper=tip, metric=pg.Metric.min_friction(1.0))
