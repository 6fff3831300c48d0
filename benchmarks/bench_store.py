"""Benchmark: load a saved class of 20 keys against refitting its images (the baseline).

Run:  .venv/bin/python benchmarks/bench_store.py [--data DIR] [--repeat N]

The baseline, measured in the same run, is what every command did before there was a saved
file: read, clean, trace, fit and align the 20 MPEG-7 key silhouettes (`load_class`). The
figure of merit is the ratio refit / load.
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.store import load_shapes, save_shapes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    warnings.simplefilter("ignore", ShapeWarning)

    def refit():
        return load_class(args.data, "key")

    keys = refit()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "keys.npz"
        t_save = median_time(lambda: save_shapes(keys, path), args.repeat)
        t_load = median_time(lambda: load_shapes(path), args.repeat)
        back = load_shapes(path)
        size = path.stat().st_size
    same = all(
        np.array_equal(a.spline.coef, b.spline.coef) for a, b in zip(keys, back, strict=True)
    )
    t_fit = median_time(refit, args.repeat)
    print(
        f"command: .venv/bin/python benchmarks/bench_store.py --data {args.data}"
        f" --repeat {args.repeat}"
    )
    print(
        f"{len(keys)} keys, {sum(a.spline.n_ctrl for a in keys)} control points, "
        f"file {size / 1024:.0f} KiB, identical after load: {same}"
    )
    print("| what | median time | ratio |")
    print("|---|---|---|")
    print(f"| baseline: refit the images (load_class) | {t_fit * 1e3:.1f} ms | 1x |")
    print(
        f"| load the saved class (load_shapes) | {t_load * 1e3:.2f} ms | "
        f"{t_fit / t_load:,.0f}x faster |"
    )
    print(f"| save the class (save_shapes) | {t_save * 1e3:.2f} ms | |")


if __name__ == "__main__":
    main()
