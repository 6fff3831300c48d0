"""The C heap settings of map computations (`planargrasp._process.tune_allocator`), made at the
process edge: the command line and every batch task make them, a library call does not."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# Under Dask's MALLOC_TRIM_THRESHOLD_ a (360, 360) float map is a fresh mmap of its own;
# glibc's mallinfo2().hblks counts such blocks. After the settings it comes from the heap.
_HEAP = """
import ctypes, json, numpy as np
from planargrasp import _process

class Info(ctypes.Structure):  # glibc's struct mallinfo2
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = Info

def mapped_blocks_of_a_map():
    before = libc.mallinfo2().hblks
    a = np.ones((360, 360))
    return libc.mallinfo2().hblks - before

def cli():
    from planargrasp.cli.main import main

    return main(["fit", "no-such-image.png"]) == 2 and _process._DONE == [True]

def worker():
    import tempfile

    from planargrasp.batch.tasks import FitResult, Task, compute_piece

    failed = FitResult("bottle", None, 0, "no images", 0.0)  # the task's start, then its error
    with tempfile.TemporaryDirectory() as store:
        rec = compute_piece(failed, Task(0, "bottle", "maps", "parallel"), {{"seed": 0}}, store)
    return rec["ok"] is False and _process._DONE == [True]

def library():
    from planargrasp.estimators.multicenter import center_maps
    from planargrasp.shape.analytic import ellipse_points
    from planargrasp.shape.fit import fit_closed_spline
    from planargrasp.grasp.gripper import Gripper

    spline, _ = fit_closed_spline(ellipse_points(1.0, 0.6).points, n_ctrl=24)
    gripper = Gripper.independent(variance=0.05)
    center_maps([spline], np.ones(1), np.zeros((1, 2)), resolution=16, mu=1.0, gripper=gripper)
    return _process._DONE == []

before = mapped_blocks_of_a_map()
ok = {call}
after = mapped_blocks_of_a_map()
print(json.dumps({{"ok": ok, "before": before, "after": after}}))
"""


def _heap_after(call: str) -> dict:
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    code = _HEAP.format(call=call)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])  # after what the command printed


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc only")
@pytest.mark.parametrize("call", ["_process.tune_allocator()", "cli()", "worker()"])
def test_the_process_edge_reuses_freed_memory(call: str) -> None:
    """A megabyte map stops being an mmap of its own once the settings are made: directly, by
    the command line (`planargrasp.cli.main.main`), or by a batch task's start."""
    got = _heap_after(call)
    assert got["ok"] is True
    assert got["before"] == 1  # the (360, 360) map was mapped on its own
    assert got["after"] == 0  # ... and now lives in the heap


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc only")
def test_a_library_call_leaves_the_allocator_alone() -> None:
    """`center_maps` (the planner's and the batch's maps) does not tune the allocator."""
    got = _heap_after("library()")
    assert got["ok"] is True
    assert got["before"] == 1 and got["after"] == 1  # still a mapping of its own
