"""`PlanResult` and `GraspPlan` print in a few lines and export to the ``plan --json`` schema."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.cli.main import main
from planargrasp.shape.synthetic import write_class


@pytest.fixture(scope="module")
def keys(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    folder = tmp_path_factory.mktemp("keys")
    return [str(p) for p in write_class(folder, "key", n=4, rng=2, size=128)]


@pytest.fixture(scope="module")
def planned(keys):
    shapes = pg.load_class(None, "", files=keys)
    search = pg.PlanSearch(n_centers=20, mc_samples=20)
    result = pg.plan_grasps(
        shapes,
        gripper=pg.Gripper.parallel(),
        resolution=36,
        top=3,
        rng=0,
        targets=shapes[:1],
        search=search,
    )
    return result, shapes


def test_repr_is_short_and_lists_the_top_plans(planned):
    result, _ = planned
    text = repr(result)
    lines = text.splitlines()
    assert len(lines) == 1 + len(result.plans) <= 6
    assert lines[0].startswith("PlanResult(grid, parallel, mu=1, variance=0.05, 3 plans over ")
    assert "array(" not in text and "where_values" not in text and len(text) < 1200
    for plan, line in zip(result.plans, lines[1:], strict=True):
        assert line.strip() == repr(plan)
        assert line.strip().startswith(f"GraspPlan(#{plan.rank} P={plan.probability:.4f}")
        assert " px)" in line  # contacts on the target image


def test_contacts_are_top_level_in_the_target_frame(planned):
    result, _ = planned
    for plan in result.plans:
        assert plan.contacts.shape == (2, 2)
        np.testing.assert_array_equal(plan.contacts, plan.images[0].contact_xy)


def test_to_json_is_strict_and_matches_the_command_line(planned, keys, capsys):
    result, _ = planned
    doc = json.loads(result.to_json(), parse_constant=pytest.fail)
    assert doc == result.to_dict() and doc["schema_version"] == 2
    alone = json.loads(result.plans[0].to_json())  # a plan alone does not know the confidence
    interval = alone["probability_interval"]  # the check's interval, without its level
    assert alone == {**doc["plans"][0], "check": alone["check"], "probability_interval": interval}
    assert interval == {
        k: v for k, v in doc["plans"][0]["probability_interval"].items() if k != "confidence"
    }
    assert alone["check"] == {
        k: v for k, v in doc["plans"][0]["check"].items() if k != "confidence"
    }
    assert doc["settings"]["method"] == "grid" and len(doc["plans"]) == len(result.plans)
    argv = ["plan", *keys, "--gripper", "parallel", "--resolution", "36", "--top", "3"]
    argv += ["--no-pose-noise"]  # the Python result above has none (plan adds 1 px by default)
    assert main([*argv, "--n-centers", "20", "--check-samples", "20", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert len(cli["plans"]) == len(doc["plans"])
    for ours, theirs in zip(doc["plans"], cli["plans"], strict=True):
        for key in ("rank", "probability", "discretization_error", "check", "class", "image"):
            assert ours[key] == theirs[key], key
        for key, value in ours["metric"].items():
            assert theirs["metric"][key] == value, key
    for key, value in doc["settings"].items():
        assert cli["settings"][key] == value, key


def test_plans_without_a_target_use_the_class_frame():
    bottles = pg.ShapeSet.from_aligned(pg.synthetic_class("bottle", n=4, rng=0))
    search = pg.PlanSearch(n_centers=10, mc_samples=0)
    result = pg.plan_grasps(
        bottles, gripper=pg.Gripper.parallel(), resolution=24, top=2, rng=0, search=search
    )
    plan = result.plans[0]
    np.testing.assert_array_equal(plan.contacts, plan.contact_point[0])
    assert "(class frame)" in repr(plan) and "check" not in repr(plan)
    d = plan.to_dict()
    assert "image" not in d and d["images"] == [] and d["check"]["probability"] is None
    json.dumps(result.to_dict(), allow_nan=False)
