"""Scenes (`planargrasp.planning.scene`): several MPEG-7 objects in known poses, made here."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage
from skimage.draw import polygon
from skimage.measure import find_contours
from skimage.transform import resize, rotate

from planargrasp.errors import InputError
from planargrasp.planning.calibration import Calibration
from planargrasp.planning.scene import SCENE_SCHEMA, Clearance, plan_scene


def _object(folder, name, size, angle):
    path = sorted(folder.glob(f"{name}-*.png"))[0]
    m = ndimage.binary_fill_holes(np.asarray(Image.open(path).convert("L")) > 127)
    lab, _ = ndimage.label(m)
    m = lab == 1 + np.argmax(np.bincount(lab.ravel())[1:])
    r, c = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    m = rotate(m[r[0] : r[-1] + 1, c[0] : c[-1] + 1].astype(float), angle, resize=True) > 0.5
    s = size / max(m.shape)
    return resize(m.astype(float), (round(m.shape[0] * s), round(m.shape[1] * s))) > 0.5


def _scene(folder, placed, shape=(300, 420)):
    """A label image: objects ``(name, size, angle, (row, col) of the top-left corner)``."""
    labels = np.zeros(shape, np.int32)
    for k, (name, size, angle, (r, c)) in enumerate(placed, start=1):
        m = _object(folder, name, size, angle)
        box = labels[r : r + m.shape[0], c : c + m.shape[1]]
        assert not (box[m] > 0).any(), "objects overlap"
        box[m] = k
    return labels


SCENES = [
    [("apple", 80, 10, (30, 30)), ("bottle", 90, 30, (40, 150)), ("hammer", 100, 70, (170, 40))],
    [
        ("apple", 80, 0, (20, 20)),
        ("bottle", 90, 100, (25, 112)),  # close to the apple
        ("Bone", 90, 20, (180, 230)),
        ("car", 80, 0, (60, 300)),
        ("hat", 80, 45, (170, 60)),
    ],
    [
        ("key", 80, 0, (20, 20)),
        ("fish", 80, 30, (20, 120)),
        ("bird", 70, 60, (20, 230)),
        ("deer", 90, 0, (150, 20)),
        ("turtle", 80, 0, (150, 150)),
        ("octopus", 90, 0, (150, 280)),
    ],
]
CLEAR = Clearance(finger_width=8.0)


def _outline_xy(labels, k):
    h = labels.shape[0]
    chains = find_contours((labels == k).astype(float), 0.5)
    rc = np.concatenate(chains)
    return np.c_[rc[:, 1], (h - 1) - rc[:, 0]]


def _swept(plan, finger, clearance, shape):
    """Pixels (rows, cols) of finger ``finger``'s swept region (the rule of the module)."""
    h = shape[0]
    theta = (plan.theta1, plan.theta2)[finger]
    u, n = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
    near = np.linalg.norm(plan.contact_xy[finger] - plan.center_xy)
    far = plan.start[finger] + clearance.depth
    half = clearance.finger_width / 2
    corners = [
        plan.center_xy + d * u + s * half * n
        for d, s in ((near, -1), (far, -1), (far, 1), (near, 1))
    ]
    xy = np.array(corners)
    return polygon((h - 1) - xy[:, 1], xy[:, 0], shape=shape)


@pytest.fixture(scope="module")
def planned(mpeg7_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the planner's notes on one-image classes
        return [
            (labels, plan_scene(labels, clearance=CLEAR, rng=0))
            for labels in (_scene(mpeg7_dir, s) for s in SCENES)
        ]


def test_every_object_gets_plans_on_its_own_outline(planned):
    for labels, res in planned:
        assert [o.label for o in res.objects] == list(range(1, labels.max() + 1))
        for obj in res.objects:
            assert obj.plans, obj.label
            outline = _outline_xy(labels, obj.label)
            for plan in obj.plans:
                for contact in plan.contact_xy:
                    assert np.linalg.norm(outline - contact, axis=1).min() < 1.5


def test_no_finger_path_overlaps_another_object(planned):
    for labels, res in planned:
        for obj in res.objects:
            others = (labels > 0) & (labels != obj.label)
            for plan in obj.plans:
                assert plan.probability > 0 and not plan.blockers
                for finger in (0, 1):
                    rows, cols = _swept(plan, finger, CLEAR, labels.shape)
                    assert not others[rows, cols].any(), (obj.label, plan.rank, finger)


def test_a_neighbour_moved_against_an_object_changes_its_top_plan_and_is_named(mpeg7_dir):
    alone = _scene(mpeg7_dir, [("bottle", 100, 0, (100, 180)), ("apple", 60, 0, (5, 5))])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        before = plan_scene(alone, clearance=CLEAR, rng=0, top=1).objects[0].plans[0]
        # put the apple just beyond the top plan's first contact, on its finger's way in
        u = np.array([np.cos(before.theta1), np.sin(before.theta1)])
        spot = before.contact_xy[0] + (CLEAR.finger_width + 32) * u  # the apple's centre, xy
        apple = _object(mpeg7_dir, "apple", 60, 0)
        r = int(round((alone.shape[0] - 1) - spot[1])) - apple.shape[0] // 2
        c = int(round(spot[0])) - apple.shape[1] // 2
        moved = np.where(alone == 1, 1, 0).astype(np.int32)
        box = moved[r : r + apple.shape[0], c : c + apple.shape[1]]
        assert not (box[apple] > 0).any()
        box[apple] = 2
        after = plan_scene(moved, clearance=CLEAR, rng=0, top=1).objects[0]
    top = after.plans[0]
    assert not (
        np.allclose(top.center_xy, before.center_xy) and np.isclose(top.theta1, before.theta1)
    ), "the top plan did not change"
    same = [
        p
        for p in after.blocked
        if np.allclose(p.center_xy, before.center_xy) and np.isclose(p.theta1, before.theta1)
    ]
    assert same and same[0].blockers == ("object 2",)


def test_border_is_an_obstacle_when_asked(mpeg7_dir):
    labels = _scene(mpeg7_dir, [("bottle", 100, 90, (2, 100))], shape=(140, 300))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = plan_scene(labels, clearance=CLEAR, rng=0).objects[0]
        walled = plan_scene(labels, clearance=Clearance(8.0, border=True), rng=0).objects[0]
    assert any("border" in p.blockers for p in walled.blocked)
    assert not any("border" in p.blockers for p in free.blocked)


def test_robot_ready_json_matches_its_schema(planned):
    jsonschema = pytest.importorskip("jsonschema")
    labels, _ = planned[0]
    cal = Calibration.from_pixel_size(0.5, origin=(100.0, 250.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = plan_scene(labels, clearance=CLEAR, rng=0, calibration=cal)
    record = res.as_json()
    text = json.dumps(record, allow_nan=False)  # strict: every number finite
    jsonschema.validate(json.loads(text), SCENE_SCHEMA)
    plan = record["objects"][0]["plans"][0]
    assert plan["width"] == pytest.approx(0.5 * plan["width_px"])
    assert len(plan["pose"]["orientation"]) == 4 and record["frame_id"] == "table"


def test_bad_scenes_are_clear_errors():
    with pytest.raises(InputError, match="no object of at least 64 px"):
        plan_scene(np.zeros((50, 50), bool))
    tiny = np.zeros((50, 50), bool)
    tiny[10:14, 10:14] = True
    with pytest.raises(InputError, match="largest 16 px"):
        plan_scene(tiny)
    with pytest.raises(InputError, match="positive length"):
        Clearance(finger_width=0)
    with pytest.raises(InputError, match="Clearance"):
        plan_scene(tiny, clearance=8.0)


def test_probability_of_closure_and_clear_agrees_with_monte_carlo():
    # P(closure and clear) of the grid (clearance per direction times the closure table, then
    # the noise) against draws of the executed jaw angle, each checked for closure (exact
    # contacts) and clearance at its own angle.
    from planargrasp.estimators.grid import grid_map
    from planargrasp.estimators.gridmap import periodic_interp
    from planargrasp.grasp.closure import force_closure
    from planargrasp.grasp.contacts import contacts_from_rays
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.planning import scene as sc
    from planargrasp.uncertainty.shapes import ShapeSet

    labels = np.zeros((200, 260), np.int32)
    rr, cc = np.mgrid[0:200, 0:260]
    labels[((rr - 100) / 30.0) ** 2 + ((cc - 110) / 45.0) ** 2 < 1] = 1  # an ellipse
    labels[((rr - 72) / 10.0) ** 2 + ((cc - 158) / 10.0) ** 2 < 1] = 2  # a neighbour, up right
    outline = labels * (labels != ndimage.grey_erosion(labels, size=3, mode="nearest"))
    shape = sc._aligned_shape(labels == 1, "ellipse")
    spline = shape.spline.transformed(shape.matrix, shape.offset)
    obstacles = sc._obstacle_points(outline, 1, False, labels.shape)
    jaw, clear = Gripper.parallel(variance=0.05), Clearance(finger_width=8.0)
    center = np.array([110.0, 99.0])
    k = 180
    theta = 2 * np.pi * np.arange(k) / k
    hits = contacts_from_rays(spline, center, theta)
    ok, _ = sc._clear(
        center,
        theta,
        hits.distance,
        sc._start_distance(jaw, hits.distance, clear),
        clear,
        obstacles,
    )
    assert 0 < ok.mean() < 1  # the neighbour blocks some directions
    raw = grid_map(ShapeSet([spline]), center, gripper=jaw, resolution=k).raw
    joint = sc._joint(raw, ok, jaw)
    rng = np.random.default_rng(0)
    for plan_theta in (0.0, 0.35, 0.6):
        p_grid = periodic_interp(joint, plan_theta, plan_theta + np.pi)
        drawn = plan_theta + rng.normal(scale=np.sqrt(0.05), size=4000)
        both = np.stack([drawn, drawn + np.pi])
        c = contacts_from_rays(spline, center, both)
        closes = force_closure(c.point[0], c.normal[0], c.point[1], c.normal[1], mu=1.0)
        free = np.ones(drawn.size, bool)
        for f in (0, 1):
            d = c.distance[f]
            start = np.maximum(c.distance[0], c.distance[1]) + clear.finger_width
            free &= sc._clear(center, both[f], d, start, clear, obstacles)[0]
        p_mc = float(np.mean(closes & free))
        se = np.sqrt(max(p_mc * (1 - p_mc), 1e-4) / drawn.size)
        assert abs(p_mc - p_grid) < 4 * se + 0.02, (plan_theta, p_mc, p_grid)
        if plan_theta > 0:  # toward the neighbour: far below P(closure), which is ~1 here
            assert (
                p_grid < 0.5 < periodic_interp(sc._joint(raw, np.ones(k, bool), jaw), plan_theta, 0)
            )


def test_clearance_of_every_direction_at_once_equals_the_direction_by_direction_rule():
    # _clear_turns (all centers and directions at once, each obstacle point tested only on
    # the directions whose ray passes within half a finger of it) against _clear (every point
    # against every direction), on random scenes of discs.
    from planargrasp.grasp.contacts import contacts_from_rays
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.planning import scene as sc

    rng = np.random.default_rng(5)
    rr, cc = np.mgrid[0:160, 0:200]
    blocked = []
    for trial in range(4):
        labels = np.zeros((160, 200), np.int32)
        labels[((rr - 80) / 25.0) ** 2 + ((cc - 100) / 40.0) ** 2 < 1] = 1
        for k in range(2, 6):
            r0, c0 = rng.uniform(30, 130), rng.uniform(30, 170)
            disc = ((rr - r0) ** 2 + (cc - c0) ** 2 < rng.uniform(50, 300)) & (labels == 0)
            labels[disc] = k
        outline = labels * (labels != ndimage.grey_erosion(labels, size=3, mode="nearest"))
        shape = sc._aligned_shape(labels == 1, "ellipse")
        spline = shape.spline.transformed(shape.matrix, shape.offset)
        clear = Clearance(finger_width=rng.uniform(3, 12), border=bool(trial % 2))
        obstacles = sc._obstacle_points(outline, 1, clear.border, labels.shape)
        jaw = Gripper.parallel() if trial < 2 else Gripper.independent()
        centers = np.c_[rng.uniform(80, 120, 3), rng.uniform(70, 90, 3)]
        theta = 2 * np.pi * np.arange(180) / 180
        d = contacts_from_rays(spline, centers[:, None, :], theta).distance
        start = sc._start_distance(jaw, d, clear)
        fast = sc._clear_turns(centers, theta, d, start, clear, obstacles)
        for m in range(3):
            slow, _ = sc._clear(centers[m], theta, d[m], start[m], clear, obstacles)
            np.testing.assert_array_equal(fast[m], slow)
        blocked.append(1 - fast.mean())
    assert max(blocked) > 0.05, blocked  # the neighbours block some directions


def test_objects_planned_at_once_give_what_one_at_a_time_gives(mpeg7_dir, monkeypatch):
    from planargrasp.planning import scene as sc

    labels = _scene(mpeg7_dir, SCENES[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        monkeypatch.setattr(sc, "_OBJECT_THREADS", 1)
        one = plan_scene(labels, clearance=CLEAR, rng=0).as_json()
        monkeypatch.setattr(sc, "_OBJECT_THREADS", 3)
        assert sc._object_threads(3) == 3
        three = plan_scene(labels, clearance=CLEAR, rng=0).as_json()
    assert json.dumps(one) == json.dumps(three)
