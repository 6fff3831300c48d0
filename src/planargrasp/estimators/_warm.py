"""The first run's kernel compilation, split over two processes.

A fresh install (or an edited kernel source) has no Numba cache. Compiling the kernels of one
``map`` took about 17 s of one core: reading, cleaning and tracing the images (about 4.5 s),
the fit (2 s), the contacts (ray tracing, span bins, the subdivision plan and the node fill,
about 5.5 s) and the accumulation (edge flags and the cell-area kernel, about 5 s); a ``plan``
adds the multi-center planner's kernels (``_multi_kernels``, the Monte Carlo rays: about as
much again). The image kernels are off the first run's path: on a cold cache the images are
read with SciPy and scikit-image, bit for bit the same (`planargrasp.shape._image_ops`), and
the image kernels are compiled after the command, in a detached process, for the next run.

`compiling_in_parallel` starts a child process (``python -m planargrasp.estimators._warm
GRIPPER [plan]``, `child_kernels`) that compiles, for a map, the tangent directions, the
subdivision plan, the node fill and the accumulation kernels, for a plan the planner's kernels
(`planner_kernels`: the turning profile, the contacts of its maps with the node fill, the
maps' local maxima and the rays of per-ray origins), on inputs of the real types, while this
process reads and fits the images, compiling the fit on first use, then the span bins and the
ray kernels (for a map also the turning profile: `parent_kernels`; for a plan, before the
images, the tangent directions, the subdivision plan and the accumulation, which the child's
planner reaches later and then loads); it then waits for the child. Both write the on-disk
cache, which the rest of the computation loads (Numba looks a kernel up in the cache when it
is first called, so whichever process is second loads what the other compiled). The
planner's kernels call the grid path's specialisations of the ray and node kernels (the same
array types: read-only control points and profiles, int64 settings), so each is compiled
once, by one side. If the child fails, or is late, nothing is lost: what it has not cached is
compiled here on first use, as without the split.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Split",
    "accumulation_kernels",
    "child_kernels",
    "compile_split",
    "compiling_in_parallel",
    "parent_kernels",
    "planner_kernels",
]

_K = 16  # directions of the warm-up calls (the kernels' types do not depend on K)


def _circle():
    """A closed spline on an ellipse's points, without a fit (whose kernels the parent compiles)."""
    from planargrasp.shape.spline import ClosedBSpline

    t = 2 * np.pi * np.arange(24) / 24
    return ClosedBSpline(np.stack([np.cos(t), 0.7 * np.sin(t)], axis=-1), period=1.0)


def child_kernels(gripper: str, *, planner: bool = False) -> None:
    """The child's half: the node kernels (`node_kernels`) and the accumulation (the turning
    profile is the parent's); for a plan (``planner``), the planner's kernels
    (`planner_kernels`: the turning profile, the multi-center maps' contacts and node fill,
    their local maxima and the rays of per-ray origins; the tangent directions, subdivision
    plan and accumulation, which the parent compiles first, are loaded here when cached in
    time).

    Parameters
    ----------
    gripper : {"independent", "parallel"}
    planner : bool

    Returns
    -------
    None
    """
    if planner:  # the node kernels and the accumulation are the parent's: loaded here
        planner_kernels(gripper)
        return
    spline = _circle()  # the span bins are the parent's (it traces first, then needs these)
    node_kernels(spline, _profile_stand_in(spline))
    accumulation_kernels(gripper)


def _profile_stand_in(spline) -> np.ndarray:
    """A stand-in for the turning profile of ``spline`` (`_grid_nodes.shape_profile`:
    read-only, one value per sample and one more), whose kernel another call compiles: the
    types are what counts here."""
    from planargrasp.estimators._node_kernels import TURNING_SAMPLES

    profile = np.zeros(spline.polys.shape[0] * TURNING_SAMPLES + 1)
    profile.flags.writeable = False
    return profile


def planner_kernels(gripper: str) -> None:
    """Compile (or load) what `planargrasp.planning.planner.plan_grasps` adds to a map's kernels.

    A small plan (two ellipses, 36 directions, 5 centers, refinement and 4 Monte Carlo draws)
    of ``gripper``: the multi-center maps and contacts, their local maxima and the Monte Carlo
    rays, with the argument types of a real plan. The rays of per-ray origins are this
    process's alone (`planargrasp.shape._kernels.general_hits_serial`, which a plan's
    refinement also traces): it reaches
    them at its end, and the parent, which waits for it, loads them.

    Parameters
    ----------
    gripper : {"independent", "parallel"}

    Returns
    -------
    None
    """
    import warnings

    from planargrasp.grasp.gripper import Gripper
    from planargrasp.planning.planner import PlanSearch, plan_grasps
    from planargrasp.shape.spline import ClosedBSpline
    from planargrasp.uncertainty.shapes import ShapeSet

    t = 2 * np.pi * np.arange(24) / 24
    shapes = ShapeSet(
        [
            ClosedBSpline(np.stack([np.cos(t), b * np.sin(t)], axis=-1), period=1.0)
            for b in (0.6, 0.7)
        ]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan_grasps(
            shapes,
            gripper=Gripper.from_name(gripper),
            resolution=36,
            top=1,
            rng=0,
            search=PlanSearch(n_centers=5, mc_samples=4),
        )


def node_kernels(spline, profile: np.ndarray, *, fill: bool = True) -> None:
    """Compile (or load) the tangent directions, the subdivision plan and the node fill.

    Called as `planargrasp.estimators._grid_nodes.grid_contacts` calls them, on contacts of
    the real types made up without tracing (the ray kernels are the parent's). The planner's
    `planargrasp.estimators._multi_kernels.shape_center_contacts` calls the same
    specialisations.

    Parameters
    ----------
    spline : ClosedBSpline
    profile : (n, TURNING_SAMPLES) float ndarray
        The spline's `planargrasp.estimators._grid_nodes.shape_profile`.
    fill : bool
        Also the node fill (False: only the tangent directions and the subdivision plan).

    Returns
    -------
    None
    """
    from planargrasp.estimators._node_kernels import (
        JUMP_SPLIT,
        MAX_SPLIT,
        TANGENT_BRACKETS,
        TURN,
        TURNING_SAMPLES,
        fill_nodes,
        plan_nodes,
    )
    from planargrasp.estimators._profiles import tangency_angles

    center = np.zeros(2)
    k = _K
    theta = 2 * np.pi * np.arange(k) / k
    point = np.stack([np.cos(theta), 0.7 * np.sin(theta)], axis=-1)
    normal = point / np.linalg.norm(point, axis=-1, keepdims=True)
    s = spline.period * np.arange(k) / k
    tangents = tangency_angles(spline.polys, center[0], center[1], TANGENT_BRACKETS)
    for parallel in (False, True):
        nsub, jump, start, n_nodes = plan_nodes(
            k,
            s,
            tangents,
            profile,
            TURNING_SAMPLES,
            spline.knot_spacing,
            parallel,
            TURN,
            MAX_SPLIT,
            JUMP_SPLIT,
        )
        if not fill:
            continue
        fill_nodes(
            spline.polys,
            spline.period,
            center[0],
            center[1],
            point,
            normal,
            s,
            nsub,
            jump,
            start,
            n_nodes,
        )


def accumulation_kernels(gripper: str, *, planner: bool = False) -> None:
    """Compile (or load) the accumulation kernels of ``gripper`` on inputs of the real types.

    Parameters
    ----------
    gripper : {"independent", "parallel"}
    planner : bool
        The planner's accumulation of independent fingers
        (`planargrasp.estimators._multi_kernels.accumulate_center`, the same row kernels in a
        kernel of its own, with the types `center_map` passes), not the grid path's.

    Returns
    -------
    None
    """
    from planargrasp.estimators._accumulation import accumulate_independent
    from planargrasp.estimators._grid_kernels import accumulate_parallel
    from planargrasp.estimators._grid_maps import _BLOCK
    from planargrasp.estimators._multi_kernels import accumulate_center

    k = _K
    theta = 2 * np.pi * np.arange(k) / k
    pt = np.ascontiguousarray(np.stack([np.cos(theta), np.sin(theta)], axis=-1)[None])
    nr = np.ascontiguousarray(-pt)
    nsub = np.ones((1, k), dtype=np.int64)
    start = np.full((1, k), -1, dtype=np.int64)
    qp = np.zeros((0, 2))
    qn = np.zeros((0, 2))
    weight = np.ones(1)
    if gripper == "parallel":
        accumulate_parallel(pt, nr, nsub, start, qp, qn, 1.0, weight, np.zeros(k), np.zeros(k))
    elif planner:
        raw, cell = np.zeros((k, k)), np.zeros((k, k))
        accumulate_center(pt, nr, nsub, start, qp, qn, 1.0, weight, raw, cell, _BLOCK)
    else:
        raw, cell = np.zeros((k, k)), np.zeros((k, k))
        accumulate_independent(
            pt, nr, nsub, start, qp, qn, 1.0, weight, raw, cell, block=_BLOCK, threads=False
        )


@dataclass
class Split:
    """The state of `compiling_in_parallel`: ``child_ok`` once the child compiled its half."""

    child_ok: bool = False


@contextlib.contextmanager
def compiling_in_parallel(
    gripper: str, *, planner: bool = False, timeout: float = 300.0
) -> Iterator[Split]:
    """Compile a grid map's kernels on two cores around the caller's first map.

    The child process (`child_kernels`) starts when the block starts; the block runs (reading
    and fitting the images, the first contacts: their kernels compile here meanwhile); at its
    end this process waits for the child. On an error in the block, or after ``timeout``
    seconds of waiting, the child is stopped (what it did not cache compiles here on use).

    Parameters
    ----------
    gripper : {"independent", "parallel"}
        The accumulation kernels the child compiles.
    planner : bool
        For a plan: the child compiles the planner's kernels (`planner_kernels`); this process
        compiles the tangent directions, the subdivision plan (`node_kernels` without the
        fill) and the accumulation (`accumulation_kernels`) before the block, so that the
        child's planner, which reaches them later in its maps, finds them cached, and the
        caller the rest (`parent_kernels` with ``gripper``).
    timeout : float
        Seconds to wait for the child after the block.

    Yields
    ------
    Split
        ``child_ok`` is set when the block ends.
    """
    split = Split()
    child = subprocess.Popen(
        [sys.executable, "-m", "planargrasp.estimators._warm", gripper, *["plan"] * planner],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"},
    )
    try:
        if planner:  # first: the child's planner reaches them later and then loads them
            spline = _circle()
            # The node fill is the child's (it comes next in its planner): the two halves even
            node_kernels(spline, _profile_stand_in(spline), fill=False)
            accumulation_kernels(gripper, planner=True)
        yield split
        split.child_ok = child.wait(timeout=timeout) == 0
    except subprocess.TimeoutExpired:
        pass
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


def compile_split(gripper: str, *, planner: bool = False, timeout: float = 300.0) -> bool:
    """Compile every kernel of a grid map (or a plan) of ``gripper``, on two cores (nothing else
    runs).

    Parameters
    ----------
    gripper : {"independent", "parallel"}
    planner : bool
        Also the planner's kernels (`planner_kernels`).
    timeout : float

    Returns
    -------
    bool
        Whether the child compiled its half.
    """
    with compiling_in_parallel(gripper, planner=planner, timeout=timeout) as split:
        parent_kernels(gripper if planner else None)
    return split.child_ok


def parent_kernels(gripper: str | None = None) -> None:
    """The parent's half: the fit (compiled already when images were read and fitted), the
    turning profile and the contact kernels (span bins, ray tracing; the subdivision plan and
    node fill are the child's); with ``gripper`` (a plan's split) the fit and the rays from one
    center (as the pose ranking traces them; their span bins and ray helpers the child's
    planner compiles first, the same specialisations, and this process loads). The subdivision
    plan and the accumulation are compiled before, as `compiling_in_parallel` starts; the
    maps' local maxima and the rays of per-ray origins (the Monte Carlo check's) are the
    child's: its planner reaches them at its end, where this process would compile them too.

    Parameters
    ----------
    gripper : {"independent", "parallel"}, optional

    Returns
    -------
    None
    """
    from planargrasp.estimators._grid_nodes import grid_contacts, shape_profile
    from planargrasp.grasp.contacts import contacts_from_rays
    from planargrasp.shape.analytic import ellipse_points
    from planargrasp.shape.fit import fit_closed_spline

    fit_closed_spline(ellipse_points(1.0, 0.7).points, n_ctrl=24)
    spline = _circle()
    if gripper is None:
        for parallel in (False, True):
            grid_contacts(spline, np.zeros(2), (_K, _K // 2), parallel, shape_profile(spline))
        return
    contacts_from_rays(spline, np.zeros(2), 2 * np.pi * np.arange(_K) / _K)  # the pose ranking's


if __name__ == "__main__":
    child_kernels(
        sys.argv[1] if len(sys.argv) > 1 else "independent", planner="plan" in sys.argv[2:]
    )
