"""Reproduce the paper's experiments (Section VI, Figs. 3, 4, 8-14) and check its claims.

`reproduce` loads the bottle and key classes (MPEG-7 images, or the built-in synthetic stand-ins),
computes probability maps at approach centers on each class's principal axis for independent
fingers and for a parallel-jaw gripper (grid estimator), writes the figures, the maps (NetCDF),
``results.json`` and ``report.md``, and tests four claims of the paper with stated thresholds.

Claims and thresholds (``S(c)`` is the integrated score, the mean of the map at offset ``c``;
``P_par(c, theta1)`` the parallel-jaw probability; ``DELTA = 0.05``):

(i) bottle: the integrated curve is nearly flat: ``max S - min S`` over ``|c| <= 0.5`` is
    below ``DELTA``.
(ii) key: approaching near the head (``c = -0.5``, the head is at ``-x``) beats near the teeth
    (``c = +0.5``): ``S(-0.5) - S(+0.5) > DELTA`` and more than twice its standard error over
    the shapes (paired per-shape differences).
(iii) parallel jaw, bottle, at the center of mass: across the body (``theta1`` nearest
    ``pi/2``, ``3 pi/2``) ``P_par >= 0.95`` ("about 1"), along the long axis (``theta1``
    nearest ``0``, ``pi``) ``P_par <= 0.5`` ("low": fails at least as often as it holds).
(iv) parallel jaw, key: no plan at the center of mass reaches 1 (``max P_par(0) < 0.99``)
    and the head beats the center of mass (``max P_par(-0.5) - max P_par(0) > DELTA``).

``DELTA`` is 5 percentage points of probability: one shape in 20 moving from always to never
closing over the whole direction space. On the MPEG-7 classes it is about 30 times the
discretization error of ``S`` (its change from 180 to 90 directions, at most 0.002) and 6 to 50
times the standard error of ``S`` over the 20 shapes (0.001 to 0.008); both are measured and
reported. 0.95
("about 1") allows one shape in 20 to fail; 0.99 is "1" up to 1% failures; 0.5 ("low") fails at
least as often as it holds. (i) uses the centers within half a ``sqrt(lambda1)`` of the center
of mass, the span of Figs. 9-11, and (ii) the Fig. 9 points on the head and teeth sides.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from planargrasp import __version__
from planargrasp.errors import InputError
from planargrasp.maps import (
    PAPER_OFFSETS,
    WIDE_OFFSETS,
    ClassAxis,
    best_plans,
    class_axis,
    integrated_score,
    probability_maps,
    save_maps,
    shape_scores,
    typical_shape,
)

__all__ = ["DEFAULT_OFFSETS", "DELTA", "ProgressCallback", "check_claims", "reproduce"]

DELTA = 0.05
DEFAULT_OFFSETS: np.ndarray = np.unique(
    np.round(np.concatenate([PAPER_OFFSETS, WIDE_OFFSETS, [-0.5, 0.5]]), 10)
)
ProgressCallback = Callable[[str, int, int], None]
_REQUIRED = np.array([-0.5, 0.0, 0.5])


class _Progress:
    """``progress(stage, done, total)`` callbacks, a tqdm bar (``True``) or nothing."""

    def __init__(self, progress: ProgressCallback | bool | None, total: int) -> None:
        self.done, self.total, self.bar, self.callback = 0, total, None, None
        if progress is True:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, desc="reproduce", unit="step")
        elif callable(progress):
            self.callback = progress

    def step(self, stage: str, n: int = 1) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.set_postfix_str(stage, refresh=False)
            self.bar.update(n)
        if self.callback is not None:
            self.callback(stage, self.done, self.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _load(
    data: Path | None,
    name: str,
    workdir: Path,
    rng: np.random.Generator,
    *,
    allow_border: bool = False,
) -> list[Any]:
    import warnings

    from planargrasp.classes import load_class
    from planargrasp.errors import ShapeWarning
    from planargrasp.synthetic import write_class

    if data is None:
        folder = workdir / name
        write_class(folder, name, n=20, rng=rng)
    else:
        folder = Path(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)  # holes filled, specks dropped: expected
        return load_class(folder, name, allow_border=allow_border)


def _nearest(values: np.ndarray, target: float) -> int:
    return int(np.argmin(np.abs(np.mod(values - target + np.pi, 2 * np.pi) - np.pi)))


def check_claims(results: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Evaluate claims (i)-(iv) (module docstring) on the per-class numbers of `reproduce`.

    Parameters
    ----------
    results : dict
        ``results["bottle"]`` / ``results["key"]`` as in ``results.json`` (a class that is
        absent skips its claims).

    Returns
    -------
    list of dict
        ``id``, ``class``, ``claim``, ``criterion``, ``measured`` (dict of numbers), ``holds``.
    """
    claims = []

    def score(res: dict[str, Any], c: float) -> float:
        return float(res["integrated"][int(np.argmin(np.abs(np.array(res["centers"]) - c)))])

    if "bottle" in results:
        res = results["bottle"]
        cs, s = np.array(res["centers"]), np.array(res["integrated"])
        inner = s[np.abs(cs) <= 0.5 + 1e-9]
        spread = float(inner.max() - inner.min())
        claims.append({
            "id": "i", "class": "bottle",
            "claim": "the integrated curve is nearly flat across approach centers",
            "criterion": f"max - min of S(c) over |c| <= 0.5 < {DELTA}",
            "measured": {"spread": spread, "min": float(inner.min()), "max": float(inner.max()),
                         "relative_spread": spread / float(inner.mean())},
            "holds": spread < DELTA,
        })  # fmt: skip
        par = res["parallel_at"]["0"]
        claims.append({
            "id": "iii", "class": "bottle",
            "claim": "parallel jaw: grasps across the body reach about 1, along the axis are low",
            "criterion": "at c = 0: P(across) >= 0.95 and P(along) <= 0.5",
            "measured": {"across": par["across"], "along": par["along"]},
            "holds": par["across"] >= 0.95 and par["along"] <= 0.5,
        })  # fmt: skip
    if "key" in results:
        res = results["key"]
        diff = score(res, -0.5) - score(res, 0.5)
        se = float(res["head_teeth_se"])
        claims.append({
            "id": "ii", "class": "key",
            "claim": "approaching near the head beats approaching near the teeth",
            "criterion": f"S(-0.5) - S(+0.5) > {DELTA} and > 2 standard errors",
            "measured": {"S_head": score(res, -0.5), "S_teeth": score(res, 0.5),
                         "difference": diff, "std_error": se},
            "holds": diff > DELTA and diff > 2 * se,
        })  # fmt: skip
        best0 = res["parallel_at"]["0"]["best"]
        best_head = res["parallel_at"]["-0.5"]["best"]
        claims.append({
            "id": "iv", "class": "key",
            "claim": "parallel jaw: no plan at the center of mass reaches 1; the head beats it",
            "criterion": f"max P(c=0) < 0.99 and max P(c=-0.5) - max P(c=0) > {DELTA}",
            "measured": {"best_center_of_mass": best0, "best_head": best_head,
                         "best_any_center": max(res["parallel_best"])},
            "holds": best0 < 0.99 and best_head - best0 > DELTA,
        })  # fmt: skip
    return sorted(claims, key=lambda c: ["i", "ii", "iii", "iv"].index(c["id"]))


def _checks(
    shapes: list[Any],
    axis: ClassAxis,
    ind: xr.Dataset,
    *,
    mu: float,
    variance: float,
    resolution: int,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Accuracy checks: ``S`` on half the directions, and Monte Carlo (the paper's 21 x 21
    plans, 100 samples per shape) against the grid map at the center of mass."""
    half = probability_maps(shapes, _REQUIRED, mu=mu, variance=variance, resolution=resolution // 2,
                            axis=axis, error_estimate=False)  # fmt: skip
    s_full = integrated_score(ind).sel(center=_REQUIRED, method="nearest").values
    mc = probability_maps(shapes, [0.0], mu=mu, variance=variance, estimator="mc",
                          resolution=21, n_samples=100, rng=rng, axis=axis)  # fmt: skip
    theta = mc["theta1"].values  # 2 pi k / 21 <= 2 pi 20/21: inside the grid's range
    grid = ind["probability"].sel(center=0.0, method="nearest").interp(theta1=theta, theta2=theta)
    diff = mc["probability"].values[0] - grid.values
    return {
        "integrated_half_resolution_diff": float(np.max(np.abs(s_full - integrated_score(half)))),
        "mc_vs_grid_max_abs_diff": float(np.max(np.abs(diff))),
        "mc_vs_grid_rms_diff": float(np.sqrt(np.mean(diff**2))),
        "mc_max_std_error": float(mc["std_error"].max()),
        "mc_plans": int(diff.size),
        "mc_samples_per_shape": 100,
    }


def _class_results(
    ind: xr.Dataset, par: xr.Dataset, scores: np.ndarray, weights: np.ndarray
) -> dict[str, Any]:
    cs = ind["center"].values
    s = integrated_score(ind)
    best = best_plans(ind, k=1).isel(rank=0)
    pbest = best_plans(par, k=1).isel(rank=0)
    theta = par["theta1"].values
    at = {}
    for value in _REQUIRED:
        row = par["probability"].sel(center=value, method="nearest").values
        at[f"{value:g}"] = {
            "best": float(np.nanmax(row)),
            "best_theta1": float(theta[int(np.nanargmax(row))]),
            "across": float(
                max(row[_nearest(theta, np.pi / 2)], row[_nearest(theta, 1.5 * np.pi)])
            ),
            "along": float(max(row[_nearest(theta, 0.0)], row[_nearest(theta, np.pi)])),
        }
    i_head, i_teeth = (int(np.argmin(np.abs(cs - v))) for v in (-0.5, 0.5))
    d = scores[:, i_head] - scores[:, i_teeth]
    n = len(d)
    mean_d = weights @ d
    se = float(np.sqrt(weights @ (d - mean_d) ** 2 / max(n - 1, 1)))
    score_se = np.sqrt(weights @ (scores - weights @ scores) ** 2 / max(n - 1, 1))
    disc = ind.get("discretization_error")
    return {
        "n_shapes": int(scores.shape[0]),
        "lambda1": float(ind.attrs["lambda1"]),
        "lambda2": float(ind.attrs["lambda2"]),
        "centers": cs.tolist(),
        "integrated": s.values.tolist(),
        "integrated_se": score_se.tolist(),
        "integrated_noise_free": (weights @ scores).tolist(),
        "head_teeth_se": se,
        "parallel_best": pbest["probability"].values.tolist(),
        "parallel_best_theta1": pbest["theta1"].values.tolist(),
        "parallel_best_interval": np.c_[pbest["lower"].values, pbest["upper"].values].tolist(),
        "parallel_integrated": integrated_score(par).values.tolist(),
        "parallel_at": at,
        "best_plan": {
            name: best[name].values.tolist()
            for name in ("theta1", "theta2", "probability", "lower", "upper")
        },
        "max_discretization_error": None if disc is None else float(disc.max()),
    }


def reproduce(
    data: Path | str | None,
    *,
    out: Path | str,
    classes: Sequence[str] = ("bottle", "key"),
    centers: ArrayLike | None = None,
    mu: float = 1.0,
    variance: float = 0.05,
    resolution: int = 180,
    rng: np.random.Generator | int | None = 0,
    progress: ProgressCallback | bool | None = None,
    dpi: int = 80,
    netcdf: bool = True,
    allow_border: bool = False,
) -> dict[str, Any]:
    """Run the paper's experiments and write ``report.md``, figures, maps and ``results.json``.

    Parameters
    ----------
    data : path or None
        Folder of MPEG-7 silhouettes (``bottle-01.png``, ``key-1.png``, ...); None: 20 shapes
        per class of the built-in synthetic classes (`planargrasp.synthetic.write_class`,
        written to a temporary folder).
    out : path
        Output folder (created): ``report.md``, ``results.json``, ``fig-*.png``,
        ``maps-<class>-independent.nc`` and ``maps-<class>-parallel.nc``.
    classes : sequence of str
        Class names; claims (i)-(iv) are checked for ``"bottle"`` and ``"key"``.
    centers : (m,) array_like, optional
        Offsets ``c`` along the principal axis in units of ``sqrt(lambda1)``; default
        `DEFAULT_OFFSETS` (Fig. 12 range ``[-0.2, 0.2]`` step 0.04, ``[-1, 1]`` step 0.2, and
        ``+-0.5``). ``-0.5, 0, 0.5`` are always added (Figs. 9-11 and the claims).
    mu, variance : float
        Friction coefficient and finger-direction noise variance (rad**2); paper: 1 and 0.05.
    resolution : int
        Finger directions per map for the grid estimator (``2 pi / resolution`` rad apart).
    rng : int or Generator, optional
        Seed (SPEC 7): synthetic shapes and estimator streams derive from it.
    progress : callable, True or None
        ``progress(stage, done, total)`` after each step, or True for a tqdm bar (stderr).
    dpi : int
        Resolution of the PNG figures.
    allow_border : bool
        Accept silhouettes that touch the image border (MPEG-7 ``Bone``), the outside taken
        as background.
    netcdf : bool
        Write the maps as NetCDF (about 15 MB per class at ``resolution=180``).

    Returns
    -------
    dict
        The content of ``results.json``: ``config``, ``classes`` (per class: centers,
        integrated scores, best parallel-jaw probability per center, ...), ``claims`` (see
        `check_claims`), ``files`` and ``seconds``.
    """
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    classes = tuple(classes)
    if not classes:
        raise InputError("expected at least one class name, got none", source="classes")
    extra = np.atleast_1d(np.asarray(DEFAULT_OFFSETS if centers is None else centers, float))
    if extra.ndim != 1 or not np.all(np.isfinite(extra)):
        raise InputError(f"expected finite offsets, got {centers!r}", source="centers")
    offsets = np.unique(np.round(np.concatenate([extra, _REQUIRED]), 10))
    seeds = np.random.default_rng(rng).spawn(len(classes))
    steps = _Progress(progress, len(classes) * (2 + 2 * offsets.size) + 1)
    per_class: dict[str, dict[str, Any]] = {}
    loaded: dict[str, tuple[list[Any], ClassAxis, xr.Dataset, xr.Dataset, int]] = {}
    files: list[str] = []
    try:
        with tempfile.TemporaryDirectory(prefix="planargrasp-") as tmp:
            for name, seed in zip(classes, seeds, strict=True):
                shape_rng, ind_rng, par_rng, mc_rng = seed.spawn(4)
                shapes = _load(
                    None if data is None else Path(data),
                    name,
                    Path(tmp),
                    shape_rng,
                    allow_border=allow_border,
                )
                steps.step(f"{name}: {len(shapes)} shapes")
                axis = class_axis(shapes)
                attrs = {"class_name": name, "data": "synthetic" if data is None else str(data)}
                maps = {}
                for gripper, stream in (("independent", ind_rng), ("parallel", par_rng)):
                    maps[gripper] = probability_maps(
                        shapes, offsets, mu=mu, variance=variance, gripper=gripper,
                        estimator="grid", resolution=resolution, rng=stream, axis=axis,
                        attrs={**attrs, "seed": _seed(rng)},
                        progress=lambda i, n, g=gripper, k=name: steps.step(f"{k}: {g} maps"),
                    )  # fmt: skip
                    if netcdf:
                        path = save_maps(maps[gripper], out / f"maps-{name}-{gripper}.nc")
                        files.append(path.name)
                scores = shape_scores(shapes, offsets, mu=mu, resolution=resolution, axis=axis)
                weights = np.full(len(shapes), 1.0 / len(shapes))
                per_class[name] = _class_results(
                    maps["independent"], maps["parallel"], scores, weights
                )
                per_class[name]["checks"] = _checks(
                    shapes, axis, maps["independent"], mu=mu, variance=variance,
                    resolution=resolution, rng=mc_rng,
                )  # fmt: skip
                steps.step(f"{name}: checks")
                loaded[name] = (shapes, axis, maps["independent"], maps["parallel"],
                                typical_shape(shapes))  # fmt: skip
                per_class[name]["typical_shape"] = Path(shapes[loaded[name][4]].source).name
            files += _write_figures(loaded, out, mu=mu, dpi=dpi)  # Fig. 4 reads the images
            steps.step("figures")
        claims = check_claims(per_class)
    finally:
        steps.close()
    results = {
        "config": {
            "data": "synthetic" if data is None else str(data),
            "classes": list(classes), "mu": mu, "variance": variance,
            "resolution": resolution, "estimator": "grid", "seed": _seed(rng),
            "center_units": "sqrt(lambda1)", "delta": DELTA,
            "planargrasp_version": __version__,
        },
        "classes": per_class,
        "claims": claims,
        "files": sorted(files + ["report.md", "results.json"]),
        "seconds": round(time.perf_counter() - start, 2),
    }  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "report.md").write_text(_markdown(results))
    return results


def _seed(rng: Any) -> Any:
    return rng if isinstance(rng, int) and not isinstance(rng, bool) else str(type(rng).__name__)


def _save(fig: Any, path: Path, dpi: int) -> str:
    fig.savefig(path, dpi=dpi)
    return path.name


def _fit_panel(shape: Any, ax: Any) -> None:
    import warnings

    from planargrasp.contour import contour_from_file
    from planargrasp.errors import ShapeWarning
    from planargrasp.images import clean_mask, read_mask
    from planargrasp.plot import plot_fit

    # The shape loaded already: its image passed the border check or the caller allowed it.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        mask = clean_mask(read_mask(shape.source), source=shape.source, allow_border=True)
        contour = contour_from_file(shape.source, pixel_size=shape.pixel_size, allow_border=True)
    spline = shape.spline.transformed(shape.matrix, shape.offset)
    plot_fit(mask, contour, spline, pixel_size=shape.pixel_size, ax=ax)
    ax.set_title(
        f"{Path(shape.source).name}: fit max {shape.fit.max_error:.2f} px", fontsize="small"
    )


def _write_figures(
    loaded: dict[str, tuple[list[Any], ClassAxis, xr.Dataset, xr.Dataset, int]],
    out: Path,
    *,
    mu: float,
    dpi: int,
) -> list[str]:
    """Figures 3/9, 4, 10/11, 12, 8/13 and 14 as PNG files in ``out``; returns their names."""
    from matplotlib.figure import Figure

    from planargrasp.plot import (
        figure_maps,
        figure_parallel,
        figure_partners,
        plot_class,
        plot_integrated,
    )

    names = list(loaded)
    files = []
    fig = Figure(figsize=(7.0, 3.6 * len(names)), layout="constrained")
    for ax, name in zip(np.atleast_1d(fig.subplots(len(names), 1)), names, strict=True):
        shapes, axis, ind, _, typical = loaded[name]
        plot_class(shapes, c=ind["center"].values, highlight=typical, axis=axis, ax=ax)
        ax.set_title(f"{name}: {len(shapes)} aligned shapes", fontsize="small")
    files.append(_save(fig, out / "fig-classes.png", dpi))
    fig = Figure(figsize=(4.2 * len(names), 4.2), layout="constrained")
    for ax, name in zip(np.atleast_1d(fig.subplots(1, len(names))), names, strict=True):
        shapes, *_, typical = loaded[name]
        if shapes[typical].source is not None:
            _fit_panel(shapes[typical], ax)
    files.append(_save(fig, out / "fig-fit.png", dpi))
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    plot_integrated({name: integrated_score(v[2]) for name, v in loaded.items()}, ax=fig.subplots())
    files.append(_save(fig, out / "fig-integrated.png", dpi))
    for name, (shapes, _, ind, par, typical) in loaded.items():
        spline = shapes[typical].spline
        title = f"{name}: {Path(shapes[typical].source or name).name}"
        fig = figure_maps(ind, spline, title=f"{title}, independent fingers")
        files.append(_save(fig, out / f"fig-maps-{name}.png", dpi))
        center = (float(ind["center_x"].sel(center=0.0)), float(ind["center_y"].sel(center=0.0)))
        fig = figure_partners(spline, center, mu=mu, title=f"{title}, first finger at c = 0")
        files.append(_save(fig, out / f"fig-partners-{name}.png", dpi))
        fig = figure_parallel(par, spline, title=f"{name}: parallel-jaw gripper")
        files.append(_save(fig, out / f"fig-parallel-{name}.png", dpi))
    return files


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


_FIGURES = (
    ("fig-classes.png", "Figs. 3 and 9: the aligned classes (gray; black: the typical shape), "
     "the class's second-moment ellipse and principal axes (dashed), the center of mass (star), "
     "c = -0.5 (triangle) and c = +0.5 (pentagram), and all approach centers (dots)."),
    ("fig-fit.png", "Fig. 4: boundary chain (blue dashed) and closed cubic B-spline (red) of "
     "the typical shape over its silhouette, in pixels."),
    ("fig-partners-{}.png", "Figs. 8 and 13 ({}): a first finger (square) from the center of "
     "mass (star), the contacts of 21 second-finger directions (green) and those that form "
     "force closure with it (triangles). Case I has the most partners, case II the fewest "
     "non-zero: both are force-closure grasps, case I survives more perturbations."),
    ("fig-maps-{}.png", "Figs. 10 and 11 ({}): the typical shape with the contacts of 21 "
     "directions (0.3 rad apart, numbered) from c = -0.5, 0, +0.5, and the probability maps "
     "over the two finger directions (radians) at those centers."),
    ("fig-integrated.png", "Fig. 12: the integrated probability (map mean) against the "
     "approach center, both classes; shaded: the Fig. 12 range in our reading."),
    ("fig-parallel-{}.png", "Fig. 14 ({}): parallel-jaw gripper: 11 jaw pairs (i, i) from the "
     "center of mass, the probability over jaw direction and center, and the curves at "
     "c = -0.5, 0, +0.5 (shaded: confidence band)."),
)  # fmt: skip


def _notes(per: dict[str, Any]) -> list[str]:
    notes = []
    spreads = {}
    for name, res in per.items():
        cs, sc = np.array(res["centers"]), np.array(res["integrated"])
        inner = np.abs(cs) <= 0.2 + 1e-9
        spreads[name] = (float(sc[inner][0] - sc[inner][-1]), float(np.ptp(sc[inner])))
    if spreads:
        text = "; ".join(f"{n}: S(-0.2) - S(+0.2) = {d:.3f} (max - min {r:.3f})"
                         for n, (d, r) in spreads.items())  # fmt: skip
        notes.append(f"Over the Fig. 12 range c in [-0.2, 0.2] (our reading): {text}.")
        if "bottle" in spreads and "key" in spreads and spreads["bottle"][1] > 0:
            ratio = spreads["key"][1] / spreads["bottle"][1]
            notes.append(
                f"In that narrow range the key's curve changes {ratio:.0f} times as much as the "
                "bottle's, the same picture as Fig. 12; claims (i) and (ii) are evaluated over "
                "the wider span c = -0.5 .. 0.5 of Figs. 9-11."
            )
    if "bottle" in per:
        along = per["bottle"]["parallel_at"]["0"]["along"]
        notes.append(
            f'(iii) The paper says the bottle\'s along-axis parallel grasp "goes to zero"; we '
            f"measure {along:.2f} at c = 0. With sigma = 0.224 rad the jaw closes along the axis "
            "only while both rays stay on the flat base and the small flat top of the neck; the "
            'threshold 0.5 asks for "low", not zero.'
        )
    for name, res in per.items():
        best = np.array(res["parallel_best"])
        i = int(np.argmax(best))
        notes.append(
            f"{name}: the best parallel-jaw plan over all centers has P = {best[i]:.3f} at "
            f"c = {res['centers'][i]:+.2f}, theta1 = {res['parallel_best_theta1'][i]:.2f} rad."
        )
    discs = [f"{n} {r['max_discretization_error']:.3f}" for n, r in per.items()
             if r.get("max_discretization_error") is not None]  # fmt: skip
    if discs:
        notes.append(
            "Grid discretization error of the maps (max over a map of the difference from the "
            f"map on half the directions; an over-estimate): {', '.join(discs)}. Of the "
            "integrated score (max over c = -0.5, 0, 0.5 of the change on half the directions): "
            + ", ".join(
                f"{n} {r['checks']['integrated_half_resolution_diff']:.4f}" for n, r in per.items()
            )  # fmt: skip
            + "."
        )
    checks = [f"{n}: max {r['checks']['mc_vs_grid_max_abs_diff']:.3f}, RMS "
              f"{r['checks']['mc_vs_grid_rms_diff']:.3f} (MC standard error up to "
              f"{r['checks']['mc_max_std_error']:.3f})" for n, r in per.items()]  # fmt: skip
    notes.append(
        "Monte Carlo cross-check at c = 0 (the paper's 21 x 21 plans, 0.3 rad apart, 100 noise "
        "samples per shape and plan) against the grid map: " + "; ".join(checks) + "."
    )
    return notes


def _markdown(results: dict[str, Any]) -> str:
    """The Markdown report of a `reproduce` run."""
    cfg, per = results["config"], results["classes"]
    names = list(per)
    sigma = np.sqrt(cfg["variance"])
    counts = ", ".join(f"{n}: {per[n]['n_shapes']} shapes" for n in names)
    lines = [
        "# Reproduction: Christopoulos & Schrater (2007), Section VI",
        "",
        f"planargrasp {cfg['planargrasp_version']}; data: `{cfg['data']}` "
        f"({counts}); "
        f"mu = {cfg['mu']}; finger-direction noise variance {cfg['variance']} rad^2 "
        f"(sigma = {sigma:.3f} rad), independent (Eq. 15) and parallel-jaw (Eq. 16) grippers; "
        f"grid estimator with {cfg['resolution']} directions per finger "
        f"({2 * np.pi / cfg['resolution']:.4f} rad); seed {cfg['seed']}; "
        f"run time {results['seconds']:.1f} s.",
        "",
        "**Approach centers.** Each class is aligned (centroid at 0, principal axis along +x "
        "with the thin end - bottle neck, key teeth - at +x, each shape scaled to "
        "`lambda1 = 1`). The class's second moment is that of the mixture of its shapes; centers "
        "are `x0 = center + c sqrt(lambda1) axis`, so `c < 0` is toward the bottle's base and "
        "the key's head. Measured `sqrt(lambda1)`: "
        + ", ".join(f"{n} {np.sqrt(per[n]['lambda1']):.4f}" for n in names)
        + '. Fig. 12\'s "11 centers (+-0.2 of the leading eigenvalue)" is read as 11 centers '
        "evenly over `c in [-0.2, 0.2]` (step 0.04); as Figs. 9-11 use `c = +-0.5`, the range "
        "`c in [-1, 1]` (step 0.2, the other reading of the phrase) is computed too.",
        "",
        "## Claims",
        "",
        "`S(c)`: integrated score (mean of the map over both finger directions) at offset `c`; "
        "`P(c, theta1)`: parallel-jaw probability; across = `theta1` nearest `pi/2` or `3 pi/2`, "
        "along = nearest `0` or `pi`.",
        "",
        "| claim | class | criterion | measured | holds |",
        "|---|---|---|---|---|",
    ]
    for claim in results["claims"]:
        measured = ", ".join(f"{k} {_fmt(v)}" for k, v in claim["measured"].items())
        criterion = claim["criterion"].replace("|c|", "abs(c)")
        lines.append(
            f"| ({claim['id']}) {claim['claim']} | {claim['class']} | {criterion} | "
            f"{measured} | {_fmt(bool(claim['holds']))} |"
        )
    lines += [
        "",
        f'**Thresholds.** `DELTA = {cfg["delta"]}` separates "flat" from "matters": it is 5 '
        "percentage points of probability, one shape in 20 going from always to never closing "
        "over the whole direction space, several times the standard error of `S` over the "
        "shapes and above the grid's discretization error (below). (i) uses the centers within "
        "half a `sqrt(lambda1)` of the center of mass, the span of Figs. 9-11. (ii) compares "
        "the Fig. 9 points on the head side and the teeth side and also asks for more than two "
        'standard errors of the paired per-shape difference. (iii) "about 1" is `>= 0.95` '
        '(at most one shape in 20 failing); "low" is `<= 0.5` (fails at least as often as it '
        'holds). (iv) "reaches 1" is `>= 0.99`.',
        "",
        "## Notes",
        "",
    ]
    lines += [f"- {note}" for note in _notes(per)]
    lines += [
        "- The integrated score does not depend on the noise: the mean of a noisy map over the "
        "whole direction torus equals the mean of the noise-free closure indicator for any "
        "angle-noise law (`integrated_noise_free` in `results.json` agrees to the grid's "
        "accuracy). Fig. 12 measures the shapes, not the actuators.",
        "",
        "## Integrated score and best parallel-jaw probability per center",
        "",
    ]
    header = "| c | " + " | ".join(f"{n} S(c) | {n} best parallel" for n in names) + " |"
    lines += [header, "|---" * (1 + 2 * len(names)) + "|"]
    for i, c in enumerate(per[names[0]]["centers"]):
        cells = []
        for n in names:
            cells += [f"{per[n]['integrated'][i]:.3f} ± {per[n]['integrated_se'][i]:.3f}",
                      f"{per[n]['parallel_best'][i]:.3f}"]  # fmt: skip
        lines.append(f"| {c:+.2f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "± is the standard error over the shapes, treating the class as a sample of its shapes. "
        "The grid estimator enumerates the shapes as the whole shape distribution, so the "
        "`lower`/`upper` bounds of its maps (and of the best plans in `results.json`) have zero "
        "width: they carry no shape-sampling uncertainty.",
        "",
        "## Figures",
        "",
    ]
    for pattern, caption in _FIGURES:
        for name in names if "{}" in pattern else [None]:
            file = pattern.format(name)
            if file in results["files"]:
                lines += [f"![{file}]({file})", "", caption.format(name), ""]
    maps = [f"`{f}`" for f in results["files"] if f.endswith(".nc")]
    if maps:
        lines += ["Maps (NetCDF, `planargrasp.maps.load_maps`): " + ", ".join(maps), ""]
    return "\n".join(lines)
