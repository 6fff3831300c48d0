"""Process-wide state changes only at the process edge (`planargrasp._process`).

The allocator tuning (``mallopt``), the environment (``os.environ``) and thread-pool limits are
the process's, not a library call's: only `planargrasp.cli`, `planargrasp.batch` (the worker's
start) and `planargrasp._process` itself touch them. A static scan of the package's source
shows it for every module; a run of the planner shows it at run time.
"""

from __future__ import annotations

import ast
import os
import textwrap
from pathlib import Path

import numba
import pytest

import planargrasp
from planargrasp import _process

PACKAGE = Path(planargrasp.__file__).resolve().parent
EDGE = ("cli/", "batch/", "_process.py")  # where the process's settings may be made
_ENV_WRITES = {"setdefault", "update", "pop", "popitem", "clear", "__setitem__", "__delitem__"}
_THREAD_LIMITS = {"threadpool_limits", "threadpool_info", "ThreadpoolController"}


def _dotted(node: ast.AST) -> str:
    """``os.environ.setdefault`` for the attribute chain of a node ("" for anything else)."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return ""


def _restoring_functions(tree: ast.AST) -> set[ast.AST]:
    """Functions with a ``finally`` that sets the thread count back (a scoped, restored change
    of Numba's count, which is the calling thread's own, not the process's)."""
    found = set()
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Try) and any(
                isinstance(call, ast.Call) and _dotted(call.func).endswith("set_num_threads")
                for stmt in node.finalbody
                for call in ast.walk(stmt)
            ):
                found.add(fn)
    return found


def process_state_changes(source: str) -> list[tuple[int, str]]:
    """``(line, what)`` of each change of process-wide state in ``source`` (Python code)."""
    tree = ast.parse(source)
    restoring = _restoring_functions(tree)
    inside: dict[ast.AST, ast.AST] = {}
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            for node in ast.walk(fn):
                inside[node] = fn  # functions come outer first: the innermost one stays
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            module = node.module if isinstance(node, ast.ImportFrom) else None
            names = {a.name for a in node.names}
            full = names if module is None else {module} | {f"{module}.{n}" for n in names}
            if "planargrasp._process" in full:
                found.append((node.lineno, "imports planargrasp._process"))
            if "threadpoolctl" in full:
                found.append((node.lineno, "imports threadpoolctl"))
            if module == "os" and {"environ", "putenv", "unsetenv"} & names:
                found.append((node.lineno, "imports os.environ/putenv"))
        elif isinstance(node, ast.Attribute | ast.Name):
            name = _dotted(node)
            if (node.attr if isinstance(node, ast.Attribute) else node.id) == "mallopt":
                found.append((node.lineno, "mallopt"))
            if name in ("os.putenv", "os.unsetenv"):
                found.append((node.lineno, name))
        if isinstance(node, ast.Subscript) and _dotted(node.value) == "os.environ":
            if isinstance(node.ctx, ast.Store | ast.Del):
                found.append((node.lineno, "writes os.environ[...]"))
        if isinstance(node, ast.Call):
            name = _dotted(node.func)
            if name.startswith("os.environ.") and name.rsplit(".", 1)[-1] in _ENV_WRITES:
                found.append((node.lineno, name))
            if name.rsplit(".", 1)[-1] in _THREAD_LIMITS:
                found.append((node.lineno, name))
            if name.endswith("set_num_threads") and inside.get(node) not in restoring:
                found.append((node.lineno, f"{name} (not restored)"))
    return sorted(set(found))


def test_the_scan_finds_each_kind_of_change() -> None:
    """The scan itself: every form it looks for is found, and scoped, restored limits and
    reading the environment are not."""
    bad = textwrap.dedent(
        """
        import os, ctypes, numba
        from planargrasp._process import tune_allocator_once
        from threadpoolctl import threadpool_limits
        ctypes.CDLL("libc.so.6").mallopt(-3, 1)
        os.environ["OMP_NUM_THREADS"] = "1"
        os.environ.setdefault("MKL_NUM_THREADS", "1")
        del os.environ["X"]
        os.putenv("X", "1")
        numba.set_num_threads(1)
        threadpool_limits(1)
        """
    )
    assert {what for _, what in process_state_changes(bad)} == {
        "imports planargrasp._process",
        "imports threadpoolctl",
        "mallopt",
        "writes os.environ[...]",
        "os.environ.setdefault",
        "os.putenv",
        "numba.set_num_threads (not restored)",
        "threadpool_limits",
    }
    assert len(process_state_changes(bad)) == 9  # the del of an entry too
    good = textwrap.dedent(
        """
        import os, numba
        env = {**os.environ, "NUMBA_NUM_THREADS": "1"}  # a child's environment
        home = os.environ.get("HOME")
        def scoped():
            before = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                pass
            finally:
                numba.set_num_threads(before)
        """
    )
    assert process_state_changes(good) == []


def test_no_library_module_changes_process_state() -> None:
    """Below the command line and the batch worker, no module tunes the allocator, writes the
    environment or limits thread pools (static scan of ``src/planargrasp``)."""
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 50  # the scan sees the package
    edge = [m for m in modules if m.relative_to(PACKAGE).as_posix().startswith(EDGE)]
    assert {"_process.py", "cli/main.py", "batch/tasks.py"} <= {
        m.relative_to(PACKAGE).as_posix() for m in edge
    }
    found = {
        m.relative_to(PACKAGE).as_posix(): changes
        for m in modules
        if m not in edge and (changes := process_state_changes(m.read_text()))
    }
    assert found == {}
    # The edge does make them (else the scan would look for the wrong thing).
    assert process_state_changes((PACKAGE / "_process.py").read_text())
    assert process_state_changes((PACKAGE / "cli" / "main.py").read_text())


@pytest.fixture
def recorded(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Calls of the process-edge functions, recorded instead of made."""
    calls: list[str] = []
    for name in ("tune_allocator", "tune_allocator_once", "limit_threads", "set_up_worker"):
        monkeypatch.setattr(_process, name, lambda *a, _name=name, **k: calls.append(_name))
    return calls


def test_the_planner_leaves_the_process_as_it_was(recorded: list[str]) -> None:
    """`plan_grasps` on a tiny class: the environment, Numba's thread count and the allocator
    are as before; no process-edge function is called."""
    from planargrasp.planning.planner import PlanSearch, plan_grasps

    shapes = planargrasp.synthetic_class("bottle", n=3, rng=0, size=96)
    env, threads = dict(os.environ), numba.get_num_threads()
    search = PlanSearch(n_centers=12, mc_samples=16)
    result = plan_grasps(shapes, resolution=16, top=2, rng=0, search=search)
    assert len(result.plans) >= 1
    assert dict(os.environ) == env
    assert numba.get_num_threads() == threads
    assert recorded == []


def test_the_recorder_sees_the_edge(recorded: list[str]) -> None:
    """The command line's start calls the tuning (so the recorder above can fail)."""
    from planargrasp.cli.main import main

    env = dict(os.environ)
    assert main(["fit", "no-such-image.png"]) == 2
    assert recorded == ["tune_allocator_once"]
    assert dict(os.environ) == env
