"""Coverage of the 95% intervals under two-stage sampling (shapes drawn, then noise per shape).

For each shape model, ``RUNS`` seeded estimates at three plans are compared with a reference
value from many more shapes (an independent seed, standard error about 1/20 of a run's). The
fraction of runs whose interval covers the reference must be within 2 binomial standard errors
of 0.95 at each plan. The shapes are small splines (ellipses with 8 control points) and one
estimate call does all three plans, so each model costs a few seconds.
"""

import numpy as np
import pytest

from planargrasp.estimators.grid import estimate_grid
from planargrasp.estimators.mc import estimate_mc
from planargrasp.estimators.result import wilson_interval
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.affine_space import AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel
from planargrasp.uncertainty.shapes import ShapeSet

RUNS = 200
LEVEL = 0.95
BAND = 2 * np.sqrt(LEVEL * (1 - LEVEL) / RUNS)
CENTER = [0.4, 0.3]  # off the centroid: the shape's variation moves the contacts
THETA1 = np.array([0.0, np.pi / 6, np.pi / 2])
THETA2 = np.array([4 * np.pi / 3, np.pi, 7 * np.pi / 6])  # P between about 0.4 and 0.8
N_SHAPES, N_SAMPLES = 10, 40


def ellipse(a: float = 1.5, rot: float = 0.0, bump: float = 0.0) -> ClosedBSpline:
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    r = 1 + bump * np.cos(3 * t)
    c, s = np.cos(rot), np.sin(rot)
    points = np.c_[a * r * np.cos(t), r * np.sin(t)] @ np.array([[c, -s], [s, c]]).T
    return fit_closed_spline(points, n_ctrl=8)[0]


def a_class(n: int = 40) -> list[ClosedBSpline]:
    rng = np.random.default_rng(0)
    return [
        ellipse(rng.uniform(1.2, 1.8), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.1))
        for _ in range(n)
    ]


def models() -> dict[str, object]:
    base = ellipse()
    cov = np.diag([0.02**2, 0.02**2, *[0.1**2] * 4, 0.0, 0.0])
    keypoints = base.evaluate(np.linspace(0, base.period, 6, endpoint=False))
    return {
        "affine": AffineShapeSpace(base, cov=cov),
        "matching": MatchingErrorModel(base, keypoints, 0.05),
        "pca": PCAShapeModel.fit(a_class(), n_ctrl=8),
        "finite class sampled": ShapeSet(a_class()),
    }


MODELS = models()


def assert_covers(lower: np.ndarray, upper: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Coverage per plan of ``(RUNS, plans)`` intervals, asserted within the band."""
    covered = np.mean((lower <= reference) & (reference <= upper), axis=0)
    assert np.all(np.abs(covered - LEVEL) <= BAND), (covered, reference)
    return covered


@pytest.mark.parametrize("name", list(MODELS))
def test_monte_carlo_intervals_cover_under_two_stage_sampling(name):
    model = MODELS[name]
    if isinstance(model, ShapeSet):  # the whole class, enumerated: exact over the shapes
        ref = estimate_mc(model, CENTER, THETA1, THETA2, n_samples=20_000, rng=10**6)
    else:
        ref = estimate_mc(
            model, CENTER, THETA1, THETA2, n_shapes=4000, n_samples=N_SAMPLES, rng=10**6
        )
    runs = [
        estimate_mc(model, CENTER, THETA1, THETA2, n_shapes=N_SHAPES, n_samples=N_SAMPLES, rng=s)
        for s in range(RUNS)
    ]
    assert {r.interval for r in runs} == {"cluster-t"}
    lower = np.stack([r.lower for r in runs])
    upper = np.stack([r.upper for r in runs])
    assert_covers(lower, upper, ref.probability)
    # The pooled Wilson interval (all draws as independent) is too narrow here.
    p = np.stack([r.probability for r in runs])
    n = N_SHAPES * N_SAMPLES
    w_lo, w_hi = wilson_interval(p * n, n)
    naive = np.mean((w_lo <= ref.probability) & (ref.probability <= w_hi), axis=0)
    assert np.min(naive) < LEVEL - 2 * BAND, naive


@pytest.mark.parametrize("n_shapes", [10, 20])
def test_grid_intervals_cover_for_sampled_shapes(n_shapes):
    model = MODELS["affine"]
    kw = dict(resolution=36)
    ref = estimate_grid(model, CENTER, THETA1, THETA2, n_shapes=4000, rng=10**6, **kw)
    runs = [
        estimate_grid(model, CENTER, THETA1, THETA2, n_shapes=n_shapes, rng=s, **kw)
        for s in range(RUNS)
    ]
    assert {r.interval for r in runs} == {"cluster-t"}
    lower = np.stack([r.lower for r in runs])
    upper = np.stack([r.upper for r in runs])
    assert_covers(lower, upper, ref.probability)


def test_edge_cases_of_the_two_stage_intervals():
    model, one = MODELS["affine"], ellipse()
    est = estimate_mc(model, CENTER, THETA1, THETA2, n_shapes=1, n_samples=50, rng=0)
    assert est.interval == "cluster-t" and np.all(est.upper - est.lower > 0.5)
    # One spline drawn repeatedly is not a spread of shapes: the Wilson interval as before.
    est = estimate_mc(one, CENTER, THETA1, THETA2, n_shapes=5, n_samples=50, rng=0)
    ref = estimate_mc(one, CENTER, THETA1, THETA2, n_samples=250, rng=0)
    assert est.interval == ref.interval == "wilson"
    grid = estimate_grid(model, CENTER, THETA1, THETA2, n_shapes=1, rng=0, resolution=36)
    assert np.all(np.isfinite(grid.std_error)) and np.all(grid.upper - grid.lower > 0.5)
    exact = estimate_grid(ShapeSet(a_class(3)), CENTER, THETA1, THETA2, resolution=36)
    assert exact.interval == "exact" and np.all(exact.lower == exact.upper)
