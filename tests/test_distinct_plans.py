"""Distinct plans by contact (issue 21): the top plans touch the typical shape at places at
least the stated contact distance apart; each plan states its opening and fingertip circles."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.planning._candidates import Candidate, suppress
from planargrasp.planning._distinct import DistinctPlans, contact_distance, shape_diameter
from planargrasp.planning._finishing import class_radii
from planargrasp.planning.frames import plan_in_image
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.synthetic import write_class


def _class(mpeg7_dir: Path, name: str) -> list:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the MPEG-7 images' cleaning notes
        return pg.load_class(mpeg7_dir, name)


def _rule(splines, gripper, fraction: float = 0.05) -> DistinctPlans:
    weights = np.full(len(splines), 1.0 / len(splines))
    search = PlanSearch(contact_separation=fraction)
    return DistinctPlans.of(splines, weights, search=search, gripper=gripper)


def _pairwise(rule: DistinctPlans, centers, thetas) -> list[float]:
    cands = [
        Candidate(0.0, np.asarray(c, float), np.asarray(t, float))
        for c, t in zip(centers, thetas, strict=True)
    ]
    pts = rule.contacts(cands)
    n = len(pts)
    return [float(contact_distance(pts[i], pts[j])) for i in range(n) for j in range(i + 1, n)]


@pytest.fixture(scope="module")
def ellipses():
    return [fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=48)[0] for b in (0.8, 1.2)]


def test_contact_distance_is_the_larger_finger_move_least_over_the_swap():
    a = np.array([[0.0, 0.0], [4.0, 0.0]])
    b = np.array([[4.0, 1.0], [0.0, 0.5]])  # the same fingers swapped, moved 1 and 0.5
    assert contact_distance(a, b) == pytest.approx(1.0)
    assert contact_distance(a, a) == 0.0
    c = a + [[0.0, 0.0], [0.0, 3.0]]  # one finger moved 3: distinct, though the other stays
    assert contact_distance(a, c) == pytest.approx(3.0)
    assert np.isnan(contact_distance(a, np.full((2, 2), np.nan)))


def test_the_distance_is_a_fraction_of_the_diameter_and_at_least_two_fingertip_radii(ellipses):
    diameter = shape_diameter(ellipses[1])
    assert diameter == pytest.approx(4.0, rel=1e-3)  # the 2 x 1.2 ellipse: 2a
    rule = _rule(ellipses[1:], pg.Gripper.parallel(), 0.1)
    assert rule.contact_distance == pytest.approx(0.1 * diameter)
    wide = _rule(ellipses[1:], pg.Gripper.parallel(finger_radius=0.5), 0.1)
    assert wide.contact_distance == pytest.approx(1.0) and wide.radius == 0.5


def test_rule_off_is_the_center_and_direction_suppression(ellipses):
    rng = np.random.default_rng(0)
    pool = [
        Candidate(float(rng.random()), rng.normal(0, 0.3, 2), rng.uniform(0, 2 * np.pi, 2))
        for _ in range(300)
    ]
    off = _rule(ellipses, pg.Gripper.independent(), 0.0)
    assert not off.uses_contacts and off.contact_distance == 0.0
    assert off.suppress(pool, 8) == suppress(pool, PlanSearch().min_separation, False, 8)
    on = _rule(ellipses, pg.Gripper.independent())
    kept = on.suppress(pool, 8)
    assert kept[0] is max(pool, key=lambda c: c.value)  # the best plan is always kept
    d = _pairwise(on, [c.center for c in kept], [c.theta for c in kept])
    assert on.contact_distance > 0 and min(d) >= on.contact_distance
    # One jaw line across the ellipse from centers 0.5 apart: distinct to the center rule,
    # the same grasp (the same contacts) to the contact rule.
    theta = np.array([np.pi / 2, -np.pi / 2])
    a, b = Candidate(0.9, np.zeros(2), theta), Candidate(0.8, np.array([0.0, 0.5]), theta)
    assert off.suppress([a, b], 2) == [a, b] and on.suppress([a, b], 2) == [a]


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "0.05", True])
def test_bad_contact_separation_is_a_clear_error(bad):
    with pytest.raises(InputError, match="contact_separation"):
        PlanSearch(contact_separation=bad)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["key", "bottle"])
@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_top3_contacts_are_at_least_the_contact_distance_apart(mpeg7_dir, name, kind):
    """The acceptance of issue 21 on MPEG-7 keys and bottles (the folder has no guitars)."""
    shapes = _class(mpeg7_dir, name)
    gripper = pg.Gripper.from_name(kind)
    res = plan_grasps(shapes, gripper=gripper, top=3, rng=0, search=PlanSearch(mc_samples=0))
    rule = _rule([s.spline for s in shapes], gripper)
    assert len(res.plans) == 3
    assert res.contact_distance == pytest.approx(rule.contact_distance) and rule.distance > 0
    d = _pairwise(rule, [p.center for p in res.plans], [[p.theta1, p.theta2] for p in res.plans])
    assert min(d) >= res.contact_distance, d


@pytest.mark.slow
def test_without_the_contact_rule_key_plans_touch_the_same_places(mpeg7_dir):
    """What the rule fixes: the center/direction rule alone keeps plans whose contacts lie
    closer than 5% of the key's size (issue 21's guitars: within 7 px)."""
    shapes = _class(mpeg7_dir, "key")
    gripper = pg.Gripper.parallel()
    off = PlanSearch(mc_samples=0, contact_separation=0)
    res = plan_grasps(shapes, gripper=gripper, top=3, rng=0, search=off)
    assert res.contact_distance == 0.0
    rule = _rule([s.spline for s in shapes], gripper)
    d = _pairwise(rule, [p.center for p in res.plans], [[p.theta1, p.theta2] for p in res.plans])
    assert min(d) < rule.contact_distance


@pytest.mark.slow
def test_cli_top3_on_keys_reports_distinct_contacts_and_openings(mpeg7_dir, capsys):
    keys = sorted(str(p) for p in Path(mpeg7_dir).glob("key-*.png"))
    argv = ["plan", *keys, "--gripper", "parallel", "--top", "3", "--check-samples", "0"]
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    s = doc["settings"]
    assert s["contact_separation"] == 0.05 and s["contact_distance"] > 0
    rule = _rule([a.spline for a in _class(mpeg7_dir, "key")], pg.Gripper.parallel())
    assert s["contact_distance"] == pytest.approx(rule.contact_distance, rel=1e-6)
    plans = doc["plans"]
    d = _pairwise(
        rule,
        [p["class"]["center"] for p in plans],
        [[p["class"]["theta1"], p["class"]["theta2"]] for p in plans],
    )
    assert len(plans) == 3 and min(d) >= s["contact_distance"] * (1 - 1e-9)
    for p in plans:  # point fingers: the fingertips are the contacts, the opening the width
        assert p["image"]["fingertips"] == p["image"]["contacts"]
        assert p["image"]["finger_radius"] == 0 and p["metric"]["finger_radius"] == 0
        assert p["metric"]["opening"] == pytest.approx(p["metric"]["width"])
        assert p["class"]["opening"] > 0
    assert main(argv) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("#")]
    assert len(lines) == 3 and all(" opening=" in ln for ln in lines)


def test_plan_states_its_opening_and_fingertips_in_every_frame():
    keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    res = plan_grasps(
        keys,
        gripper=pg.Gripper.parallel(),
        top=2,
        rng=0,
        search=PlanSearch(n_centers=30, mc_samples=0),
    )
    for p in res.plans:
        assert p.fingertip_center.shape == (3, 2, 2) and p.opening.shape == (3,)
        np.testing.assert_array_equal(p.fingertip_center, p.contact_point)  # point fingers
        np.testing.assert_array_equal(p.fingertip_radius, 0.0)
        width = np.linalg.norm(p.contact_point[:, 1] - p.contact_point[:, 0], axis=-1)
        np.testing.assert_allclose(p.opening, width)
        im = p.images[0]
        unit = im.class_unit_metric
        assert im.opening_metric == pytest.approx(p.opening[0] * unit)
        assert im.opening_xy == pytest.approx(im.opening_metric / im.pixel_size)
        np.testing.assert_allclose(im.fingertip_xy, im.contact_xy)


def test_fingertip_circles_in_the_image_follow_the_shape_scale(ellipses):
    """A fingertip of radius r (class frame) is r x the class unit in user units, its center
    r beyond the contact along the finger's line on a convex shape's flat-enough rim."""
    keys = pg.synthetic_class("key", n=2, rng=0, size=96)
    shape = keys[0]
    unit = float(np.sqrt(abs(np.linalg.det(shape.matrix))))
    center, theta = np.zeros(2), np.array([np.pi / 2, -np.pi / 2])
    hit = pg.contacts_from_rays(shape.spline, center, theta, radius=0.05)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    tips = center + hit.distance[:, None] * u
    im = plan_in_image(shape, center, *theta, hit.point, hit.normal, fingertip=tips, radius=0.05)
    assert im.finger_radius_metric == pytest.approx(0.05 * unit)
    assert im.finger_radius_xy == pytest.approx(0.05 * unit / im.pixel_size)
    gap = np.linalg.norm(im.fingertip_metric - im.contact_metric, axis=-1)
    np.testing.assert_allclose(gap, im.finger_radius_metric, rtol=1e-6)  # touching discs
    assert im.opening_metric == pytest.approx(np.linalg.norm(tips[1] - tips[0]) * unit)
    members = pg.ShapeSet(keys)  # AlignedShapes: each with its own length scale
    radii = class_radii(pg.Gripper.parallel(finger_radius=2.0), members, members.enumerate()[0])
    np.testing.assert_allclose(radii, 2.0 / np.sqrt([abs(np.linalg.det(k.matrix)) for k in keys]))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_top3_on_guitars_touch_different_places(kind):
    """Issue 21's guitars (not in the MPEG-7 folder): on a built-in synthetic guitar class (two
    bouts and a waist, a thin neck) the top 3 contacts are the stated distance apart."""
    shapes = pg.synthetic_class("guitar", n=12, rng=3, size=200)
    gripper = pg.Gripper.from_name(kind)
    res = plan_grasps(shapes, gripper=gripper, top=3, rng=0, search=PlanSearch(mc_samples=0))
    rule = _rule([s.spline for s in shapes], gripper)
    assert len(res.plans) == 3 and res.contact_distance == pytest.approx(rule.contact_distance)
    d = _pairwise(rule, [p.center for p in res.plans], [[p.theta1, p.theta2] for p in res.plans])
    assert min(d) >= res.contact_distance, d


def test_cli_contact_separation_is_the_rule_and_is_recorded(tmp_path, capsys):
    files = write_class(tmp_path, "key", n=3, rng=0, size=96)
    argv = ["plan", *map(str, files), "--top", "3", "--check-samples", "0", "--resolution", "36"]
    distances = {}
    for sep in ("0", "0.1"):
        assert main([*argv, "--contact-separation", sep, "--json"]) == 0
        s = json.loads(capsys.readouterr().out)["settings"]
        assert s["contact_separation"] == float(sep)
        distances[sep] = s["contact_distance"]
    assert distances["0"] == 0 < distances["0.1"]
    for bad in ("-0.1", "nan", "2"):
        out = tmp_path / "p.json"
        code = main([*argv, "--contact-separation", bad, "--json", "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and "--contact-separation" in err and not out.exists()
