"""
Three continuous shape models
=============================

When the shape is known only approximately, the estimators average over a shape distribution.
Besides a finite class of silhouettes there are three continuous models, each with
``sample(n, rng=...)``:

* `AffineShapeSpace` (Eqs. 4-5): the base outline seen through a random affine camera,
  control points ``a = W q`` with a Gaussian ``q`` around the identity;
* `MatchingErrorModel` (Figs. 1-2): keypoints matched with Gaussian error, the least-squares
  affine fit inverted onto the outline;
* `PCAShapeModel`: Gaussian weights on the principal modes of a class of aligned outlines.
"""

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planargrasp.planning.centers import typical_shape
from planargrasp.report.plot import plot_shape
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.affine_space import IDENTITY_Q, AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel

OUT = Path(os.environ.get("PLANARGRASP_EXAMPLES_OUT", "."))
# PLANARGRASP_DATA (the documentation build sets it), else ../shared/data/mpeg7 beside the repo.
DATA = Path(os.environ.get("PLANARGRASP_DATA") or Path(__file__).parents[2] / "shared/data/mpeg7")

with tempfile.TemporaryDirectory() as tmp:
    folder = DATA if DATA.is_dir() else write_class(tmp, "bottle", n=8, rng=0)[0].parent
    splines = [a.spline for a in load_class(folder, "bottle")]
base = splines[typical_shape(splines)]

# %%
# Affine camera: small random scales and shears (sd 0.08) and translations (sd 0.05).
sd = np.array([0.05, 0.05, 0.08, 0.08, 0.08, 0.08, 0.0, 0.0])
affine = AffineShapeSpace(base, mean=IDENTITY_Q, cov=np.diag(sd**2))

# %%
# Matching errors: six keypoints on the outline, matched with an error of sd 0.1 (shape units).
keypoints = base.evaluate(base.period * np.arange(6) / 6)
matching = MatchingErrorModel(base, keypoints, noise_sigma=0.1)

# %%
# PCA of the whole class, keeping the modes that explain 95% of its variance.
pca = PCAShapeModel.fit(splines, n_ctrl=48, explained=0.95)
ratios = ", ".join(f"{r:.2f}" for r in pca.explained_variance_ratio[:4])
print(f"PCA: {len(pca.variances)} modes of {len(splines)} shapes; first ratios {ratios}")

models = {
    "affine shape space": (affine, base, "base shape"),
    "matching errors": (matching, matching.front_view, "base shape"),
    "PCA of the class": (pca, pca.mean_shape, "class mean"),
}
fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for ax, (title, (model, reference, what)) in zip(axes, models.items(), strict=True):
    samples = model.sample(12, rng=1)
    areas = np.array([s.area for s in samples])
    print(
        f"{title:>30}: area {reference.area:.3f} -> samples {areas.mean():.3f} +- {areas.std():.3f}"
    )
    for k, s in enumerate(samples):
        plot_shape(s, ax=ax, color=plt.cm.viridis(k / len(samples)), lw=0.8, alpha=0.8)
    plot_shape(reference, ax=ax, color="k", lw=2.2)
    ax.set_title(f"{title}: 12 samples (color) and the {what} (black)", fontsize="small")
axes[1].plot(*keypoints.T, "o", color="tab:red", mec="k", ms=7, label="matched keypoints")
axes[1].legend(fontsize="x-small", loc="center", frameon=False)
fig.savefig(OUT / "plot_shape_models.png", dpi=150)
