"""
Best parallel-jaw grasp of a key
================================

A parallel-jaw gripper has one actuator: the second jaw sits opposite the first,
``theta2 = theta1 + pi`` (Eq. 16), so a plan is one jaw direction per approach center. The
exact-grid estimator gives P(force closure) for every jaw direction at three centers on the
class's principal axis (offsets in units of ``sqrt(lambda1)``; + points to the key's teeth);
the best plan is then checked by Monte Carlo.
"""

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.centers import typical_shape
from planargrasp.planning.maps import best_plans, probability_maps
from planargrasp.report.mapplot import plot_parallel
from planargrasp.report.plot import plot_contacts
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.shapes import ShapeSet

OUT = Path(os.environ.get("PLANARGRASP_EXAMPLES_OUT", "."))
# PLANARGRASP_DATA (the documentation build sets it), else ../shared/data/mpeg7 beside the repo.
DATA = Path(os.environ.get("PLANARGRASP_DATA") or Path(__file__).parents[2] / "shared/data/mpeg7")

with tempfile.TemporaryDirectory() as tmp:
    folder = DATA if DATA.is_dir() else write_class(tmp, "key", n=8, rng=0)[0].parent
    keys = ShapeSet.from_aligned(load_class(folder, "key"))

# %%
# Jaw directions every 2 degrees at the head side, the center of mass and the teeth side.
c = [-0.5, 0.0, 0.5]
jaw = Gripper.parallel(variance=0.05)
ds = probability_maps(keys, c, gripper=jaw, metric=Metric.closure(mu=1.0), resolution=180)
top = best_plans(ds, top=1).isel(rank=0)
for k, value in enumerate(c):
    print(
        f"c = {value:+.1f}: best jaw direction {float(top['theta1'][k]):.3f} rad,"
        f" P = {float(top['probability'][k]):.3f}"
    )

# %%
# The best plan over all three centers, checked with 20 x 50 Monte Carlo draws per shape.
i = int(np.argmax(top["probability"].values))
best_c, theta1 = c[i], float(top["theta1"][i])
center = [float(top["center_x"][i]), float(top["center_y"][i])]
mc = estimate_mc(keys, center, theta1, theta1 + np.pi, gripper=jaw, n_samples=50, rng=0)
print(
    f"best: c = {best_c:+.1f}, theta1 = {theta1:.3f} rad, grid P = "
    f"{float(top['probability'][i]):.3f}, Monte Carlo {float(mc.probability):.3f} "
    f"[{float(mc.lower):.3f}, {float(mc.upper):.3f}] (n = {mc.n_samples})"
)

# %%
# Left: a typical key with the best jaw pair. Right: the curves, the best plan's interval.
fig, (ax_s, ax) = plt.subplots(1, 2, figsize=(11, 4.2), width_ratios=[1, 1.3], layout="constrained")
shape = keys.shapes[typical_shape(keys)]
plot_contacts(shape, center, [theta1], parallel=True, annotate=False, ax=ax_s)
jaws = contacts_from_rays(shape, center, [theta1, theta1 + np.pi]).point
u = np.array([np.cos(theta1), np.sin(theta1)])
for p, side in zip(jaws, (1, -1), strict=True):  # a jaw plate at each contact
    plate = p + side * 0.05 * u + np.outer([-0.3, 0.3], [-u[1], u[0]])
    ax_s.plot(*plate.T, color="tab:purple", lw=4, solid_capstyle="butt")
axis_pts = np.array(
    [[float(x), float(y)] for x, y in zip(ds["center_x"], ds["center_y"], strict=True)]
)
ax_s.plot(*axis_pts.T, "o", color="0.4", ms=4, zorder=0, label="centers c = -0.5, 0, +0.5")
ax_s.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.08), frameon=False)
ax_s.set_title(f"best jaw pair at c = {best_c:+.1f}: theta1 = {theta1:.2f} rad", fontsize="small")
plot_parallel(ds, ax=ax)
ax.errorbar(
    theta1,
    float(mc.probability),
    yerr=[[float(mc.probability - mc.lower)], [float(mc.upper - mc.probability)]],
    fmt="*",
    color="k",
    ms=10,
    capsize=4,
    label="best plan, Monte Carlo 95%",
)
ax.legend(
    fontsize="x-small",
    loc="center left",
    bbox_to_anchor=(1, 0.5),
    title=r"center c ($\sqrt{\lambda_1}$)",
    title_fontsize="x-small",
)
ax.set_ylim(0, 1.02)
ax.set_title(f"parallel jaw, {len(keys)} keys, mu = 1, variance 0.05 rad$^2$", fontsize="small")
fig.savefig(OUT / "plot_best_parallel_jaw.png", dpi=150)
