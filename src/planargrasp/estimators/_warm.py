"""The first run's kernel compilation, split over two processes.

A fresh install (or an edited kernel source) has no Numba cache, and compiling the kernels of
one grid map takes about 17 s of one core. They fall into two independent halves of similar
cost: the contact kernels (ray tracing, span bins, the subdivision plan and the node fill,
about 9 s) and the accumulation kernels (edge flags and the cell-area kernel, about 8 s).
`compiling_in_parallel` compiles the contact half in a child process (`contact_kernels`, run
as ``python -m planargrasp.estimators._warm``) while this process loads and fits the images,
then compiles the accumulation half on inputs of the same types (`accumulation_kernels`) and
waits for the child; both write the
on-disk cache, which the computation that follows then loads. On two cores the first run's
compilation takes about half as long. If the child fails, nothing is lost: whatever it did not
cache is compiled here on first use, as without the split.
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
    "compile_split",
    "compiling_in_parallel",
    "contact_kernels",
]

_K = 16  # directions of the warm-up calls (the kernels' types do not depend on K)


def _circle():
    from planargrasp.shape.analytic import ellipse_points
    from planargrasp.shape.fit import fit_closed_spline

    return fit_closed_spline(ellipse_points(1.0, 0.7).points, n_ctrl=24)[0]


def contact_kernels() -> None:
    """Compile (or load) the contact kernels of a grid map: both grippers, a map and its K/2.

    Returns
    -------
    None
    """
    from planargrasp.estimators._grid_nodes import grid_contacts, shape_profile

    spline = _circle()
    for parallel in (False, True):
        grid_contacts(spline, np.zeros(2), (_K, _K // 2), parallel, shape_profile(spline))


def accumulation_kernels(gripper: str) -> None:
    """Compile (or load) the accumulation kernels of ``gripper`` on inputs of the real types.

    Parameters
    ----------
    gripper : {"independent", "parallel"}

    Returns
    -------
    None
    """
    from planargrasp.estimators._grid_kernels import accumulate_independent, accumulate_parallel
    from planargrasp.estimators._grid_maps import _BLOCK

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
    else:
        raw, cell = np.zeros((k, k)), np.zeros((k, k))
        accumulate_independent(pt, nr, nsub, start, qp, qn, 1.0, weight, raw, cell,
                               block=_BLOCK, threads=False)  # fmt: skip


@dataclass
class Split:
    """The state of `compiling_in_parallel`: ``child_ok`` once the child compiled its half."""

    child_ok: bool = False


@contextlib.contextmanager
def compiling_in_parallel(gripper: str, *, timeout: float = 300.0) -> Iterator[Split]:
    """Compile a grid map's kernels on two cores around the caller's own first work.

    The child process compiles the contact half as soon as the block starts; the block runs
    (loading and fitting the images, whose kernels compile here meanwhile); then this process
    compiles the accumulation half of ``gripper`` and waits for the child. On an error in the
    block, or after ``timeout`` seconds of waiting, the child is stopped (this process then
    compiles what is left on first use).

    Parameters
    ----------
    gripper : {"independent", "parallel"}
        The accumulation kernels compiled here.
    timeout : float
        Seconds to wait for the child after the block.

    Yields
    ------
    Split
        ``child_ok`` is set when the block ends.
    """
    split = Split()
    child = subprocess.Popen(
        [sys.executable, "-m", "planargrasp.estimators._warm"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"},
    )  # fmt: skip
    try:
        yield split
        accumulation_kernels(gripper)
        split.child_ok = child.wait(timeout=timeout) == 0
    except subprocess.TimeoutExpired:
        pass
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


def compile_split(gripper: str, *, timeout: float = 300.0) -> bool:
    """`compiling_in_parallel` with nothing in between.

    Parameters
    ----------
    gripper : {"independent", "parallel"}
    timeout : float

    Returns
    -------
    bool
        Whether the child compiled its half.
    """
    with compiling_in_parallel(gripper, timeout=timeout) as split:
        pass
    return split.child_ok


if __name__ == "__main__":
    contact_kernels()
