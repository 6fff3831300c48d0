"""Continuous shape distributions: affine shape space, matching errors and a PCA shape model.

All three implement the `planargrasp.shapes.ShapeDistribution` protocol with ``is_finite``
False: ``sample(n, rng=...)`` draws ``n`` counter-clockwise `ClosedBSpline` shapes and
``enumerate()`` raises `TypeError`.

* `AffineShapeSpace` (paper Eqs. 4-5): control points ``a = W q`` of a base curve seen through
  a random affine camera, ``q`` Gaussian or from a user sampler.
* `MatchingErrorModel` (paper Figs. 1-2): keypoint matching noise propagated through the
  least-squares affine fit from a template to a scene, inverted onto the scene outline.
* `PCAShapeModel`: a point-distribution model of a class of aligned shapes, Gaussian in the
  weights of its principal modes.

Orientation: a sample whose signed area is not positive (a mirror image, e.g. an affine map with
negative determinant) is not a view of the object; all three models reject such draws and draw
again (so the distributions are the given ones conditioned on a positive area). A model that
keeps producing them raises `InputError` instead of looping forever.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.contacts import contacts_from_rays
from planargrasp.errors import InputError
from planargrasp.spline import ClosedBSpline, fit_closed_spline

__all__ = ["IDENTITY_Q", "AffineShapeSpace", "MatchingErrorModel", "PCAShapeModel"]

IDENTITY_Q = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
"""Shape-space vector ``q`` of the base curve itself in the column order of Eq. 5."""
IDENTITY_Q.setflags(write=False)

_MAX_ROUNDS = 50
QSampler = Callable[[int, np.random.Generator], ArrayLike]


def _count(n: object, name: str = "n") -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise InputError(f"expected an integer >= 0, got {n!r}", source=name)
    return int(n)


def _spline(value: object, name: str) -> ClosedBSpline:
    if not isinstance(value, ClosedBSpline):
        raise InputError(f"expected a ClosedBSpline, got {type(value).__name__}", source=name)
    return value


def _enumerate(self: object) -> tuple[list[ClosedBSpline], np.ndarray]:
    raise TypeError(
        f"{type(self).__name__} is a continuous distribution and cannot be enumerated; "
        "draw shapes with sample(n, rng=...)"
    )


def _accepted(draw: Callable[[int], list[ClosedBSpline | None]], n: int, what: str) -> list:
    """Call ``draw(k)`` until ``n`` non-None shapes have been collected (rejection sampling)."""
    out: list[ClosedBSpline] = []
    for _ in range(_MAX_ROUNDS):
        if len(out) >= n:
            break
        out += [s for s in draw(max(n - len(out), 1)) if s is not None]
    if len(out) < n:
        raise InputError(
            "too many draws have non-positive area (mirror images); expected a "
            "distribution concentrated on orientation-preserving shapes",
            source=what,
        )
    return out[:n]


def _gaussian(mean: np.ndarray, cov: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` draws of N(mean, cov) for a symmetric PSD ``cov`` (singular allowed), (n, d)."""
    evals, evecs = np.linalg.eigh(cov)
    root = evecs * np.sqrt(np.clip(evals, 0.0, None))
    return mean + rng.standard_normal((n, mean.size)) @ root.T


@dataclass(frozen=True, eq=False)
class AffineShapeSpace:
    """Shapes ``a = W q`` of a (possibly 3D) planar base curve under affine cameras (Eqs. 4-5).

    With the base control points ``a0 = (a0_x, a0_y, a0_z)`` (``n`` each) and ``1``, ``0`` the
    all-ones and all-zeros ``n``-vectors, the ``(2n, 8)`` matrix of Eq. 5 has the columns

    ====== ================ ================ =========================================
    column top (``a_x``)    bottom (``a_y``) ``q_k`` is
    ====== ================ ================ =========================================
    0      ``1``            ``0``            translation x, ``t_x``
    1      ``0``            ``1``            translation y, ``t_y``
    2      ``a0_x``         ``0``            ``m_xx``: x from x
    3      ``0``            ``a0_y``         ``m_yy``: y from y
    4      ``0``            ``a0_x``         ``m_yx``: y from x
    5      ``a0_y``         ``0``            ``m_xy``: x from y
    6      ``a0_z``         ``0``            ``m_xz``: x from z
    7      ``0``            ``a0_z``         ``m_yz``: y from z
    ====== ================ ================ =========================================

    so ``W q`` applies the affine camera ``[x', y'] = M [x, y, z] + t`` with
    ``M = [[q2, q5, q6], [q4, q3, q7]]``, ``t = (q0, q1)`` to every control point, and the
    base curve itself is ``q = IDENTITY_Q = [0, 0, 1, 1, 0, 0, 0, 0]``. Coefficients are stacked
    as in Eq. 1, ``a = [a_x; a_y]``; a sample's control points are ``(W q).reshape(2, n).T``.
    For a planar base (``base_z`` None: ``a0_z = 0``) columns 6 and 7 vanish.

    Parameters
    ----------
    base : ClosedBSpline
        Base curve (its ``x``, ``y`` control coordinates).
    base_z : (n,) array, optional
        ``z`` coordinates of the base control points (default 0).
    mean : (8,) array, optional
        Mean of ``q`` (default `IDENTITY_Q`); only with a covariance.
    cov : (8, 8) array or callable
        Covariance of the Gaussian ``q`` (symmetric positive semi-definite), or a sampler
        ``cov(n, rng) -> (n, 8)`` of any distribution of ``q``.

    Notes
    -----
    Draws with non-positive signed area (``det [[q2, q5], [q4, q3]] <= 0`` for a planar base)
    are rejected and redrawn. Each sample's ``period`` is its arc length.
    """

    base: ClosedBSpline
    base_z: np.ndarray
    mean: np.ndarray | None
    cov: np.ndarray | None
    q_sampler: QSampler | None

    def __init__(
        self,
        base: ClosedBSpline,
        base_z: ArrayLike | None = None,
        mean: ArrayLike | None = None,
        cov: ArrayLike | QSampler | None = None,
    ) -> None:
        base = _spline(base, "base")
        n = base.n_ctrl
        z = np.zeros(n) if base_z is None else np.array(base_z, dtype=float)
        if z.shape != (n,) or not np.all(np.isfinite(z)):
            raise InputError(f"expected {n} finite z coordinates, got {z.shape}", source="base_z")
        sampler = cov if callable(cov) else None
        if sampler is not None:
            if mean is not None:
                raise InputError("a sampler sets its own mean; pass mean=None", source="mean")
            m, c = None, None
        else:
            m = IDENTITY_Q.copy() if mean is None else np.array(mean, dtype=float)
            if m.shape != (8,) or not np.all(np.isfinite(m)):
                raise InputError(f"expected 8 finite values, got shape {m.shape}", source="mean")
            if cov is None:
                raise InputError(
                    "expected an (8, 8) covariance or a sampler, got None", source="cov"
                )
            c = np.array(cov, dtype=float)
            if c.shape != (8, 8) or not np.all(np.isfinite(c)):
                raise InputError(f"expected a finite (8, 8) array, got {c.shape}", source="cov")
            if not np.allclose(c, c.T) or np.linalg.eigvalsh(c).min() < -1e-12 * max(
                1.0, np.abs(c).max()
            ):
                raise InputError("expected a symmetric positive semi-definite matrix", source="cov")
            c.setflags(write=False)
        for name, value in (("base", base), ("base_z", z), ("mean", m), ("cov", c)):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "q_sampler", sampler)

    @property
    def W(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """The shape-space matrix of Eq. 5, shape (2n, 8); see the class docstring."""
        x, y = self.base.coef[:, 0], self.base.coef[:, 1]
        one, zero, z = np.ones_like(x), np.zeros_like(x), self.base_z
        top = np.stack([one, zero, x, zero, zero, y, z, zero], axis=1)
        bottom = np.stack([zero, one, zero, y, x, zero, zero, z], axis=1)
        return np.concatenate([top, bottom], axis=0)

    @property
    def is_finite(self) -> bool:
        return False

    enumerate = _enumerate

    def shape_from_q(self, q: ArrayLike) -> ClosedBSpline:
        """The curve with control points ``(W q).reshape(2, n).T`` (any orientation)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (8,):
            raise InputError(f"expected shape (8,), got {q.shape}", source="q")
        coef = (self.W @ q).reshape(2, -1).T
        return ClosedBSpline(coef, ClosedBSpline(coef, 1.0).length)

    def _raw_q(self, n: int, rng: np.random.Generator) -> np.ndarray:
        if self.q_sampler is None:
            return _gaussian(self.mean, self.cov, n, rng)
        q = np.asarray(self.q_sampler(n, rng), dtype=float)
        if q.shape != (n, 8) or not np.all(np.isfinite(q)):
            raise InputError(
                f"expected finite q of shape {(n, 8)}, got {q.shape}", source="q_sampler"
            )
        return q

    def sample_q(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` accepted shape-space vectors (positive area), shape (n, 8)."""
        n, rng = _count(n), np.random.default_rng(rng)
        kept: list[np.ndarray] = []
        for _ in range(_MAX_ROUNDS):
            have = sum(len(k) for k in kept)
            if have >= n:
                break
            q = self._raw_q(max(n - have, 1), rng)
            kept.append(q[self._areas(q) > 0])
        q = np.concatenate(kept) if kept else np.zeros((0, 8))
        if len(q) < n:
            raise InputError("too many draws of q are mirror images (area <= 0)", source="cov")
        return q[:n]

    def _areas(self, q: np.ndarray) -> np.ndarray:
        """Signed areas ``a_x^T K a_y`` of the shapes ``a = W q``, (k,).

        Green's theorem: area = oint x dy = sum_ij a_x[i] a_y[j] int B_i B_j' ds, integrated
        exactly per span (degree 5) by 4-point Gauss-Legendre.
        """
        base, n = self.base, self.base.n_ctrl
        x, w = np.polynomial.legendre.leggauss(4)
        s = ((np.arange(n)[:, None] + (x + 1) / 2) * base.knot_spacing).reshape(-1)
        weight = np.tile(w / 2 * base.knot_spacing, n)
        k = (base.basis(s) * weight[:, None]).T @ base.basis(s, derivative=1)
        a = q @ self.W.T
        return np.einsum("ki,ij,kj->k", a[:, :n], k, a[:, n:])

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> list:
        """``n`` shapes ``W q`` with ``q`` drawn from the model (mirror images redrawn)."""
        return [self.shape_from_q(q) for q in self.sample_q(n, rng=rng)]


@dataclass(frozen=True, eq=False)
class MatchingErrorModel:
    """Shapes implied by noisy keypoint matches (paper Figs. 1-2).

    Template keypoints ``X`` (``k`` of them) are seen in the scene at
    ``Y = observed_transform(X) + E`` with i.i.d. ``E ~ N(0, noise_sigma**2)`` per coordinate.
    The least-squares affine map ``A_hat`` from ``X`` to ``Y`` is inverted and applied to the
    outline segmented in the scene: one possible shape ``A_hat^-1(outline)``. Without noise
    this is ``observed_transform^-1(outline)`` (`front_view`).

    An affine map is a ``(2, 3)`` matrix ``[M | t]`` acting as ``x -> M x + t``. Its parameters
    are taken row-major, ``p = [m11, m12, t1, m21, m22, t2]``. With ``Xh = [X, 1]`` (``(k, 3)``)
    each row of ``A_hat`` is ``(Xh^T Xh)^-1 Xh^T`` times one scene coordinate, so the rows are
    independent with covariance ``sigma^2 (Xh^T Xh)^-1`` each and
    ``Cov(p) = kron(I_2, sigma^2 (Xh^T Xh)^-1)`` (`affine_covariance`).

    Parameters
    ----------
    outline : ClosedBSpline
        The object's outline in the scene.
    keypoints : (k, 2) array
        Template keypoints, ``k >= 3``, not all on a line.
    noise_sigma : float
        Standard deviation of the matching error per scene coordinate, >= 0.
    observed_transform : (2, 3) array
        The template-to-scene affine map (default identity), invertible.

    Notes
    -----
    Fits with ``det M_hat <= 0`` (mirror images) are rejected by `sample` and drawn again;
    `sample_affine` returns the raw, Gaussian fits.
    """

    outline: ClosedBSpline
    keypoints: np.ndarray
    noise_sigma: float
    observed_transform: np.ndarray

    def __init__(
        self,
        outline: ClosedBSpline,
        keypoints: ArrayLike,
        noise_sigma: float,
        observed_transform: ArrayLike | None = None,
    ) -> None:
        outline = _spline(outline, "outline")
        x = np.array(keypoints, dtype=float)
        if x.ndim != 2 or x.shape[1] != 2 or len(x) < 3 or not np.all(np.isfinite(x)):
            raise InputError(
                f"expected finite (k >= 3, 2) points, got {x.shape}", source="keypoints"
            )
        xh = np.c_[x, np.ones(len(x))]
        if np.linalg.matrix_rank(xh) < 3:
            raise InputError("expected keypoints not all on one line", source="keypoints")
        sigma = float(noise_sigma)
        if not (np.isfinite(sigma) and sigma >= 0):
            raise InputError(
                f"expected a finite value >= 0, got {noise_sigma!r}", source="noise_sigma"
            )
        a = np.eye(2, 3) if observed_transform is None else np.array(observed_transform, float)
        if a.shape != (2, 3) or not np.all(np.isfinite(a)) or np.linalg.det(a[:, :2]) == 0:
            raise InputError(
                f"expected a finite invertible (2, 3) affine map, got shape {a.shape}",
                source="observed_transform",
            )
        x.setflags(write=False)
        a.setflags(write=False)
        for name, value in (("outline", outline), ("keypoints", x), ("noise_sigma", sigma)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "observed_transform", a)

    @property
    def is_finite(self) -> bool:
        return False

    enumerate = _enumerate

    def _design(self) -> np.ndarray:
        return np.c_[self.keypoints, np.ones(len(self.keypoints))]

    def affine_covariance(self) -> np.ndarray:
        """Covariance of the fitted parameters ``[m11, m12, t1, m21, m22, t2]``, (6, 6)."""
        xh = self._design()
        return np.kron(np.eye(2), self.noise_sigma**2 * np.linalg.inv(xh.T @ xh))

    def sample_affine(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` least-squares fits ``[M_hat | t_hat]`` to noisy scene keypoints, (n, 2, 3)."""
        n, rng = _count(n), np.random.default_rng(rng)
        xh = self._design()
        scene = xh @ self.observed_transform.T  # (k, 2)
        noisy = scene + self.noise_sigma * rng.standard_normal((n, *scene.shape))
        solve = np.linalg.solve(xh.T @ xh, xh.T)  # (3, k)
        return np.swapaxes(solve @ noisy, 1, 2)

    def shape_from_affine(self, affine: ArrayLike) -> ClosedBSpline:
        """``affine^-1(outline)`` for one ``(2, 3)`` map."""
        a = np.asarray(affine, dtype=float)
        inv = np.linalg.inv(a[:, :2])
        return self.outline.transformed(inv, -inv @ a[:, 2])

    @property
    def front_view(self) -> ClosedBSpline:
        """The noise-free shape ``observed_transform^-1(outline)``."""
        return self.shape_from_affine(self.observed_transform)

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> list:
        """``n`` shapes ``A_hat^-1(outline)`` (fits with ``det M_hat <= 0`` redrawn)."""
        n, rng = _count(n), np.random.default_rng(rng)

        def draw(k: int) -> list[ClosedBSpline | None]:
            fits = self.sample_affine(k, rng=rng)
            return [
                self.shape_from_affine(a) if np.linalg.det(a[:, :2]) > 0 else None for a in fits
            ]

        return _accepted(draw, n, "noise_sigma")


def _resample(shape: ClosedBSpline, n_ctrl: int, n_points: int) -> ClosedBSpline:
    """Refit ``shape`` with ``n_ctrl`` control points from its +x axis point, by arc length."""
    start = contacts_from_rays(shape, shape.centroid, 0.0).s
    if not np.isfinite(start):
        raise InputError("a shape does not cross the +x axis from its centroid", source="shapes")
    dense = max(16 * shape.n_ctrl, 4 * n_points)
    s = start + np.arange(dense + 1) * (shape.period / dense)
    pts = shape.evaluate(s)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    want = np.arange(n_points) * (arc[-1] / n_points)
    even = shape.evaluate(np.interp(want, arc, s))
    return fit_closed_spline(even, n_ctrl=n_ctrl, source="shapes")[0]


@dataclass(frozen=True, eq=False)
class PCAShapeModel:
    """A statistical shape model: Gaussian weights on principal modes of control points.

    Shapes are vectors ``a = [a_x; a_y]`` (Eq. 1) of ``n`` control points on shared knots;
    ``a = mean + sum_k b_k modes[k]`` with independent ``b_k ~ N(0, variances[k])``. Build it
    with `PCAShapeModel.fit`.

    Parameters
    ----------
    mean : (2n,) array
        Mean coefficient vector.
    modes : (k, 2n) array
        Orthonormal principal directions, by decreasing variance (``k`` may be 0).
    variances : (k,) array
        Variance of each mode weight, >= 0.
    period : float
        Shared parameter length of the samples (mean perimeter of the training shapes).
    total_variance : float
        Total variance of the training coefficients (all modes, kept or not).

    Notes
    -----
    Draws with non-positive signed area are redrawn. Self-intersecting draws (possible far in
    the tails of wide models) are not detected; contacts then use the outermost hit.
    """

    mean: np.ndarray
    modes: np.ndarray
    variances: np.ndarray
    period: float
    total_variance: float

    def __post_init__(self) -> None:
        mean = np.array(self.mean, dtype=float)
        if mean.ndim != 1 or mean.size < 8 or mean.size % 2 or not np.all(np.isfinite(mean)):
            raise InputError(
                f"expected a finite (2n,) vector, n >= 4, got {mean.shape}", source="mean"
            )
        modes = np.array(self.modes, dtype=float).reshape(-1, mean.size)
        var = np.array(self.variances, dtype=float)
        if var.shape != (len(modes),) or not np.all(np.isfinite(var) & (var >= 0)):
            raise InputError(
                f"expected {len(modes)} finite variances >= 0, got shape {var.shape}",
                source="variances",
            )
        if not (np.isfinite(self.period) and self.period > 0):
            raise InputError(f"expected a finite period > 0, got {self.period}", source="period")
        for name, value in (("mean", mean), ("modes", modes), ("variances", var)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "period", float(self.period))
        total = float(self.total_variance)
        object.__setattr__(self, "total_variance", max(total, float(var.sum())))

    @classmethod
    def fit(
        cls,
        shapes: Sequence[ClosedBSpline],
        *,
        n_ctrl: int | None = None,
        n_modes: int | None = None,
        explained: float = 0.95,
    ) -> PCAShapeModel:
        """Fit the model to aligned shapes (e.g. `planargrasp.classes.load_class` splines).

        Each shape is resampled by arc length from its point on the +x half-axis from its
        centroid (the outermost crossing, which does not depend on where the shape's own
        parameter starts) and refitted with ``n_ctrl`` control points, so that coefficient
        ``i`` corresponds across shapes; then PCA of the ``(m, 2n)`` coefficient vectors.

        Parameters
        ----------
        shapes : sequence of ClosedBSpline
            At least 2 aligned, counter-clockwise shapes.
        n_ctrl : int, optional
            Control points per shape (default: median of the inputs').
        n_modes : int, optional
            Modes to keep (at most ``m - 1``); default: the fewest explaining ``explained``.
        explained : float
            Fraction of the total variance to explain, in (0, 1].
        """
        shapes = list(shapes)
        if len(shapes) < 2:
            raise InputError(f"expected at least 2 shapes, got {len(shapes)}", source="shapes")
        for shape in shapes:
            _spline(shape, "shapes")
        if n_ctrl is None:
            n_ctrl = int(np.median([s.n_ctrl for s in shapes]))
        if _count(n_ctrl, "n_ctrl") < 4:
            raise InputError(f"expected n_ctrl >= 4, got {n_ctrl}", source="n_ctrl")
        if not (isinstance(explained, float | int) and 0 < explained <= 1):
            raise InputError(f"expected a number in (0, 1], got {explained!r}", source="explained")
        fits = [_resample(s, n_ctrl, 8 * n_ctrl) for s in shapes]
        data = np.stack([f.coef.T.reshape(-1) for f in fits])  # rows [a_x; a_y]
        mean = data.mean(axis=0)
        _, sv, vt = np.linalg.svd(data - mean, full_matrices=False)
        var = sv[: len(shapes) - 1] ** 2 / (len(shapes) - 1)
        total = float(var.sum())
        if total <= 1e-24 * max(1.0, float(mean @ mean)):
            var, total = var[:0], 0.0
        if n_modes is None:
            ratio = np.cumsum(var) / total if total > 0 else np.zeros(0)
            n_modes = int(np.searchsorted(ratio, explained * (1 - 1e-12)) + 1) if total else 0
        elif _count(n_modes, "n_modes") > len(var):
            raise InputError(f"expected n_modes <= {len(var)}, got {n_modes}", source="n_modes")
        period = float(np.mean([f.period for f in fits]))
        return cls(mean, vt[:n_modes], var[:n_modes], period, total)

    @property
    def n_ctrl(self) -> int:
        """Control points per shape ``n``."""
        return self.mean.size // 2

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        """Fraction of the total variance of each kept mode, (k,); sums to <= 1."""
        if self.total_variance <= 0:
            return np.zeros_like(self.variances)
        return self.variances / self.total_variance

    def shape_from_coefficients(self, a: ArrayLike) -> ClosedBSpline:
        """The curve of a ``(2n,)`` vector ``[a_x; a_y]`` on the model's knots."""
        return ClosedBSpline(np.asarray(a, dtype=float).reshape(2, -1).T, self.period)

    @property
    def mean_shape(self) -> ClosedBSpline:
        """The curve of the mean coefficients."""
        return self.shape_from_coefficients(self.mean)

    @property
    def is_finite(self) -> bool:
        return False

    enumerate = _enumerate

    def sample_coefficients(
        self, n: int, *, rng: np.random.Generator | int | None = None
    ) -> np.ndarray:
        """``n`` raw coefficient vectors ``mean + b @ modes`` (no area check), (n, 2n)."""
        n, rng = _count(n), np.random.default_rng(rng)
        b = rng.standard_normal((n, len(self.variances))) * np.sqrt(self.variances)
        return self.mean + b @ self.modes

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> list:
        """``n`` shapes (draws with area <= 0 redrawn)."""
        n, rng = _count(n), np.random.default_rng(rng)

        def draw(k: int) -> list[ClosedBSpline | None]:
            shapes = [self.shape_from_coefficients(a) for a in self.sample_coefficients(k, rng=rng)]
            return [s if s.area > 0 else None for s in shapes]

        return _accepted(draw, n, "variances")
