"""PAC best-arm search (`planargrasp.planning.pac`): validity and savings on known values."""

import numpy as np
import pytest

from planargrasp.errors import InputError
from planargrasp.planning.pac import fixed_budget, search_arms

# 20 centers x 3 arms with known values: the best center (0.8), one within epsilon of it (0.75),
# four just outside (0.68), the rest poor (0.3); every center's other two arms 0.15 lower.
_BEST = np.array([0.8, 0.75] + [0.68] * 4 + [0.3] * 14)
_VALUES = _BEST[:, None] - np.array([0.0, 0.15, 0.15])
_EPS, _DELTA, _RUNS = 0.1, 0.1, 20


def _bernoulli_sampler(seed: int):
    """Per-shape values 0 or 1 (the worst case in [0, 1] for the bounds), arms of one center
    sharing the shape (one uniform per shape: correlated arms, as on a drawn shape)."""
    rng = np.random.default_rng(seed)

    def sample(idx: np.ndarray, n: int) -> np.ndarray:
        u = rng.random((idx.size, n, 1))
        return (u < _VALUES[idx][:, None, :]).astype(np.float64)

    return sample


def _runs(allocation: str):
    kw = dict(epsilon=_EPS, delta=_DELTA, allocation=allocation)
    return [search_arms(_bernoulli_sampler(s), *_VALUES.shape, **kw) for s in range(_RUNS)]


def test_lucb_is_epsilon_optimal_and_cheaper_than_uniform_with_the_same_rule():
    lucb, uniform = _runs("lucb"), _runs("uniform")
    for runs in (lucb, uniform):
        assert all(r.stopped for r in runs)
        good = [_VALUES[r.center, r.cell] >= _VALUES.max() - _EPS for r in runs]
        # The guarantee is P(good) >= 1 - delta. A search that stops after its first batch
        # is good in 72% of the runs here (200 seeds), so this fails it with probability 0.96.
        assert np.mean(good) >= 1 - _DELTA
        # On the event of valid bounds the returned arm's lower bound is below its value.
        assert np.mean([r.lower[r.center] <= _BEST[r.center] for r in runs]) >= 1 - _DELTA
    ratio = np.array([u.samples / a.samples for a, u in zip(lucb, uniform, strict=True)])
    # Uniform spends the round count of the hardest pair (0.8 vs 0.75, about 1300 shapes) at
    # all 20 centers; LUCB about as much at those two, a few hundred at the 0.68 ones and a few
    # batches at the poor 14: 4.4x to 14x over 20 seeds, median 6.6x. 2x fails an allocation
    # that samples every center, or that keeps sampling the poor ones.
    assert ratio.min() >= 2.0, ratio
    # LUCB also stays below the non-adaptive fixed budget.
    n_fixed = _VALUES.shape[0] * fixed_budget(_VALUES.size, _EPS, _DELTA)
    assert max(r.samples for r in lucb) < n_fixed


def test_fixed_budget_is_the_hoeffding_size():
    n_arms, eps, delta = 60 * 18, 0.1, 0.1
    n = fixed_budget(n_arms, eps, delta)

    def tail(m):  # union bound of the two-sided Hoeffding tails at eps / 2
        return 2 * n_arms * np.exp(-2 * m * (eps / 2) ** 2)

    assert tail(n) <= delta < tail(n - 1)


def test_budget_exhausted_is_reported_and_bad_allocation_is_an_error():
    r = search_arms(
        _bernoulli_sampler(0), *_VALUES.shape, epsilon=0.01, delta=_DELTA, max_shapes=64
    )
    assert not r.stopped and r.counts.max() <= 64 + 8
    assert r.samples == r.counts.sum()
    with pytest.raises(InputError, match="allocation"):
        search_arms(_bernoulli_sampler(0), 2, 2, epsilon=0.1, delta=0.1, allocation="greedy")
