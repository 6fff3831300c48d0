"""``plan --gripper independent,parallel`` (issue 24): both grippers' plans from one pass over the
lattice, each reported as its own ``plan --gripper KIND`` run reports it."""

from __future__ import annotations

import csv
import json
from importlib import resources

import pytest

from planargrasp.cli.main import main
from planargrasp.estimators.multicenter import center_maps_pair
from planargrasp.planning import planner
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "36", "--top", "2", "--n-centers", "20", "--check-samples", "20"]
FAST += ["--seed", "0"]
BOTH = ["--gripper", "independent,parallel"]


@pytest.fixture(scope="module")
def keys(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    folder = tmp_path_factory.mktemp("keys")
    return [str(p) for p in write_class(folder, "key", n=4, rng=2, size=128)]


@pytest.fixture(scope="module")
def schema() -> dict:
    text = resources.files("planargrasp.planning").joinpath("plan.schema.json").read_text()
    return json.loads(text)


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys, *argv):
    code, out, err = _run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out, parse_constant=pytest.fail)  # strict: no NaN or Infinity


def _without_origin(doc: dict) -> dict:
    """The document less ``gripper_from`` (the option as typed)."""
    return {**doc, "settings": {k: v for k, v in doc["settings"].items() if k != "gripper_from"}}


def test_json_holds_each_grippers_own_document_from_one_pass(keys, schema, capsys, monkeypatch):
    jsonschema = pytest.importorskip("jsonschema")
    single = [
        _json(capsys, "plan", *keys, *FAST, "--gripper", g) for g in ("parallel", "independent")
    ]
    calls = []

    def pair(*args, **kwargs):
        calls.append(1)
        return center_maps_pair(*args, **kwargs)

    monkeypatch.setattr(planner, "center_maps_pair", pair)
    doc = _json(capsys, "plan", *keys, *FAST, "--gripper", "parallel,independent")
    assert len(calls) == 1  # the lattice's maps of both grippers: one pass
    jsonschema.validate(doc, schema)
    assert sorted(doc) == ["grippers", "schema_version"] and doc["schema_version"] == 2
    assert [d["settings"]["gripper"] for d in doc["grippers"]] == ["parallel", "independent"]
    for got, ref in zip(doc["grippers"], single, strict=True):
        jsonschema.validate(got, schema)  # each is a document of its own
        assert got["plans"] and _without_origin(got) == _without_origin(ref)
        assert got["settings"]["gripper_from"] == "--gripper parallel,independent"
        assert ref["settings"]["gripper_from"] == f"--gripper {ref['settings']['gripper']}"
    broken = json.loads(json.dumps(doc))
    del broken["grippers"][1]["plans"][0]["pose"]
    with pytest.raises(jsonschema.ValidationError, match="'pose' is a required property"):
        jsonschema.validate(broken, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"schema_version": 2, "grippers": doc["grippers"][:1]}, schema)


def test_text_is_one_block_per_gripper_as_its_own_run(keys, capsys):
    code, out, err = _run(capsys, "plan", *keys, *FAST, *BOTH)
    assert code == 0, err
    blocks = out.split("\n\n")
    assert len(blocks) == 2
    for block, kind in zip(blocks, ("independent", "parallel"), strict=True):
        assert block.startswith(f"best grasps ({kind}, ")
        code, own, _ = _run(capsys, "plan", *keys, *FAST, "--gripper", kind)
        assert code == 0 and block.strip() == own.strip()


def test_csv_has_each_grippers_rows_behind_a_gripper_column(keys, tmp_path, capsys):
    both, single = tmp_path / "both.csv", tmp_path / "one.csv"
    assert _run(capsys, "plan", *keys, *FAST, *BOTH, "--csv", both)[0] == 0
    with both.open(newline="") as f:
        rows = list(csv.reader(f))
    own = {}
    for kind in ("independent", "parallel"):
        assert _run(capsys, "plan", *keys, *FAST, "--gripper", kind, "--csv", single)[0] == 0
        with single.open(newline="") as f:
            own[kind] = list(csv.reader(f))
        assert own[kind][0][0] == "rank"  # one gripper: the columns as ever
    assert rows[0] == ["gripper", *own["independent"][0]]
    assert [r[0] for r in rows[1:]] == ["independent"] * 2 + ["parallel"] * 2
    assert [r[1:] for r in rows[1:]] == own["independent"][1:] + own["parallel"][1:]


def test_fingertips_plan_both_by_separate_passes(keys, capsys):
    tips = ["--finger-radius", "2"]
    doc = _json(capsys, "plan", *keys, *FAST, *BOTH, *tips)
    for got, kind in zip(doc["grippers"], ("independent", "parallel"), strict=True):
        ref = _json(capsys, "plan", *keys, *FAST, "--gripper", kind, *tips)
        assert got["settings"]["finger_radius"] == 2.0
        assert _without_origin(got) == _without_origin(ref)


@pytest.mark.parametrize(
    ("option", "value"), [("--out", "w.nc"), ("--plot", "p.png"), ("--html", "v.html")]
)
def test_one_gripper_outputs_are_refused_before_any_work(keys, tmp_path, capsys, option, value):
    argv = ["plan", *keys, *FAST, *BOTH, option, tmp_path / value, "--csv", tmp_path / "p.csv"]
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == "" and "Traceback" not in err
    assert err.startswith(f"planargrasp: error: {option}: expected one gripper with {option}")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "value", ["independent,robotiq-2f-85", "independent,gripper", "", "robotiq-2f-85,franka-hand"]
)
def test_a_list_takes_kinds_only(keys, capsys, value):
    code, out, err = _run(capsys, "plan", *keys, *FAST, "--gripper", value)
    assert code == 2 and out == "" and "Traceback" not in err
    assert "--gripper" in err and "a preset stands alone" in err


def test_a_gripper_file_stays_single(keys, tmp_path, capsys):
    path = tmp_path / "jaw.toml"
    path.write_text('kind = "parallel"\nvariance = 0.05\n')
    code, _, err = _run(capsys, "plan", *keys, *FAST, *BOTH, "--gripper-file", path)
    assert code == 2 and "give --gripper or --gripper-file, not both" in err
