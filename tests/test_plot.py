"""Figures render to non-trivial PNG files, with labelled axes, without warnings."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from planargrasp.errors import InputError  # noqa: E402
from planargrasp.estimators.result import estimate_from_counts  # noqa: E402
from planargrasp.planning.centers import approach_centers, plan_grid
from planargrasp.planning.maps import integrated_score, maps_from_estimates
from planargrasp.report.figures import figure_maps, figure_parallel, figure_partners  # noqa: E402
from planargrasp.report.plot import (
    plot_class,
    plot_contacts,
    plot_fit,
    plot_integrated,
    plot_map,
    plot_parallel,
    plot_parallel_map,
    plot_partners,
)
from planargrasp.shape.contour import contour_from_image  # noqa: E402
from planargrasp.shape.fit import fit_closed_spline  # noqa: E402
from planargrasp.shape.outlines import ellipse_points  # noqa: E402
from planargrasp.shape.synthetic import bottle_mask  # noqa: E402

C = np.array([-0.5, 0.0, 0.5])


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def shapes():
    return [fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=40)[0] for b in (0.6, 0.8, 1.0)]


def maps(shapes, *, parallel=False, k=12):
    rng = np.random.default_rng(0)
    plan = (k,) if parallel else (k, k)
    est = [estimate_from_counts(rng.integers(0, 11, plan), 10, method="stub") for _ in C]
    return maps_from_estimates(
        est,
        theta=plan_grid(k),
        c=C,
        centers=approach_centers(shapes, C),
        gripper="parallel" if parallel else "independent",
    )


def saved(fig, path, min_bytes=3000):
    fig.savefig(path, dpi=60)
    assert path.is_file() and path.stat().st_size > min_bytes
    return path


def test_plot_class(tmp_path, shapes):
    ax = plot_class(shapes, c=np.linspace(-1, 1, 11), highlight=1)
    assert "sqrt" in ax.get_xlabel() and ax.get_legend() is not None
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "center of mass" in labels and "typical shape" in labels
    saved(ax.figure, tmp_path / "class.png")


def test_plot_fit(tmp_path):
    mask = bottle_mask(0, size=96)
    contour = contour_from_image(mask)
    spline = fit_closed_spline(contour.points)[0]
    ax = plot_fit(mask, contour, spline)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    lo, hi = contour.points.min(axis=0), contour.points.max(axis=0)
    assert x0 < lo[0] and x1 > hi[0] and y0 < lo[1] and y1 > hi[1]  # the object is in view
    assert len(ax.images) == 1
    saved(ax.figure, tmp_path / "fit.png")
    ax = plot_fit(None, contour.points, spline)  # points, no image
    assert len(ax.lines) == 2
    with pytest.raises(InputError, match="contour: expected"):
        plot_fit(mask, np.zeros(5), spline)


def test_plot_map_and_contacts(tmp_path, shapes):
    ds = maps(shapes)
    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    image = plot_map(ds, center=0.1, ax=ax2)  # nearest center: 0
    assert image.get_array().shape == (12, 12)
    np.testing.assert_allclose(image.get_array(), ds["probability"][1].values.T)
    assert "rad" in ax2.get_xlabel() and "0.00" in ax2.get_title()
    assert len(fig.axes) == 3  # the colorbar
    plot_contacts(shapes[0], [0.0, 0.0], plan_grid(8), ax=ax1)
    assert len(ax1.texts) == 8
    saved(fig, tmp_path / "map.png")
    with pytest.raises(InputError, match="independent-gripper"):
        plot_map(maps(shapes, parallel=True), center=0.0)


def test_plot_parallel(tmp_path, shapes):
    ds = maps(shapes, parallel=True)
    ax = plot_parallel(ds, centers=[-0.5, 0.5])
    assert len(ax.get_legend().get_texts()) == 2
    saved(ax.figure, tmp_path / "parallel.png")
    mesh = plot_parallel_map(ds)
    assert "center" in mesh.axes.get_ylabel()
    saved(mesh.axes.figure, tmp_path / "parallel-map.png")
    ax = plot_contacts(shapes[0], [0, 0], plan_grid(6)[:3], parallel=True)
    assert len(ax.texts) == 6
    with pytest.raises(InputError, match="parallel-jaw"):
        plot_parallel(maps(shapes))


def test_plot_integrated(tmp_path, shapes):
    ds = maps(shapes)
    ax = plot_integrated({"ellipse": integrated_score(ds), "again": ds})
    lines = [line for line in ax.lines if len(line.get_xdata()) == 3]
    assert len(lines) == 2
    np.testing.assert_allclose(lines[1].get_ydata(), integrated_score(ds))
    saved(ax.figure, tmp_path / "integrated.png")


def test_plot_partners(tmp_path, shapes):
    ax = plot_partners(shapes[2], [0.0, 0.0], 0.0, plan_grid(12), mu=1.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("partners" in label for label in labels)
    saved(ax.figure, tmp_path / "partners.png")


def test_composite_figures(tmp_path, shapes):
    saved(figure_maps(maps(shapes), shapes[0], title="maps"), tmp_path / "fm.png", 8000)
    fig = figure_partners(shapes[0], [0.0, 0.0], n_directions=12)
    assert [ax.get_title()[:7] for ax in fig.axes] == ["case I:", "case II"]
    saved(fig, tmp_path / "fp.png", 8000)
    saved(figure_parallel(maps(shapes, parallel=True), shapes[0]), tmp_path / "fpar.png", 8000)
