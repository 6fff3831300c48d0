"""Tests for planargrasp.grasp.closure: analytic cases, NaN handling, validation and axioms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from planargrasp.errors import InputError
from planargrasp.grasp.closure import closure_margin, force_closure

MUS = [0.1, 0.5, 1.0, 2.0, 10.0]
EDGE = 1e-7  # cases this close to the closure boundary (in margin or angle) are not judged


def unit(angle: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


# --- literal cases -------------------------------------------------------------------------------


def test_antipodal_contacts_close_and_margin_is_mu():
    assert force_closure([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5)
    assert closure_margin([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5) == 0.5


def test_segment_on_cone_edge_closes():
    # d = (1, 1) at 45 degrees from n1 = (1, 0): on the edge of the cone for mu = 1.
    assert force_closure([0, 0], [1, 0], [1, 1], [-1, -1], mu=1.0)
    assert not force_closure([0, 0], [1, 0], [1, 1.001], [-1, -1], mu=1.0)


def test_non_unit_normals_are_normalized():
    assert force_closure([0, 0], [5, 0], [2, 1], [-0.1, -0.05], mu=0.6)
    assert not force_closure([0, 0], [5, 0], [2, 1], [-0.1, -0.05], mu=0.4)


def test_coincident_contacts_do_not_close():
    assert not force_closure([1, 2], [1, 0], [1, 2], [-1, 0], mu=10.0)
    assert np.isnan(closure_margin([1, 2], [1, 0], [1, 2], [-1, 0], mu=10.0))


# --- circle --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mu", MUS)
def test_circle_closes_iff_separation_exceeds_pi_minus_twice_friction_angle(mu):
    radius, center = 2.5, np.array([0.3, -1.2])
    a = np.linspace(0, 2 * np.pi, 240, endpoint=False)[:, None]
    b = np.linspace(0, 2 * np.pi, 241, endpoint=False)[None, :]
    p1, p2 = center + radius * unit(a), center + radius * unit(b)
    n1, n2 = -unit(a), -unit(b)
    separation = np.abs(wrap(a - b))
    threshold = np.pi - 2 * np.arctan(mu)
    judged = np.abs(separation - threshold) > EDGE
    expected = separation > threshold
    closes = force_closure(p1, n1, p2, n2, mu=mu)
    assert closes.shape == (240, 241)
    assert judged.mean() > 0.99
    np.testing.assert_array_equal(closes[judged], expected[judged])
    # Scaled normals give the same answer; the margin's sign agrees.
    np.testing.assert_array_equal(
        force_closure(p1, 3 * n1, p2, 0.2 * n2, mu=mu)[judged], expected[judged]
    )
    margin = closure_margin(p1, n1, p2, n2, mu=mu)
    np.testing.assert_array_equal((margin > 0)[judged], expected[judged])


@pytest.mark.parametrize("mu", MUS)
def test_circle_with_outward_normals_never_closes(mu):
    a = np.linspace(0, 2 * np.pi, 120, endpoint=False)[:, None]
    b = np.linspace(0, 2 * np.pi, 121, endpoint=False)[None, :]
    p1, p2, n1, n2 = unit(a), unit(b), unit(a), unit(b)  # outward normals
    assert not force_closure(p1, n1, p2, n2, mu=mu).any()
    assert not force_closure(p1, -n1, p2, n2, mu=mu).any()
    assert not force_closure(p1, n1, p2, -n2, mu=mu).any()
    # A test that takes |n . d| would accept the wide pairs: the sign is what rejects them.
    d = p2 - p1
    t1 = np.stack([n1[..., 1], -n1[..., 0]], axis=-1)
    absolute = mu * np.abs(np.sum(n1 * d, axis=-1)) >= np.abs(np.sum(t1 * d, axis=-1))
    assert absolute.any()


# --- rectangle and square ------------------------------------------------------------------------


@pytest.mark.parametrize("mu", MUS)
def test_rectangle_opposite_faces_close_iff_segment_within_friction_angle(mu):
    x0, y0, width, height = -1.0, 0.5, 3.0, 2.0
    s = np.linspace(0, 1, 61)
    # bottom (inward normal +y) against top (inward normal -y)
    x1, x2 = (x0 + width * s)[:, None], (x0 + width * s)[None, :]
    p1 = np.stack(np.broadcast_arrays(x1, y0), axis=-1)
    p2 = np.stack(np.broadcast_arrays(x2, y0 + height), axis=-1)
    angle = np.arctan2(np.abs(x2 - x1), height)  # between the segment and the face normal
    judged = np.abs(angle - np.arctan(mu)) > EDGE
    closes = force_closure(p1, [0, 1], p2, [0, -1], mu=mu)
    np.testing.assert_array_equal(closes[judged], (angle <= np.arctan(mu))[judged])
    # left (inward normal +x) against right (inward normal -x)
    y1, y2 = (y0 + height * s)[:, None], (y0 + height * s)[None, :]
    p1 = np.stack(np.broadcast_arrays(x0, y1), axis=-1)
    p2 = np.stack(np.broadcast_arrays(x0 + width, y2), axis=-1)
    angle = np.arctan2(np.abs(y2 - y1), width)
    judged = np.abs(angle - np.arctan(mu)) > EDGE
    closes = force_closure(p1, [1, 0], p2, [-1, 0], mu=mu)
    np.testing.assert_array_equal(closes[judged], (angle <= np.arctan(mu))[judged])


def square_adjacent(mu: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts (x1, 0) on the bottom and (0, y2) on the left face of the unit square."""
    s = np.linspace(0, 1, 101)
    x1, y2 = s[:, None], s[None, :]
    p1 = np.stack(np.broadcast_arrays(x1, 0.0), axis=-1)
    p2 = np.stack(np.broadcast_arrays(0.0, y2), axis=-1)
    return force_closure(p1, [0, 1], p2, [1, 0], mu=mu), x1, y2


@pytest.mark.parametrize("mu", [0.1, 0.5, 0.9, 0.999])
def test_square_adjacent_faces_never_close_below_unit_friction(mu):
    # Cone 1 needs y2 >= x1 / mu and cone 2 needs y2 <= mu x1: both only if mu >= 1.
    closes, _, _ = square_adjacent(mu)
    assert not closes.any()


def test_square_adjacent_faces_close_only_on_the_diagonal_at_unit_friction():
    closes, x1, y2 = square_adjacent(1.0)
    np.testing.assert_array_equal(closes, np.broadcast_to((x1 == y2) & (x1 > 0), closes.shape))


@pytest.mark.parametrize("mu", [1.5, 3.0])
def test_square_adjacent_faces_close_in_the_wedge_above_unit_friction(mu):
    closes, x1, y2 = square_adjacent(mu)
    expected = (y2 >= x1 / mu) & (y2 <= mu * x1) & (x1 > 0)
    judged = (np.abs(y2 - x1 / mu) > EDGE) & (np.abs(y2 - mu * x1) > EDGE)
    np.testing.assert_array_equal(closes[judged], np.broadcast_to(expected, closes.shape)[judged])
    assert closes.any()


# --- missing data and validation -----------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("position", range(8))
def test_non_finite_inputs_do_not_close(bad, position):
    values = np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    assert force_closure(*values, mu=1.0)
    values.flat[position] = bad
    assert not force_closure(*values, mu=1.0)
    assert np.isnan(closure_margin(*values, mu=1.0))


def test_zero_normal_does_not_close():
    assert not force_closure([-1, 0], [0, 0], [1, 0], [-1, 0], mu=1.0)


def test_nan_rows_only_affect_their_own_entries():
    p2 = np.array([[1.0, 0.0], [np.nan, np.nan], [1.0, 0.1]])
    np.testing.assert_array_equal(
        force_closure([-1, 0], [1, 0], p2, [-1, 0], mu=1.0), [True, False, True]
    )


def test_mu_broadcasts_with_the_batch():
    closes = force_closure([0, 0], [1, 0], [[1, 0.3]], [-1, 0], mu=[0.1, 0.29, 0.31, 1.0])
    np.testing.assert_array_equal(closes, [False, False, True, True])


@pytest.mark.parametrize("mu", [0.0, -1.0, np.nan, np.inf, [1.0, 0.0]])
def test_invalid_mu_is_rejected(mu):
    with pytest.raises(InputError, match=r"^mu: expected finite friction coefficients > 0"):
        force_closure([0, 0], [1, 0], [1, 0], [-1, 0], mu=mu)


@pytest.mark.parametrize("name", ["p1", "n1", "p2", "n2"])
@pytest.mark.parametrize("bad", [1.0, [1.0, 2.0, 3.0], np.zeros((2, 3))])
def test_arrays_must_end_in_two(name, bad):
    args = {"p1": [0, 0], "n1": [1, 0], "p2": [1, 0], "n2": [-1, 0]} | {name: bad}
    with pytest.raises(InputError, match=rf"^{name}: expected an array of shape \(\.\.\., 2\)"):
        force_closure(**args, mu=1.0)


def test_shapes_must_broadcast():
    with pytest.raises(InputError, match="mutually broadcastable"):
        force_closure(np.zeros((3, 2)), [1, 0], np.ones((4, 2)), [-1, 0], mu=1.0)
    with pytest.raises(InputError, match="mutually broadcastable"):
        force_closure(np.zeros((3, 2)), [1, 0], np.ones((3, 2)), [-1, 0], mu=[1.0, 2.0])


# --- properties ----------------------------------------------------------------------------------


def grasps(seed: int, size: int) -> tuple[np.ndarray, ...]:
    """Random contact pairs whose normals point roughly along the segment: both outcomes occur."""
    rng = np.random.default_rng(seed)
    p1, p2 = rng.normal(size=(2, size, 2))
    n1 = p2 - p1 + rng.normal(scale=0.7, size=(size, 2))
    n2 = p1 - p2 + rng.normal(scale=0.7, size=(size, 2))
    return p1, n1, p2, n2


seeds = st.integers(0, 2**32 - 1)
mus = st.floats(0.05, 20.0)


@settings(deadline=None, max_examples=60)
@given(
    shapes=hnp.mutually_broadcastable_shapes(
        signature="(2),(2),(2),(2),()->()", max_dims=4, max_side=3
    ),
    seed=seeds,
)
def test_broadcasts_like_elementwise_calls(shapes, seed):
    rng = np.random.default_rng(seed)
    *vector_shapes, mu_shape = shapes.input_shapes
    p1, n1, p2, n2 = (rng.normal(size=shape) for shape in vector_shapes)
    mu = rng.uniform(0.1, 3.0, size=mu_shape)
    closes = force_closure(p1, n1, p2, n2, mu=mu)
    margin = closure_margin(p1, n1, p2, n2, mu=mu)
    assert closes.shape == margin.shape == shapes.result_shape
    assert closes.dtype == np.bool_
    batch = shapes.result_shape
    full = [np.broadcast_to(a, (*batch, 2)) for a in (p1, n1, p2, n2)]
    mu_full = np.broadcast_to(mu, batch)
    for index in np.ndindex(batch):
        args = [a[index] for a in full]
        assert closes[index] == force_closure(*args, mu=mu_full[index])
        assert margin[index] == closure_margin(*args, mu=mu_full[index])


@settings(deadline=None)
@given(
    seed=seeds,
    mu=mus,
    angle=st.floats(-np.pi, np.pi),
    shift=st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    log_scale=st.floats(-6, 6),
)
def test_invariant_under_rotation_translation_and_scaling(seed, mu, angle, shift, log_scale):
    p1, n1, p2, n2 = grasps(seed, 64)
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s], [s, c]])
    scale = np.exp(log_scale)

    def move(p: np.ndarray) -> np.ndarray:
        return scale * p @ rotation.T + np.asarray(shift)

    before = closure_margin(p1, n1, p2, n2, mu=mu)
    after = closure_margin(move(p1), n1 @ rotation.T, move(p2), n2 @ rotation.T, mu=mu)
    np.testing.assert_allclose(after, before, atol=1e-6 * (1 + mu))
    judged = np.abs(before) > 1e-5 * (1 + mu)
    closes = force_closure(move(p1), n1 @ rotation.T, move(p2), n2 @ rotation.T, mu=mu)
    np.testing.assert_array_equal(closes[judged], (before > 0)[judged])


@given(seed=seeds, mu=mus)
def test_symmetric_under_swapping_the_contacts(seed, mu):
    p1, n1, p2, n2 = grasps(seed, 64)
    np.testing.assert_array_equal(
        force_closure(p1, n1, p2, n2, mu=mu), force_closure(p2, n2, p1, n1, mu=mu)
    )
    np.testing.assert_array_equal(
        closure_margin(p1, n1, p2, n2, mu=mu), closure_margin(p2, n2, p1, n1, mu=mu)
    )


@given(seed=seeds, mu1=mus, mu2=mus)
def test_monotone_non_decreasing_in_mu(seed, mu1, mu2):
    low, high = sorted((mu1, mu2))
    p1, n1, p2, n2 = grasps(seed, 64)
    weak = force_closure(p1, n1, p2, n2, mu=low)
    strong = force_closure(p1, n1, p2, n2, mu=high)
    assert not np.any(weak & ~strong)


@given(seed=seeds, mu=mus)
def test_flipping_a_normal_outward_breaks_closure(seed, mu):
    p1, n1, p2, n2 = grasps(seed, 64)
    closes = force_closure(p1, n1, p2, n2, mu=mu)
    assert not np.any(closes & force_closure(p1, -n1, p2, n2, mu=mu))
    assert not np.any(closes & force_closure(p1, n1, p2, -n2, mu=mu))


@given(seed=seeds, mu=mus)
def test_margin_sign_agrees_with_closure(seed, mu):
    p1, n1, p2, n2 = grasps(seed, 64)
    margin = closure_margin(p1, n1, p2, n2, mu=mu)
    closes = force_closure(p1, n1, p2, n2, mu=mu)
    judged = np.abs(margin) > 1e-12
    np.testing.assert_array_equal(closes[judged], (margin > 0)[judged])


def test_force_closure_unit_equals_force_closure_on_unit_normals():
    rng = np.random.default_rng(5)
    n = 20_000
    p1, p2 = rng.normal(size=(2, n, 2))
    a1, a2 = rng.uniform(0, 2 * np.pi, size=(2, n))
    n1 = np.stack([np.cos(a1), np.sin(a1)], -1)
    n2 = np.stack([np.cos(a2), np.sin(a2)], -1)
    p1[::97] = np.nan  # missed fingers
    p2[::89] = p1[::89]  # coincident contacts
    from planargrasp.grasp.closure import force_closure_unit

    for mu in (0.3, 1.0, 2.5):
        fast = force_closure_unit(p1, n1, p2, n2, mu)
        ref = force_closure(p1, n1, p2, n2, mu=mu)
        # Identical but for pairs on the cone edge to rounding (normalization in the checked
        # version): none expected in random data.
        assert np.count_nonzero(fast != ref) == 0
        assert 50 < np.count_nonzero(fast) < n // 2
