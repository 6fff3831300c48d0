"""Tests for planargrasp.grasp.friction: critical friction against bisection, laws, parser."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from planargrasp.errors import InputError
from planargrasp.grasp.closure import force_closure
from planargrasp.grasp.friction import (
    LogNormal,
    PointMass,
    Tabulated,
    TruncatedNormal,
    Uniform,
    critical_friction,
    critical_friction_unit,
    parse_friction,
)


def _random_pairs(n, rng):
    rng = np.random.default_rng(rng)
    p1 = rng.normal(size=(n, 2))
    p2 = rng.normal(size=(n, 2))
    d = p2 - p1
    ang = np.arctan2(d[:, 1], d[:, 0])
    # Normals near the segment (finite mu*) and anywhere (many inf), with random lengths.
    phi = np.where(rng.random((n, 2)) < 0.7, rng.normal(0, 0.7, (n, 2)), rng.uniform(-4, 4, (n, 2)))
    scale = rng.uniform(0.2, 3.0, (n, 2))
    n1 = scale[:, :1] * np.c_[np.cos(ang + phi[:, 0]), np.sin(ang + phi[:, 0])]
    n2 = -scale[:, 1:] * np.c_[np.cos(ang + phi[:, 1]), np.sin(ang + phi[:, 1])]
    return p1, n1, p2, n2


@pytest.mark.slow
def test_critical_friction_agrees_with_bisection_on_a_million_pairs():
    """Bisection of ``force_closure`` in log(mu) on [1e-8, 1e8]: 48 steps pin mu* to a relative
    1e-10; pairs closing at no mu in range are inf. mu* must lie in the final bracket."""
    p1, n1, p2, n2 = _random_pairs(1_000_000, 0)
    mu_star = critical_friction(p1, n1, p2, n2)
    lo, hi = np.full(len(p1), np.log(1e-8)), np.full(len(p1), np.log(1e8))
    never = ~force_closure(p1, n1, p2, n2, mu=1e8)
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        closes = force_closure(p1, n1, p2, n2, mu=np.exp(mid))
        hi = np.where(closes, mid, hi)
        lo = np.where(closes, lo, mid)
    assert np.all(np.isinf(mu_star[never]))
    finite = ~never
    assert 0.3 < finite.mean() < 0.8 and np.isinf(mu_star).mean() > 0.2
    rel = 1e-9
    m = mu_star[finite]
    assert np.all(m >= np.exp(lo[finite]) * (1 - rel)) and np.all(
        m <= np.exp(hi[finite]) * (1 + rel)
    )
    # The boundary convention: closure at mu iff mu >= mu* (slightly above / below).
    assert np.all(force_closure(p1[finite], n1[finite], p2[finite], n2[finite], mu=m * (1 + 1e-12)))
    assert not np.any(
        force_closure(p1[finite], n1[finite], p2[finite], n2[finite], mu=m * (1 - 1e-9))
    )


def test_unit_variant_matches():
    p1, n1, p2, n2 = _random_pairs(1000, 1)
    n1 = n1 / np.linalg.norm(n1, axis=-1, keepdims=True)
    n2 = n2 / np.linalg.norm(n2, axis=-1, keepdims=True)
    a, b = critical_friction(p1, n1, p2, n2), critical_friction_unit(p1, n1, p2, n2)
    np.testing.assert_allclose(a, b, rtol=1e-13)  # inf matches inf


@pytest.mark.parametrize(
    ("p1", "n1", "p2", "n2", "expected"),
    [
        ([-1, 0], [1, 0], [1, 0], [-1, 0], 0.0),  # exactly antipodal
        ([-1, 0], [2, 0], [1, 0], [-0.5, 0], 0.0),  # antipodal, normals of any length
        ([-1, 0], [-1, 0], [1, 0], [1, 0], np.inf),  # outward normals
        ([-1, 0], [1, 0], [1, 0], [1, 0], np.inf),  # parallel normals, same direction
        ([0, 0], [0, 1], [1, 0], [0, 1], np.inf),  # parallel normals, segment along the tangent
        ([0, 0], [1, 0], [0, 0], [-1, 0], np.inf),  # coincident contacts
        ([0, 0], [1, 0], [np.nan, 0], [-1, 0], np.inf),  # a missed finger
        ([0, 0], [0, 0], [1, 0], [-1, 0], np.inf),  # zero normal
        ([-1, 0], [1, 0], [0, 1], [0, -1], 1.0),  # 45 degrees at both contacts
        ([0, 0], [0, 1], [np.sqrt(3), 1], [-np.sqrt(3) / 2, -0.5], np.sqrt(3)),  # 60 / 0 degrees
    ],
)
def test_edge_cases(p1, n1, p2, n2, expected):
    got = float(critical_friction(p1, n1, p2, n2))
    assert (
        got == pytest.approx(expected, rel=1e-12, abs=1e-15)
        if np.isfinite(expected)
        else got == expected
    )
    if np.isfinite(expected) and expected > 0:
        assert force_closure(p1, n1, p2, n2, mu=expected * (1 + 1e-12))
        assert not force_closure(p1, n1, p2, n2, mu=expected * (1 - 1e-9))
    if expected == 0:
        assert force_closure(p1, n1, p2, n2, mu=1e-12)
    if np.isinf(expected):
        assert not force_closure(p1, n1, p2, n2, mu=1e12)


def test_circle_closed_form():
    # Circle: chord at separation Delta makes angle (pi - Delta) / 2 with the inward radius.
    a = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    b = a + 2.0
    p1, p2 = np.c_[np.cos(a), np.sin(a)], np.c_[np.cos(b), np.sin(b)]
    np.testing.assert_allclose(
        critical_friction(p1, -p1, p2, -p2), np.tan((np.pi - 2.0) / 2), rtol=1e-12
    )


def test_rigid_motion_and_scale_invariance():
    p1, n1, p2, n2 = _random_pairs(2000, 2)
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s], [s, c]])
    moved = [3.5 * (p1 @ rot.T) + [2, -1], n1 @ rot.T, 3.5 * (p2 @ rot.T) + [2, -1], n2 @ rot.T]
    a, b = critical_friction(p1, n1, p2, n2), critical_friction(*moved)
    assert np.array_equal(np.isinf(a), np.isinf(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-9)
    # Finger swap symmetry, exactly.
    np.testing.assert_array_equal(critical_friction(p2, n2, p1, n1), a)


def test_bad_inputs_raise():
    with pytest.raises(InputError, match="shape"):
        critical_friction([0, 0, 0], [1, 0], [1, 0], [-1, 0])
    with pytest.raises(InputError, match="broadcast"):
        critical_friction(np.zeros((3, 2)), [1, 0], np.ones((4, 2)), [-1, 0])


# --- laws ----------------------------------------------------------------------------------------

LAWS = [
    TruncatedNormal(0.5, 0.1),
    TruncatedNormal(0.1, 0.2),  # heavily truncated
    Uniform(0.3, 0.9),
    LogNormal(0.6, 0.4),
    Tabulated(np.array([0.1, 0.5, 1.5]), np.array([0.0, 0.8, 1.0])),
]


@pytest.mark.parametrize("law", LAWS, ids=lambda law: law.spec)
def test_law_survival_matches_its_samples(law):
    """KS test of the draws against ``1 - S`` (alpha 1e-3), survival limits and monotonicity."""
    draws = law.sample(20_000, rng=3)
    assert np.all(draws > 0)
    result = stats.kstest(draws, lambda x: 1.0 - law.survival(x))
    assert result.pvalue > 1e-3
    x = np.linspace(0, 5, 1001)
    s = law.survival(x)
    assert np.all(np.diff(s) <= 1e-15) and s[0] == pytest.approx(1.0) and law.survival(np.inf) == 0
    assert law.survival(np.nan) == 0


def test_truncated_normal_is_dexnets():
    law = parse_friction("normal:0.5,0.1")
    expected = stats.truncnorm(-5, np.inf, loc=0.5, scale=0.1)
    x = np.linspace(0, 1.2, 50)
    np.testing.assert_allclose(law.survival(x), expected.sf(x), atol=1e-12)


def test_point_mass_survival_is_the_closure_convention():
    law = PointMass(0.8)
    np.testing.assert_array_equal(law.survival([0.0, 0.8, 0.8000001, np.inf]), [1, 1, 0, 0])
    assert law.is_point_mass and np.all(law.sample(5, rng=0) == 0.8)


@pytest.mark.parametrize(
    ("text", "law"),
    [
        ("normal:0.5,0.1", TruncatedNormal(0.5, 0.1)),
        ("uniform:0.3,0.9", Uniform(0.3, 0.9)),
        ("lognormal:0.6,0.4", LogNormal(0.6, 0.4)),
        ("fixed:1.0", PointMass(1.0)),
        ("0.7", PointMass(0.7)),
        (" Normal : 0.5 , 0.1 ", TruncatedNormal(0.5, 0.1)),
    ],
)
def test_parser(text, law):
    parsed = parse_friction(text)
    assert parsed == law
    assert parse_friction(parsed.spec) == law  # the recorded spec round-trips


def test_parser_table_round_trip():
    law = parse_friction("table:0.1:0,0.5:0.8,1.5:1")
    assert isinstance(law, Tabulated)
    np.testing.assert_allclose(parse_friction(law.spec).cdf, law.cdf)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("gauss:0.5,0.1", "expected one of"),
        ("normal:0.5", "expected 2 number"),
        ("normal:0.5,-0.1", ">= 0"),
        ("uniform:0.9,0.3", "low < high"),
        ("fixed:0", "> 0"),
        ("fixed:nan", "finite"),
        ("normal:a,b", "number"),
        ("table:0.1:0,0.5", "expected one of"),
        ("table:0.5:0,0.1:1", "strictly increasing"),
    ],
)
def test_parser_errors_name_the_option(text, match):
    with pytest.raises(InputError, match=match) as info:
        parse_friction(text)
    assert "friction" in str(info.value.source)
