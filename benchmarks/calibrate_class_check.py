"""Calibration of the outline rule of the mixed-class warning (``cli._class_check``) on MPEG-7.

Run:  .venv/bin/python benchmarks/calibrate_class_check.py [--data DIR]

Loads the 60 classes of 20 images, computes every image's outline and descriptors with the
module's own functions, and prints, for the 40 calibration classes (every class whose index in
the sorted list is not 2 mod 3) and for the 20 held-out ones:

* the units (median within-class chamfer distance and descriptor log differences) and the limits
  they give (`RATIO_LIMIT`: 1.1 times the largest ratio of a calibration class; `PAIR_LIMIT`:
  the 99th percentile of the dissimilarity of two images of one calibration class);
* the rates with the module's limits: classes of 20 that warn, same-class pairs that warn, pairs
  of different classes that warn (image k of each, k = 0..4), one foreign image in a class of 20
  that is found (warns and names it; the foreign class's image ``(a + b) mod 20``), and 10 + 10
  mixes of two classes that warn.

Then the pair limit of two images (`cc.pair_limits`): the least-squares fit of the log radial
profile distance of the same-class pairs of the 40 calibration classes on the pairs' mean log
descriptors, and its 99th-percentile residual, give ``PAIR_LIMIT_SCALE`` and
``PAIR_LIMIT_POWERS``; with the module's values, the two-image rule (both rules, as
`cc.two_image_warnings`) is measured on same-class and different-class pairs, against the fixed
`cc.PAIR_LIMIT`, and on the look-alikes of the 10 classes our data lacks
(``tests/heldout_shapes.py``): key-i with spoon-j (60 spoons of length 4 to 7 bowl widths, 40
stubby ones of 3 to 4, 60 of each of 5 other seeds, 60 with ragged edges), and each look-alike
class of 20 (does it warn, how many of its pairs do, its median radial-profile distance and
split ratio, to compare with MPEG-7's).

The figures are in ``docs/class-check.md``. Takes a few minutes (1200 x 1200 chamfer distances).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from _common import default_data_dir
from planargrasp.cli import _class_check as cc
from planargrasp.errors import ShapeWarning
from planargrasp.shape.classes import load_class

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import heldout_shapes  # noqa: E402  (the look-alikes of the classes our data lacks)


def split(classes: list[str]) -> tuple[list[str], list[str]]:
    """The 40 calibration classes and the 20 held-out ones (every third of the sorted list)."""
    return (
        [c for i, c in enumerate(classes) if i % 3 != 2],
        [c for i, c in enumerate(classes) if i % 3 == 2],
    )


def _pairs(block: np.ndarray) -> np.ndarray:
    return block[np.triu_indices(len(block), 1)]


def rates(
    d: np.ndarray, index: dict[str, np.ndarray], subset: list[str], limits: dict[str, float]
) -> dict[str, float]:
    """The rates of the rule with ``limits`` on ``subset`` (module docstring)."""
    ratios, within = [], []
    for c in subset:
        block = d[np.ix_(index[c], index[c])]
        ratios.append(cc.check_one_class(block, **limits).ratio)
        within.append(_pairs(block))
    within = np.concatenate(within)
    cross = [
        d[index[a][k], index[b][k]]
        for i, a in enumerate(subset)
        for b in subset[i + 1 :]
        for k in range(5)
    ]
    found, mixed = [], []
    for i, a in enumerate(subset):
        for j, b in enumerate(subset):
            if a == b:
                continue
            sel = np.append(index[a], index[b][(i + j) % 20])
            check = cc.check_one_class(d[np.ix_(sel, sel)], **limits)
            found.append(check.warn and check.odd == (20,))
            if j > i:
                sel = np.concatenate([index[a][:10], index[b][:10]])
                mixed.append(cc.check_one_class(d[np.ix_(sel, sel)], **limits).warn)
    return {
        "largest class ratio": float(np.max(ratios)),
        "classes of 20 that warn": float(np.mean(np.array(ratios) > limits["ratio_limit"])),
        "same-class pairs that warn": float(np.mean(within > limits["pair_limit"])),
        "different-class pairs that warn": float(np.mean(np.array(cross) > limits["pair_limit"])),
        "one foreign in 20 found": float(np.mean(found)),
        "10 + 10 mixes that warn": float(np.mean(mixed)),
    }


def fit_pair_limits(
    profile_d: np.ndarray, logs: np.ndarray, index: dict[str, np.ndarray], subset: list[str]
) -> tuple[float, np.ndarray]:
    """``PAIR_LIMIT_SCALE`` and ``PAIR_LIMIT_POWERS`` from the same-class pairs of ``subset``."""
    x, y = [], []
    for c in subset:
        i, j = np.triu_indices(len(index[c]), 1)
        a, b = index[c][i], index[c][j]
        x.append(np.column_stack([np.ones(len(a)), 0.5 * (logs[a] + logs[b])]))
        y.append(np.log(np.maximum(profile_d[a, b], 1e-3)))  # some images are copies
    x, y = np.concatenate(x), np.concatenate(y)
    beta = np.linalg.lstsq(x, y, rcond=None)[0]
    return float(np.exp(beta[0] + np.percentile(y - x @ beta, 99))), beta[1:]


def pair_rates(
    warn: np.ndarray, fixed: np.ndarray, index: dict[str, np.ndarray], subset: list[str]
) -> dict[str, float]:
    """Rates of the two-image rule (``warn``) and of the fixed-limit one (``fixed``), (n, n)."""
    same = [[index[c][t] for t in np.triu_indices(len(index[c]), 1)] for c in subset]
    cross = [
        (index[a][k], index[b][k])
        for i, a in enumerate(subset)
        for b in subset[i + 1 :]
        for k in range(5)
    ]
    a, b = np.concatenate([s[0] for s in same]), np.concatenate([s[1] for s in same])
    ca, cb = np.array(cross).T
    return {
        "same-class pairs that warn": float(np.mean(warn[a, b])),
        "same-class pairs that warn, fixed 0.71": float(np.mean(fixed[a, b])),
        "different-class pairs that warn": float(np.mean(warn[ca, cb])),
        "different-class pairs that warn, fixed 0.71": float(np.mean(fixed[ca, cb])),
    }


STUBBY = {"ratio": (3.0, 4.0)}  # spoons 3 to 4 bowl widths long, nearer a key's proportions


def look_alikes(keys: list) -> None:
    """Print the two-image rule on key-i with look-alike spoons and on look-alike classes."""
    folder = Path(tempfile.mkdtemp())
    runs = [("spoons (4 to 7 bowl widths long)", 60, 25, {})]
    runs += [("stubby spoons (3 to 4)", 40, 25, STUBBY)]
    runs += [(f"spoons, other seed {seed}", 60, seed, {}) for seed in range(1, 6)]
    runs += [(f"spoons, ragged edges {r}", 60, 25, {"roughness": r}) for r in (0.4, 0.8)]
    for label, n, seed, options in runs:
        spoons = [s.spline for s in heldout_shapes.load(folder, "spoon", n, seed, **options)]
        both = keys + spoons
        warn = cc.two_image_warnings(both)[: len(keys), len(keys) :]
        profile_d = cc.profile_distances(cc.radial_profiles(both))
        outline = cc.class_dissimilarities(both) > cc.OUTLINE_PAIR_LIMIT
        fixed = ((profile_d > cc.PAIR_LIMIT) | outline)[: len(keys), len(keys) :]
        print(
            f"key-i with {n} {label}: {100 * warn.mean():.1f} % warn "
            f"(key-1: {100 * warn[0].mean():.1f} %; fixed 0.71: {100 * fixed.mean():.1f} %)"
        )
    print("| look-alike class of 20 | class warns | its pairs that warn | median d | ratio |")
    print("|---|---|---:|---:|---:|")
    for k, name in enumerate(heldout_shapes.CLASSES):
        shapes = heldout_shapes.load(folder, name, 20, 100 + k)
        splines = [s.spline for s in shapes]
        pairs = cc.two_image_warnings(splines)[np.triu_indices(20, 1)]
        d = cc.profile_distances(cc.radial_profiles(splines))
        warns = "yes" if cc.class_warning(shapes) else "no"
        print(
            f"| {name} | {warns} | {100 * pairs.mean():.1f} % | "
            f"{np.median(_pairs(d)):.2f} | {cc.check_one_class(d).ratio:.2f} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(default_data_dir()), help="MPEG-7 folder")
    args = parser.parse_args()
    folder = Path(args.data)
    classes = sorted({p.stem.rsplit("-", 1)[0] for p in folder.glob("*.png")})
    t0 = time.perf_counter()
    splines, labels = [], []
    for name in classes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = load_class(folder, name)
        splines += [s.spline for s in shapes]
        labels += [name] * len(shapes)
    labels = np.array(labels)
    index = {c: np.flatnonzero(labels == c) for c in classes}
    chamfer = cc.outline_distances(cc.shape_outlines(splines))
    descriptors = cc.shape_descriptors(splines)
    seconds = time.perf_counter() - t0
    calibration, held_out = split(classes)

    def within_median(m: np.ndarray) -> float:
        blocks = [_pairs(m[np.ix_(index[c], index[c])]) for c in calibration]
        return float(np.median(np.concatenate(blocks)))

    logs = np.log(descriptors)
    steps = np.abs(logs[:, None, :] - logs[None, :, :])
    unit = within_median(chamfer)
    units = np.array([within_median(steps[..., k]) for k in range(3)])
    print(f"# {' '.join(sys.argv)}  ({len(labels)} images, {seconds:.0f} s)")
    print(
        f"units from the calibration classes: chamfer {unit:.4f}, descriptors "
        f"{units.round(4).tolist()} (module: {cc.CHAMFER_UNIT}, {cc.DESCRIPTOR_UNITS.tolist()})"
    )
    d = chamfer / unit + (steps / units) @ cc.DESCRIPTOR_WEIGHTS
    floor = 0.5 * within_median(d)
    ratios = [
        cc.check_one_class(d[np.ix_(index[c], index[c])], spread_floor=floor).ratio
        for c in calibration
    ]
    pairs = np.concatenate([_pairs(d[np.ix_(index[c], index[c])]) for c in calibration])
    limits = {
        "ratio_limit": 1.1 * max(ratios),
        "pair_limit": float(np.percentile(pairs, 99)),
        "spread_floor": floor,
    }
    print(
        f"limits from the calibration classes: ratio {limits['ratio_limit']:.2f}, pair "
        f"{limits['pair_limit']:.2f}, spread floor {floor:.2f} (module: "
        f"{cc.OUTLINE_RATIO_LIMIT}, {cc.OUTLINE_PAIR_LIMIT}, {cc.OUTLINE_SPREAD_FLOOR})"
    )
    table = {
        "calibration (40)": rates(d, index, calibration, limits),
        "held out (20)": rates(d, index, held_out, limits),
    }
    print("| rate | " + " | ".join(table) + " |")
    print("|---|" + "---:|" * len(table))
    for name in next(iter(table.values())):
        cells = [
            f"{table[k][name]:.2f}" if "ratio" in name else f"{100 * table[k][name]:.1f} %"
            for k in table
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")

    profile_d = cc.profile_distances(cc.radial_profiles(splines))
    scale, powers = fit_pair_limits(profile_d, logs, index, calibration)
    print(
        f"pair limit from the calibration classes: scale {scale:.3f}, powers "
        f"{powers.round(3).tolist()} (module: {cc.PAIR_LIMIT_SCALE}, "
        f"{cc.PAIR_LIMIT_POWERS.tolist()})"
    )
    outline = cc.shape_dissimilarities(chamfer, descriptors) > cc.OUTLINE_PAIR_LIMIT
    warn = (profile_d > cc.pair_limits(descriptors)) | outline
    fixed = (profile_d > cc.PAIR_LIMIT) | outline
    table = {
        "calibration (40)": pair_rates(warn, fixed, index, calibration),
        "held out (20)": pair_rates(warn, fixed, index, held_out),
    }
    print("| two-image rule | " + " | ".join(table) + " |")
    print("|---|" + "---:|" * len(table))
    for name in next(iter(table.values())):
        print(f"| {name} | " + " | ".join(f"{100 * t[name]:.1f} %" for t in table.values()) + " |")
    medians = [np.median(_pairs(profile_d[np.ix_(index[c], index[c])])) for c in classes]
    print(
        f"median radial-profile distance within an MPEG-7 class: {min(medians):.2f} to "
        f"{max(medians):.2f} (median {np.median(medians):.2f})"
    )
    look_alikes([splines[i] for i in index["key"]])


if __name__ == "__main__":
    main()
