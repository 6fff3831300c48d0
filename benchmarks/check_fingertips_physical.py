"""Check: no top plan's fingertip disc overlaps a shape of its class (issue 21, "physical").

Run:  .venv/bin/python benchmarks/check_fingertips_physical.py [--data DIR] [--classes a,b]
      [--shapes 8] [--centers 40]

For each MPEG-7 class (all by default): the parallel-jaw planner with fingertips of radius 3%
of the class's median size (pixels, each shape through its length scale), top 3 plans; for
each plan and each shape of the class, the fingertip discs at first touch are mapped to the
image, and the deepest object pixel inside a disc is reported (``depth = r - distance`` of the
nearest object pixel center).

The planner's shape is the smoothing spline of the blurred silhouette, not the mask: where the
blur rounds a sharp tip, the mask sticks out of the spline. The tolerance is therefore tied to
the fit: a disc may overlap the mask by ``max(1.5, 0.75 + e)`` px, where ``e`` is that shape's
largest distance of a mask outline pixel outside the spline (computed once per shape, before
and without any plan; 0.75 px covers pixel centers against a continuous outline). Separately,
each disc's gap to the spline itself (``distance - r``, >= -1e-3 px when the fingertip is
exact) is reported.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy.spatial import cKDTree
from skimage.measure import points_in_poly

from _common import default_data_dir
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.shape.images import read_mask
from planargrasp.uncertainty.shapes import ShapeSet

TOLERANCE_PX = 1.5  # a disc's overlap with the mask, at least ...
PIXEL_SLACK_PX = 0.75  # ... and the shape's fit excess plus this (pixel centers)
SPLINE_TOL_PX = 1e-3  # the disc against the spline itself


def size_px(shapes) -> float:
    out = []
    for a in shapes:
        pts = a.spline.evaluate(np.linspace(0, a.spline.period, 400, endpoint=False))
        out.append(np.linalg.norm(pts.max(0) - pts.min(0)) * np.sqrt(abs(np.linalg.det(a.matrix))))
    return float(np.median(out))


def fit_excess(aligned, mask: np.ndarray) -> float:
    """The largest distance (px) of a mask outline pixel center outside the shape's spline."""
    outline = aligned.to_image(
        aligned.spline.evaluate(np.linspace(0, aligned.spline.period, 4000, endpoint=False))
    )
    padded = np.pad(mask, 1)
    edge = mask & ~(padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
    pixels = np.argwhere(edge).astype(float)
    outside = ~points_in_poly(pixels, outline)
    if not outside.any():
        return 0.0
    return float(cKDTree(outline).query(pixels[outside])[0].max())


def deepest(
    name: str, folder: str, n_shapes: int, n_centers: int
) -> tuple[float, float, float, float, int]:
    """Fingertip radius (px), the worst disc's mask overlap and its tolerance, the smallest
    gap of a disc to the spline (px), and the number of plans."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shapes = load_class(folder, name)[:n_shapes]
    scales = ShapeSet.from_aligned(shapes).length_scale
    radius = 0.03 * size_px(shapes)
    res = plan_grasps(
        shapes,
        gripper=Gripper.parallel(finger_radius=radius),
        top=3,
        rng=0,
        search=PlanSearch(n_centers=n_centers, mc_samples=0, threads=1),
    )
    masks = [read_mask(a.source) for a in shapes]
    tolerance = [
        max(TOLERANCE_PX, PIXEL_SLACK_PX + fit_excess(a, m))
        for a, m in zip(shapes, masks, strict=True)
    ]
    worst, worst_tol, gap = -np.inf, TOLERANCE_PX, np.inf
    for plan in res.plans:
        theta = np.array([plan.theta1, plan.theta2])
        for a, scale, mask, tol in zip(shapes, scales, masks, tolerance, strict=True):
            hit = contacts_from_rays(a.spline, plan.center, theta, radius=radius * scale)
            rows, cols = np.nonzero(mask)
            outline = a.to_image(
                a.spline.evaluate(np.linspace(0, a.spline.period, 4000, endpoint=False))
            )
            for f in np.flatnonzero(hit.hit):
                u = np.array([np.cos(theta[f]), np.sin(theta[f])])
                rc = a.to_image((plan.center + hit.distance[f] * u)[None])[0]
                depth = radius - np.min(np.hypot(rows - rc[0], cols - rc[1]))
                if depth - tol > worst - worst_tol:
                    worst, worst_tol = depth, tol
                gap = min(gap, np.min(np.hypot(*(outline - rc).T)) - radius)
    return radius, float(worst), float(worst_tol), float(gap), len(res.plans)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--classes", default=None, help="comma-separated (default: all)")
    ap.add_argument("--shapes", type=int, default=8, help="shapes per class")
    ap.add_argument("--centers", type=int, default=40, help="lattice centers")
    args = ap.parse_args()
    from pathlib import Path

    names = (
        args.classes.split(",")
        if args.classes
        else sorted({p.stem.rsplit("-", 1)[0] for p in Path(args.data).glob("*-*.*")})
    )
    print(
        "| class | fingertip radius (px) | deepest pixel in a disc (px) | its tolerance (px) | "
        "smallest gap to the spline (px) | plans | ok |"
    )
    print("|---|---|---|---|---|---|---|")
    bad = flat = 0
    t0 = time.perf_counter()
    for name in names:
        r, depth, tol, gap, n = deepest(name, args.data, args.shapes, args.centers)
        ok = depth <= tol and gap >= -SPLINE_TOL_PX
        bad += not ok
        flat += depth > TOLERANCE_PX
        print(
            f"| {name} | {r:.2f} | {depth:.2f} | {tol:.2f} | {gap:.4f} | {n} | "
            f"{'yes' if ok else 'NO'} |",
            flush=True,
        )
    print(
        f"{len(names) - bad} of {len(names)} classes within the fit-tied tolerance and "
        f"{SPLINE_TOL_PX} px of the spline; {len(names) - flat} within a flat {TOLERANCE_PX} px "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    extra = f" --classes {args.classes}" if args.classes else ""
    print(
        f"command: .venv/bin/python benchmarks/check_fingertips_physical.py --shapes "
        f"{args.shapes} --centers {args.centers}{extra}"
    )


if __name__ == "__main__":
    main()
