"""
Fit a spline to a silhouette
============================

The first stage of the pipeline: a silhouette image becomes a clean mask (largest component,
holes filled), is blurred with a binomial filter, traced at the half level into a sub-pixel
boundary chain (counter-clockwise, x right, y up) and fitted with a smoothing periodic cubic
B-spline. The fit error is the orthogonal distance from the chain to the spline, in pixels.
"""

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from planargrasp.report.plot import plot_fit
from planargrasp.shape.contour import contour_from_image
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.images import read_mask
from planargrasp.shape.masks import blur_mask, clean_mask
from planargrasp.shape.synthetic import write_class

OUT = Path(os.environ.get("PLANARGRASP_EXAMPLES_OUT", "."))
# PLANARGRASP_DATA (the documentation build sets it), else ../shared/data/mpeg7 beside the repo.
DATA = Path(os.environ.get("PLANARGRASP_DATA") or Path(__file__).parents[2] / "shared/data/mpeg7")

# %%
# One bottle: from the MPEG-7 folder, or a seeded synthetic one when the folder is missing.
with tempfile.TemporaryDirectory() as tmp:
    path = DATA / "bottle-01.png"
    if not path.is_file():
        path = write_class(tmp, "bottle", n=1, rng=0)[0]
    mask = clean_mask(read_mask(path), source=path.name)

# %%
# Blur (order 4: a binomial kernel of 5 taps, sigma = 1 px), trace at 0.5, fit.
silhouette = blur_mask(mask, order=4)
contour = contour_from_image(silhouette, level=0.5)
spline, report = fit_closed_spline(contour.points, smoothing=1e-3)

print(f"{path.name}: {mask.shape[1]} x {mask.shape[0]} px, {int(mask.sum())} object pixels")
print(f"chain: {contour.n_points} points, area {contour.area:.1f} px^2")
print(f"spline: {report.n_ctrl} control points, area {spline.area:.1f} px^2")
print(f"fit error: max {report.max_error:.3f} px, rms {report.rms_error:.3f} px")

# %%
# Left: the blurred image (in the mask's frame) with the half-level chain. Middle: the fit over
# the mask. Right: a close-up of the top, where pixels, chain and spline can be told apart.
fig, axes = plt.subplots(1, 3, figsize=(10, 5.2), width_ratios=[1, 1, 1.5], layout="constrained")
h, w = mask.shape
dr, dc = silhouette.offset
hp, wp = silhouette.image.shape
extent = (-dc - 0.5, wp - dc - 0.5, h - hp + dr - 0.5, h - 1 + dr + 0.5)
axes[0].imshow(silhouette.image, cmap="gray", extent=extent, interpolation="nearest")
axes[0].plot(*contour.points.T, color="tab:orange", lw=0.8)
axes[0].set_title("blurred mask, chain at 0.5", fontsize="small")
for ax in axes[1:]:
    plot_fit(mask, contour, spline, ax=ax)
lo, hi = contour.points.min(axis=0) - 8, contour.points.max(axis=0) + 8
axes[0].set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal")
axes[1].get_legend().remove()
axes[1].set_title(f"spline fit: max error {report.max_error:.2f} px", fontsize="small")
top = contour.points[contour.points[:, 1].argmax()]
axes[2].set(xlim=(top[0] - 12, top[0] + 12), ylim=(top[1] - 18, top[1] + 3))
axes[2].set_title("close-up of the top", fontsize="small")
fig.savefig(OUT / "plot_fit_silhouette.png", dpi=150)
