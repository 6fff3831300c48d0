"""
Probability map of a class, checked by Monte Carlo
==================================================

For a class of shapes (here: bottles) and an approach center, the exact-grid estimator computes
P(force closure) for every pair of finger directions ``(theta1, theta2)`` at once: the closure
indicator on the direction torus, averaged over the shapes and convolved with the execution
noise (variance 0.05 rad^2 per finger). A few plans are then checked with the Monte Carlo
estimator, which samples the noise and reports a Wilson interval.
"""

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.maps import probability_maps
from planargrasp.report.mapplot import plot_map
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.shapes import ShapeSet

OUT = Path(os.environ.get("PLANARGRASP_EXAMPLES_OUT", "."))
# PLANARGRASP_DATA (the documentation build sets it), else ../shared/data/mpeg7 beside the repo.
DATA = Path(os.environ.get("PLANARGRASP_DATA") or Path(__file__).parents[2] / "shared/data/mpeg7")

with tempfile.TemporaryDirectory() as tmp:
    folder = DATA if DATA.is_dir() else write_class(tmp, "bottle", n=8, rng=0)[0].parent
    bottles = ShapeSet.from_aligned(load_class(folder, "bottle"))

# %%
# The map at the class's center of mass (c = 0), 120 directions 3 degrees apart (the plans
# below lie on grid nodes).
fingers = Gripper.independent(variance=0.05)
ds = probability_maps(
    bottles, [0.0], gripper=fingers, metric=Metric.closure(mu=1.0), resolution=120
)
center = [float(ds["center_x"][0]), float(ds["center_y"][0])]
print(f"{len(bottles)} bottles, map {ds.sizes['theta1']} x {ds.sizes['theta2']} at c = 0")
print(f"discretization error (K vs K/2): {float(ds['discretization_error'][0]):.3f}")

# %%
# Four plans: across the body, along the axis, a diagonal, and "across" with the second finger
# turned by 45 degrees (on the slope of the map's high-probability region).
plans = {
    "across": (np.pi / 2, 3 * np.pi / 2),
    "along": (0.0, np.pi),
    "diagonal": (np.pi / 4, 5 * np.pi / 4),
    "skewed": (np.pi / 2, 3 * np.pi / 2 + np.pi / 4),
}
t1, t2 = np.array(list(plans.values())).T
mc = estimate_mc(bottles, center, t1, t2, gripper=fingers, n_samples=100, rng=0)
grid = ds["probability"].isel(center=0).interp(theta1=t1, theta2=t2, method="nearest")
grid = np.diag(grid.values)
print(f"{'plan':>9} {'theta1':>7} {'theta2':>7}   grid   Monte Carlo (95% Wilson)")
for k, name in enumerate(plans):
    print(
        f"{name:>9} {t1[k]:7.3f} {t2[k]:7.3f}  {grid[k]:.3f}  "
        f"{mc.probability[k]:.3f} [{mc.lower[k]:.3f}, {mc.upper[k]:.3f}]"
    )

# %%
# Left: the map with the four plans. Right: grid value against the Monte Carlo interval.
fig, (ax, ax_c) = plt.subplots(
    1, 2, figsize=(10, 4.2), width_ratios=[1.25, 1], layout="constrained"
)
plot_map(ds, center=0.0, ax=ax)
for k, name in enumerate(plans):
    ax.plot(t1[k], t2[k], "osD^"[k], color=f"C{k}", mec="w", ms=9, label=name, clip_on=False)
ax.legend(fontsize="x-small", loc="upper left", framealpha=0.8)
ax.set_title(f"P(force closure) at the center of mass, {len(bottles)} bottles", fontsize="small")
x = np.arange(len(plans))
err = np.vstack([mc.probability - mc.lower, mc.upper - mc.probability])
ax_c.errorbar(
    x - 0.08,
    mc.probability,
    yerr=err,
    fmt="o",
    color="k",
    capsize=4,
    label="Monte Carlo, 95% Wilson interval",
)
ax_c.plot(x + 0.08, grid, "D", color="tab:red", label="exact grid")
ax_c.set(xticks=x, xticklabels=list(plans), ylim=(-0.02, 1.02), ylabel="P(force closure)")
n_shapes, n_noise = mc.extra["n_shapes"], mc.extra["n_samples_per_shape"]
ax_c.set_title(f"Monte Carlo: {n_shapes} shapes x {n_noise} noise draws per plan", fontsize="small")
ax_c.legend(fontsize="x-small", loc="lower right")
ax_c.grid(alpha=0.3)
fig.savefig(OUT / "plot_probability_map.png", dpi=150)
