"""reproduce(): files, results.json, claims (i)-(iv) on the real MPEG-7 bottles and keys."""

import json

import numpy as np
import pytest

from planargrasp.errors import InputError
from planargrasp.planning.maps import load_maps
from planargrasp.report.claims import DELTA, check_claims
from planargrasp.report.reproduce import DEFAULT_OFFSETS, reproduce

FIGURES = ["fig-classes.png", "fig-fit.png", "fig-integrated.png"] + [
    f"fig-{kind}-{name}.png"
    for kind in ("maps", "partners", "parallel")
    for name in ("bottle", "key")
]


def test_default_offsets():
    assert DEFAULT_OFFSETS.size == 21
    for c in (-1.0, -0.5, -0.2, -0.04, 0.0, 0.5, 1.0):
        assert np.isclose(DEFAULT_OFFSETS, c).any()


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic")
    calls = []
    results = reproduce(
        None,
        out=out,
        centers=[-0.2, 0.2],
        resolution=36,
        rng=3,
        progress=lambda stage, done, total: calls.append((stage, done, total)),
    )
    return out, results, calls


def test_reproduce_writes_the_report(synthetic):
    out, results, _ = synthetic
    for name in FIGURES + ["report.md", "results.json"]:
        assert (out / name).is_file(), name
    for name in FIGURES:
        assert (out / name).stat().st_size > 5000, name
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["claims"] == json.loads(json.dumps(results["claims"]))
    report = (out / "report.md").read_text()
    for name in FIGURES:
        assert f"]({name})" in report
    assert "| (iv)" in report and "DELTA" in report
    assert sorted(results["files"]) == sorted(p.name for p in out.iterdir())


def test_reproduce_results_structure(synthetic):
    _, results, _ = synthetic
    assert results["config"]["data"] == "synthetic" and results["config"]["seed"] == 3
    for name in ("bottle", "key"):
        res = results["classes"][name]
        # -0.5, 0 and 0.5 are always added to the requested centers.
        np.testing.assert_allclose(res["centers"], [-0.5, -0.2, 0.0, 0.2, 0.5])
        assert len(res["integrated"]) == len(res["parallel_best"]) == 5
        assert res["n_shapes"] == 20 and res["lambda1"] == pytest.approx(1.0, rel=1e-3)
        np.testing.assert_allclose(res["integrated"], res["integrated_noise_free"], atol=0.03)
        assert all(0 <= p <= 1 for p in res["parallel_best"])
        lo, hi = np.array(res["parallel_best_interval"]).T
        assert np.all(lo <= np.array(res["parallel_best"])) and np.all(hi >= lo)
    assert [c["id"] for c in results["claims"]] == ["i", "ii", "iii", "iv"]


def test_reproduce_maps_round_trip(synthetic):
    out, results, _ = synthetic
    ds = load_maps(out / "maps-key-independent.nc")
    assert ds["probability"].dims == ("center", "theta1", "theta2")
    assert ds.attrs["class_name"] == "key" and ds.attrs["resolution"] == 36
    assert ds.attrs["mu"] == 1.0 and ds.attrs["variance"] == 0.05
    np.testing.assert_allclose(
        ds["probability"].mean(dim=["theta1", "theta2"]), results["classes"]["key"]["integrated"]
    )
    par = load_maps(out / "maps-bottle-parallel.nc")
    assert par["probability"].dims == ("center", "theta1")
    np.testing.assert_allclose(
        par["probability"].max(dim="theta1"), results["classes"]["bottle"]["parallel_best"]
    )


def test_reproduce_progress(synthetic):
    _, _, calls = synthetic
    done = [d for _, d, _ in calls]
    assert done == list(range(1, len(calls) + 1))
    assert calls[-1][1] == calls[-1][2]  # ends at the total


def test_reproduce_validation(tmp_path):
    with pytest.raises(InputError, match="classes: expected at least one"):
        reproduce(None, out=tmp_path, classes=())
    with pytest.raises(InputError, match="centers: expected finite offsets"):
        reproduce(None, out=tmp_path, centers=[np.nan])


def fake(centers, integrated, *, along=0.2, across=0.99, best=(0.99, 0.99, 0.99), se=0.0):
    at = {
        key: {"best": b, "across": across, "along": along}
        for key, b in zip(("-0.5", "0", "0.5"), best, strict=True)
    }
    return {
        "centers": list(centers),
        "integrated": list(integrated),
        "parallel_at": at,
        "head_teeth_se": se,
        "parallel_best": list(best),
    }


def test_claim_thresholds():
    c = [-1.0, -0.5, 0.0, 0.5, 1.0]
    flat = fake(c, [0.0, 0.30, 0.30 + DELTA - 1e-3, 0.30, 1.0])  # outside |c| <= 0.5 ignored
    key = fake(c, [0.3, 0.30 + DELTA + 1e-3, 0.3, 0.30, 0.3], best=(0.9, 0.8, 0.8))
    claims = {x["id"]: x for x in check_claims({"bottle": flat, "key": key})}
    assert all(x["holds"] for x in claims.values())
    not_flat = fake(c, [0.3, 0.30, 0.30 + DELTA + 1e-3, 0.30, 0.3], along=0.51)
    weak = fake(c, [0.3, 0.30 + DELTA + 1e-3, 0.3, 0.30, 0.3], best=(0.99, 0.99, 0.99), se=0.03)
    claims = {x["id"]: x for x in check_claims({"bottle": not_flat, "key": weak})}
    assert not any(x["holds"] for x in claims.values())
    assert [x["id"] for x in check_claims({"key": key})] == ["ii", "iv"]


@pytest.mark.slow
def test_reproduce_mpeg7_claims(mpeg7_dir, tmp_path):
    # The claims' centers and the span of (i); the full default set is run for docs/.
    results = reproduce(mpeg7_dir, out=tmp_path, centers=[-0.25, 0.25], netcdf=False)
    claims = {c["id"]: c for c in results["claims"]}
    for cid in ("i", "ii", "iii", "iv"):
        assert claims[cid]["holds"], claims[cid]
    bottle, key = results["classes"]["bottle"], results["classes"]["key"]
    assert bottle["n_shapes"] == key["n_shapes"] == 20
    # (i) flat bottle; (ii) key head > teeth; (iii) bottle across ~1, along low; (iv) key < 1.
    assert claims["i"]["measured"]["spread"] < DELTA
    assert claims["ii"]["measured"]["difference"] > DELTA
    assert claims["iii"]["measured"]["across"] >= 0.95 > 0.5 >= claims["iii"]["measured"]["along"]
    assert claims["iv"]["measured"]["best_center_of_mass"] < 0.99
    assert claims["iv"]["measured"]["best_head"] > claims["iv"]["measured"]["best_center_of_mass"]
    assert not list(tmp_path.glob("*.nc"))
