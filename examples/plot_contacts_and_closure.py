"""
Finger contacts and force closure
=================================

A finger approaching the approach center along direction ``theta`` touches the shape at the
outermost crossing of its line with the outline (`contacts.contacts_from_rays`), where the
inward normal is known exactly from the spline. Two frictional contacts are in force closure
when the segment between them lies inside both friction cones, of half-angle ``atan(mu)``
about the inward normals (`closure.force_closure`).
"""

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Wedge

from planargrasp.grasp.closure import force_closure
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.planning.centers import typical_shape
from planargrasp.report.plot import plot_shape
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class

OUT = Path(os.environ.get("PLANARGRASP_EXAMPLES_OUT", "."))
# PLANARGRASP_DATA (the documentation build sets it), else ../shared/data/mpeg7 beside the repo.
DATA = Path(os.environ.get("PLANARGRASP_DATA") or Path(__file__).parents[2] / "shared/data/mpeg7")

# %%
# A typical bottle of the class (aligned: centroid at 0, neck toward +x, sqrt(lambda1) = 1).
with tempfile.TemporaryDirectory() as tmp:
    folder = DATA if DATA.is_dir() else write_class(tmp, "bottle", n=8, rng=0)[0].parent
    splines = [a.spline for a in load_class(folder, "bottle")]
shape = splines[typical_shape(splines)]

# %%
# Eight fingers aim at a center slightly toward the neck; mu = 0.5 (cones of +-26.6 degrees).
mu = 0.5
center = np.array([0.25, 0.0])
theta = 2 * np.pi * np.arange(8) / 8
hit = contacts_from_rays(shape, center, theta)
closes = force_closure(hit.point[:, None], hit.normal[:, None], hit.point, hit.normal, mu=mu)
pairs = [(i, j) for i in range(len(theta)) for j in range(i + 1, len(theta)) if closes[i, j]]
print(f"{int(hit.hit.sum())} of {len(theta)} fingers touch the shape")
print(f"pairs in force closure at mu = {mu}: " + ", ".join(f"{i + 1}-{j + 1}" for i, j in pairs))

# %%
# Left: contacts, inward normals, friction cones and the closing pairs (green segments).
# Right: the closure matrix of all pairs (symmetric: the fingers are interchangeable).
fig, (ax, ax_m) = plt.subplots(1, 2, figsize=(11, 3.9), width_ratios=[2.4, 1], layout="constrained")
plot_shape(shape, ax=ax, lw=1.5)
half = np.degrees(np.arctan(mu))
for p, n in zip(hit.point, hit.normal, strict=True):
    ax.plot(*np.c_[center, p], color="0.5", lw=0.6, ls=":")
    a = np.degrees(np.arctan2(n[1], n[0]))
    ax.add_patch(Wedge(p, 0.32, a - half, a + half, color="tab:blue", alpha=0.2, lw=0))
    ax.arrow(*p, *(0.22 * n), color="tab:blue", width=0.006, head_width=0.035)
for i, j in pairs:
    ax.plot(*np.c_[hit.point[i], hit.point[j]], color="tab:green", lw=1.8)
ax.plot(*hit.point.T, "o", color="k", ms=4)
labels = hit.point - 0.12 * hit.normal  # finger numbers just outside the contacts
for k, q in enumerate(labels):
    ax.text(*q, str(k + 1), ha="center", va="center", fontsize=9, fontweight="bold")
ax.update_datalim(labels)
ax.autoscale_view()
ax.plot(*center, "*", color="tab:red", ms=13, mec="k")
handles = [
    Line2D([], [], marker="*", color="tab:red", mec="k", ms=10, ls="", label="approach center"),
    Line2D([], [], color="tab:blue", marker=r"$\rightarrow$", ls="", label="inward normal"),
    Patch(color="tab:blue", alpha=0.2, label=f"friction cone, mu = {mu}"),
    Line2D([], [], color="tab:green", lw=1.8, label="pair in force closure"),
]
ax.legend(
    handles=handles,
    fontsize="x-small",
    loc="upper center",
    bbox_to_anchor=(0.5, -0.12),
    ncol=4,
    frameon=False,
)
ax.set_title("8 fingers aimed at the center: contacts and cones", fontsize="small")

ax_m.imshow(closes, cmap="Greens", vmin=0, vmax=1.3)
ax_m.set(xticks=range(8), yticks=range(8), xticklabels=range(1, 9), yticklabels=range(1, 9))
ax_m.set(xlabel="finger j", ylabel="finger i")
ax_m.set_title("force_closure(i, j): green = closes", fontsize="small")
fig.savefig(OUT / "plot_contacts_and_closure.png", dpi=150)
