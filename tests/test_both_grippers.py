"""Both grippers in one pass (issue 24): the contacts of a center traced once for the
independent fingers and the parallel jaw, equal bit for bit to two separate computations."""

import dataclasses
import warnings

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.errors import InputError
from planargrasp.estimators import multicenter
from planargrasp.estimators._both_kernels import both_center_contacts
from planargrasp.estimators._grid_nodes import shape_profile
from planargrasp.estimators._multi_kernels import grid_directions, shape_center_contacts
from planargrasp.estimators.multicenter import center_maps, center_maps_pair
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning import planner
from planargrasp.planning.planner import PlanSearch, plan_grasps, plan_grasps_both
from planargrasp.shape.classes import load_class

SEARCH = PlanSearch(n_centers=30, mc_samples=20)


@pytest.fixture(scope="module")
def keys():
    return pg.synthetic_class("key", n=3, rng=0, size=96)  # not convex: jumps, tangent rays


def _splines(keys):
    return [s.spline for s in keys], np.full(len(keys), 1 / len(keys))


def test_shared_contacts_are_each_grippers_own(keys):
    splines, _ = _splines(keys)
    k, differs = 72, 0
    for spline in splines:
        bins = int(np.clip(4 * spline.n_ctrl, 256, 1024))
        args = (spline.polys, spline.coef, spline.knot_spacing, spline.period)
        profile = shape_profile(spline)
        for cx, cy in ((0.0, 0.0), (0.3, -0.1), (-0.6, 0.05)):
            both = both_center_contacts(*args, profile, cx, cy, k, bins, grid_directions(k))
            for parallel, own in ((False, both[2:6]), (True, both[6:10])):
                ref = shape_center_contacts(
                    *args, profile, cx, cy, k, parallel, bins, grid_directions(k)
                )
                for a, b in zip(both[:2] + own, ref, strict=True):
                    np.testing.assert_array_equal(a, b)
            differs += int(np.any(both[2] != both[6]))
    assert differs > 0  # the jaw's node plan differed somewhere: the path that copies less ran


@pytest.mark.parametrize("k", [36, 72])
def test_pair_maps_equal_two_center_maps_bit_for_bit(keys, k):
    splines, w = _splines(keys)
    centers = np.array([[0.0, 0.0], [0.3, -0.1], [-0.6, 0.05], [0.1, 0.02]])
    free, jaw = Gripper.independent(variance=0.05), Gripper.parallel(variance=0.1)
    for order in ((free, jaw), (jaw, free)):
        pair = center_maps_pair(
            splines, w, centers, resolution=k, mu=0.6, grippers=order, keep_maps=True, threads=2
        )
        for g, got in zip(order, pair, strict=True):
            ref = center_maps(
                splines, w, centers, resolution=k, mu=0.6, gripper=g, keep_maps=True, threads=1
            )
            assert got.gripper == g.kind
            for field in ("maps", "best", "peak_value", "peak_theta", "centers"):
                np.testing.assert_array_equal(getattr(got, field), getattr(ref, field))


def _same_result(a, b):
    """The same result: every number of it (its JSON, exact) and the arrays bit for bit."""
    assert a.to_json() == b.to_json()
    np.testing.assert_array_equal(a.where_values.best, b.where_values.best)
    np.testing.assert_array_equal(a.centers, b.centers)
    assert len(a.plans) == len(b.plans) > 0
    for p, q in zip(a.plans, b.plans, strict=True):
        for f in dataclasses.fields(p):
            x, y = getattr(p, f.name), getattr(q, f.name)
            if isinstance(x, np.ndarray | float | int):
                np.testing.assert_array_equal(x, y)


def test_plan_grasps_both_equals_two_plan_grasps_in_one_pass(keys, monkeypatch):
    grippers = (Gripper.parallel(), Gripper.independent(variance=0.08))
    separate = [plan_grasps(keys, gripper=g, top=3, rng=7, search=SEARCH) for g in grippers]
    calls = []

    def pair(*args, **kwargs):
        calls.append(kwargs["grippers"])
        return center_maps_pair(*args, **kwargs)

    def no_single(*args, **kwargs):  # the lattice's maps must come from the shared pass
        raise AssertionError("center_maps called for a point gripper")

    monkeypatch.setattr(planner, "center_maps_pair", pair)
    monkeypatch.setattr(planner, "center_maps", no_single)
    both = plan_grasps_both(keys, grippers=grippers, top=3, rng=7, search=SEARCH)
    assert len(calls) == 1 and [r.gripper for r in both] == ["parallel", "independent"]
    for a, b in zip(both, separate, strict=True):
        _same_result(a, b)


def test_a_generator_is_drawn_from_gripper_by_gripper(keys):
    grippers = (Gripper.independent(), Gripper.parallel())
    rng = np.random.default_rng(3)
    separate = [plan_grasps(keys, gripper=g, top=1, rng=rng, search=SEARCH) for g in grippers]
    both = plan_grasps_both(
        keys, grippers=grippers, top=1, rng=np.random.default_rng(3), search=SEARCH
    )
    for a, b in zip(both, separate, strict=True):
        _same_result(a, b)


def test_pose_noise_and_user_centers_give_the_separate_results(keys):
    grippers = (Gripper.independent(), Gripper.parallel())
    centers = np.array([[0.0, 0.0], [0.3, -0.1], [-0.6, 0.05], [0.1, 0.02]])
    pose = pg.PoseNoise(translation=2.0, rotation=0.05)
    kw = dict(top=2, rng=1, search=SEARCH, centers=centers, pose=pose)
    both = plan_grasps_both(keys, grippers=grippers, **kw)
    for g, got in zip(grippers, both, strict=True):
        _same_result(got, plan_grasps(keys, gripper=g, **kw))


def test_fingertips_and_screens_plan_by_separate_passes(keys, monkeypatch):
    called = []
    monkeypatch.setattr(planner, "center_maps_pair", lambda *a, **k: called.append(1))
    tips = (Gripper.independent(), Gripper.parallel(finger_radius=1.0))
    both = plan_grasps_both(keys, grippers=tips, top=1, rng=0, search=SEARCH)
    ref = plan_grasps(keys, gripper=tips[1], top=1, rng=0, search=SEARCH)
    _same_result(both[1], ref)
    screened = dataclasses.replace(SEARCH, optimality=0.01)
    plan_grasps_both(keys, top=1, rng=0, search=screened)
    assert not called


def test_a_friction_law_plans_by_separate_passes(keys, monkeypatch):
    monkeypatch.setattr(planner, "center_maps_pair", lambda *a, **k: pytest.fail("paired"))
    law = pg.Metric.closure(friction="uniform:0.4,0.9")
    grippers = (Gripper.independent(), Gripper.parallel())
    both = plan_grasps_both(keys, grippers=grippers, metric=law, top=1, rng=0, search=SEARCH)
    for g, got in zip(grippers, both, strict=True):
        _same_result(got, plan_grasps(keys, gripper=g, metric=law, top=1, rng=0, search=SEARCH))


def test_bad_grippers_fail_before_any_work(keys, monkeypatch):
    monkeypatch.setattr(planner, "_plan_grasps", lambda *a, **k: pytest.fail("planned"))
    with pytest.raises(InputError, match="expected a non-empty sequence of Grippers"):
        plan_grasps_both(keys, grippers=[])
    with pytest.raises(InputError, match="expected a non-empty sequence of Grippers"):
        plan_grasps_both(keys, grippers=Gripper.parallel())
    with pytest.raises(InputError, match="expected a Gripper"):
        plan_grasps_both(keys, grippers=["parallel"])
    with pytest.raises(InputError, match="even"):
        plan_grasps_both(keys, resolution=37)


def test_the_front_exports_it():
    assert pg.plan_grasps_both is plan_grasps_both
    assert multicenter.center_maps_pair is center_maps_pair


@pytest.mark.slow
def test_mpeg7_bottles_both_grippers_equal_separate_calls(mpeg7_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bottles = load_class(mpeg7_dir, "bottle")
    search = PlanSearch(n_centers=60, mc_samples=20)
    both = plan_grasps_both(bottles, top=3, rng=0, search=search)
    for g, got in zip((Gripper.independent(), Gripper.parallel()), both, strict=True):
        _same_result(got, plan_grasps(bottles, gripper=g, top=3, rng=0, search=search))
