"""Figures render to non-trivial PNG files, with labelled axes, without warnings."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from planargrasp.errors import InputError  # noqa: E402
from planargrasp.estimators.result import estimate_from_counts  # noqa: E402
from planargrasp.planning.centers import approach_centers, plan_grid  # noqa: E402
from planargrasp.planning.dataset import maps_from_estimates  # noqa: E402
from planargrasp.planning.maps import integrated_score  # noqa: E402
from planargrasp.report.figures import (  # noqa: E402
    DEFAULT_DPI,
    figure_maps,
    figure_parallel,
    figure_partners,
    save_figure,
)
from planargrasp.report.mapplot import (  # noqa: E402
    angle_edges,
    plot_map,
    plot_parallel,
    plot_parallel_map,
)
from planargrasp.report.plot import (  # noqa: E402
    plot_class,
    plot_contacts,
    plot_fit,
    plot_integrated,
    plot_partners,
)
from planargrasp.shape.analytic import ellipse_points  # noqa: E402
from planargrasp.shape.contour import contour_from_image  # noqa: E402
from planargrasp.shape.fit import fit_closed_spline  # noqa: E402
from planargrasp.shape.synthetic import bottle_mask  # noqa: E402

C = np.array([-0.5, 0.0, 0.5])


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def shapes():
    return [fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=40)[0] for b in (0.6, 0.8, 1.0)]


def maps(shapes, *, parallel=False, k=12, c=C):
    rng = np.random.default_rng(0)
    plan = (k,) if parallel else (k, k)
    est = [estimate_from_counts(rng.integers(0, 11, plan), 10, method="stub") for _ in c]
    return maps_from_estimates(
        est,
        theta=plan_grid(k),
        c=c,
        centers=approach_centers(shapes, c),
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


def test_save_figure_dpi_and_formats(tmp_path):
    from PIL import Image

    fig = Figure(figsize=(4.0, 3.0))
    fig.subplots().plot([0, 1], [0, 1])
    path = save_figure(fig, tmp_path / "f.png")
    with Image.open(path) as img:
        assert DEFAULT_DPI >= 150
        assert img.size == (4 * DEFAULT_DPI, 3 * DEFAULT_DPI)
        assert np.allclose(img.info["dpi"], DEFAULT_DPI, atol=0.5)
    with Image.open(save_figure(fig, tmp_path / "g.png", dpi=300)) as img:
        assert img.size == (1200, 900)
    assert save_figure(fig, tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
    assert b"<svg" in save_figure(fig, tmp_path / "f.svg").read_bytes()[:500]
    assert save_figure(fig, tmp_path / "vector", format="svg").read_bytes().find(b"<svg") >= 0
    with pytest.raises(InputError, match="figure format in png, pdf, svg, got 'jpg'"):
        save_figure(fig, tmp_path / "f.jpg")
    with pytest.raises(InputError, match="dpi >= 30"):
        save_figure(fig, tmp_path / "f.png", dpi=0)
    assert not (tmp_path / "f.jpg").exists()


def test_colormap_default_and_paper(shapes):
    ds = maps(shapes)
    assert plot_map(ds, center=0.0).get_cmap().name == "viridis"
    assert plot_map(ds, center=0.0, cmap="paper").get_cmap().name == "jet"
    par = maps(shapes, parallel=True)
    assert plot_parallel_map(par).get_cmap().name == "viridis"
    assert plot_parallel_map(par, cmap="cividis").get_cmap().name == "cividis"
    with pytest.raises(InputError, match="cmap: expected 'paper' or a matplotlib colormap"):
        plot_map(ds, center=0.0, cmap="no-such-map")


def test_map_cells_at_their_true_positions(shapes):
    ds = maps(shapes)
    mesh = plot_map(ds, center=0.0)
    xy = mesh.get_coordinates()  # (K + 1, K + 1, 2) cell corners
    theta = ds["theta1"].values
    np.testing.assert_allclose(xy[0, :, 0], angle_edges(theta))
    np.testing.assert_allclose((xy[0, 1:, 0] + xy[0, :-1, 0]) / 2, theta, atol=1e-12)  # centred
    np.testing.assert_allclose(
        angle_edges([0.0, 1.0, 3.0]), [-(2 * np.pi - 3) / 2, 0.5, 2.0, 3 + (2 * np.pi - 3) / 2]
    )
    # Parallel jaw, unevenly spaced centers: the mesh rows are the centers themselves.
    uneven = np.array([-1.0, -0.5, -0.1, 0.0, 0.1, 0.5, 1.0])
    par = maps(shapes, parallel=True, c=uneven)
    mesh = plot_parallel_map(par)
    rows = mesh.get_coordinates()[:, 0, 1]
    np.testing.assert_allclose(rows, uneven)
    values = mesh.get_array().reshape(mesh.get_coordinates().shape[:2])
    np.testing.assert_allclose(values[:, :-1], par["probability"].values)
    np.testing.assert_allclose(values[:, -1], values[:, 0])  # periodic in theta


def test_confidence_band_only_when_it_has_width(shapes):
    ds = maps(shapes, parallel=True)
    flat = ds.assign(lower=ds["probability"], upper=ds["probability"])
    ax = plot_parallel(flat, centers=[0.0])
    assert len(ax.collections) == 0
    assert any("no interval" in t.get_text() for t in ax.texts)
    ax = plot_parallel(ds, centers=[0.0])
    assert float((ds["upper"] - ds["lower"]).max()) > 0
    assert len(ax.collections) == 1
    assert any("confidence interval" in t.get_text() for t in ax.texts)


def test_contact_labels_do_not_collide(shapes):
    ax = plot_contacts(shapes[0], [0.0, 0.0], plan_grid(60))
    spots = np.array([t.get_position() for t in ax.texts])
    size = np.max(np.ptp(shapes[0].sample(200), axis=0))
    assert 4 <= len(spots) < 60
    gaps = np.hypot(*(spots[:, None] - spots[None]).transpose(2, 0, 1))
    assert gaps[np.triu_indices(len(spots), 1)].min() > 0.05 * size


def test_fit_chain_and_spline_distinguishable():
    mask = bottle_mask(1, size=96)
    contour = contour_from_image(mask)
    spline = fit_closed_spline(contour.points)[0]
    ax = plot_fit(mask, contour, spline)
    curve, chain = ax.lines
    assert curve.get_linestyle() == "-" and curve.get_marker() in ("None", "", None)
    assert chain.get_linestyle() == "None" and chain.get_marker() == "."
    assert curve.get_color() != chain.get_color()
    (inset,) = ax.child_axes
    (x0, x1), (y0, y1) = inset.get_xlim(), inset.get_ylim()
    assert x1 - x0 < 0.3 * np.ptp(contour.points[:, 0])  # a zoom, not the whole shape
    inside = (contour.points[:, 0] > x0) & (contour.points[:, 0] < x1)
    assert np.any(inside & (contour.points[:, 1] > y0) & (contour.points[:, 1] < y1))
    assert len(plot_fit(mask, contour, spline, zoom=False).child_axes) == 0
