"""The Python side of the grid accumulation kernels (`_grid_kernels`, `_metric_kernels`).

The loops that drive the compiled kernels: the row blocks of the fixed-``mu`` independent-finger
maps (`accumulate_independent`, serial or on Numba's threads), the shapes of the metric maps
(`accumulate_metric_independent`), and the survival table the friction-law kernel reads
(`law_table`). The parallel-jaw accumulations are single kernel calls
(`_grid_kernels.accumulate_parallel`, `_metric_kernels.accumulate_metric_parallel`).
"""

from __future__ import annotations

import numpy as np

from planargrasp.estimators._grid_kernels import (
    accumulate_rows,
    accumulate_rows_threaded,
    edge_flags,
)

__all__ = [
    "accumulate_independent",
    "accumulate_metric_independent",
    "accumulate_tip_independent",
    "law_table",
]


def law_table(survival) -> np.ndarray:
    """``S(u / (1 - u))`` at ``u = k / TABLE_SIZE``, shape ``(TABLE_SIZE + 1,)``; ``S(inf) = 0``."""
    from planargrasp.estimators._metric_kernels import TABLE_SIZE

    u = np.arange(TABLE_SIZE + 1) / TABLE_SIZE
    with np.errstate(divide="ignore"):
        mu = np.where(u < 1, u / np.where(u < 1, 1 - u, 1.0), np.inf)
    table = np.asarray(survival(mu), dtype=np.float64)
    table[-1] = 0.0
    return np.ascontiguousarray(np.clip(table, 0.0, 1.0))


def accumulate_independent(
    pt: np.ndarray,
    nr: np.ndarray,
    nsub: np.ndarray,
    start: np.ndarray,
    qp: np.ndarray,
    qn: np.ndarray,
    mu: float,
    weight: np.ndarray,
    raw: np.ndarray,
    cell: np.ndarray,
    *,
    block: int = 16,
    threads: bool = False,
) -> None:
    """Add the weighted indicator and cell-average maps of ``M`` shapes (upper triangle).

    Rows are processed in blocks of ``block`` directions (``(block + 1) x (K + 1)`` bytes of
    scratch each); each block runs through all shapes, so its slice of the accumulators stays in
    cache. The inner loops run over slices from index 0, which lets LLVM vectorize them.

    Parameters
    ----------
    pt, nr : (M, K, 2) contact points and unit inward normals at ``theta_k``, NaN on a miss.
    nsub : (M, K) int, sub-intervals ``S_i >= 1`` of each interval ``[theta_i, theta_i+1]``.
    start : (M, K) int, row in ``qp``/``qn`` of the first of the ``S_i + 1`` nodes
        ``theta_i + a h / S_i`` of a refined interval, -1 where ``S_i == 1``.
    qp, qn : (T, 2) contacts at those nodes.
    mu : friction coefficient.
    weight : (M,) weights of the shapes.
    raw, cell : (K, K) accumulators; only ``j >= i`` is written.
    block : rows per block.
    threads : spread the blocks over Numba's threads (worth it for large work only: a parallel
        launch can cost milliseconds when the cores are busy with other processes).
    """
    refined = nsub > 1
    eidx = np.full(nsub.shape, np.count_nonzero(refined), dtype=np.int64)
    eidx[refined] = np.arange(np.count_nonzero(refined))
    e_any, e_all = edge_flags(pt, nr, nsub, start, qp, qn, eidx, mu)
    args = (pt, nr, nsub, start, qp, qn, eidx, e_any, e_all, mu, weight, raw, cell)
    if threads:
        accumulate_rows_threaded(*args, block)
        return
    k = pt.shape[1]
    for r0 in range(0, k, block):  # a Python loop: one kernel less to compile on a first run
        accumulate_rows(*args, r0, min(k, r0 + block))


def accumulate_tip_independent(
    arrays: tuple[np.ndarray, ...],
    tips: tuple[np.ndarray, ...],
    mu: float,
    ob: np.ndarray,
    weight: np.ndarray,
    raw: np.ndarray,
    cell: np.ndarray,
    *,
    block: int = 16,
    threads: bool = False,
) -> None:
    """`accumulate_independent` with fingertip centers and an opening range
    (`planargrasp.estimators._tip_kernels`).

    ``arrays``: ``pt, nr, nsub, start, qp, qn`` (`_grid_nodes.stacked`); ``tips``: ``tc, lm,
    qc, ql`` (`_tip_nodes.stacked_tips`); ``ob``: (M, 3) ``w_min, w_max, L`` per shape.
    """
    from planargrasp.estimators._tip_kernels import (
        tip_accumulate_rows,
        tip_edge_flags,
        tip_rows_threaded,
    )

    pt, nr, nsub, start, qp, qn = arrays
    tc, _, qc, _ = tips
    refined = nsub > 1
    eidx = np.full(nsub.shape, np.count_nonzero(refined), dtype=np.int64)
    eidx[refined] = np.arange(np.count_nonzero(refined))
    e_any, e_all = tip_edge_flags(pt, nr, tc, nsub, start, qp, qn, qc, eidx, mu, ob)
    args = (pt, nr, tc, nsub, start, qp, qn, qc, eidx, e_any, e_all, mu, ob, weight, raw, cell)
    if threads:
        tip_rows_threaded(*args, block)
        return
    k = pt.shape[1]
    for r0 in range(0, k, block):
        tip_accumulate_rows(*args, r0, min(k, r0 + block))


def accumulate_metric_independent(
    kind: int,
    params: np.ndarray,
    table: np.ndarray,
    pt: np.ndarray,
    nr: np.ndarray,
    nsub: np.ndarray,
    start: np.ndarray,
    qp: np.ndarray,
    qn: np.ndarray,
    weight: np.ndarray,
    raw: np.ndarray,
    cell: np.ndarray,
    *,
    threads: bool = False,
) -> None:
    """Add the weighted metric maps of ``M`` shapes to ``raw`` and ``cell`` (upper triangle).

    Parameters
    ----------
    kind : ``KIND_LAW``, ``KIND_EPSILON`` or ``KIND_EPSILON_AT``.
    params : (7,) ``mu, rho, linf (0/1), epsilon0, scale, origin x, origin y`` (``KIND_EPSILON``
        returns ``epsilon / scale``, so that maps stay in [0, 1]; unused by ``KIND_LAW``).
    table : `law_table` (``KIND_LAW``; any 1-D array otherwise).
    pt, nr, nsub, start, qp, qn, weight : as in `accumulate_independent`.
    raw, cell : (K, K) accumulators: the metric at the grid points (margin mode: its
        indicator) and the cell averages; only ``j >= i`` is written.
    threads : run the rows on Numba's threads.
    """
    from planargrasp.estimators._metric_kernels import shape_metric_serial, shape_metric_threaded

    k = pt.shape[1]
    g = np.empty((k + 1, k + 1))
    lines = np.zeros((k, k + 1))
    run = shape_metric_threaded if threads else shape_metric_serial
    for m in range(pt.shape[0]):
        if weight[m] != 0.0:
            run(
                kind,
                params,
                table,
                m,
                pt,
                nr,
                nsub,
                start,
                qp,
                qn,
                float(weight[m]),
                raw,
                cell,
                g,
                lines,
            )
