"""Seeded look-alikes of the MPEG-7 classes our data folder lacks, for the class-check tests.

The folder ``../shared/data/mpeg7`` holds 60 of the 70 MPEG-7 classes; bell, Glas, guitar,
Heart, jar, pencil, pocket, shoe, spoon and watch are missing. The mixed-class warning
(``planargrasp.cli._class_check``) must warn on a key with a spoon and must not warn on a class
of 20 of any of them, so the tests draw look-alikes here: filled silhouettes in an object frame
(length 1 along +x), each class with its own parameters drawn per instance (proportions, taper,
bend), then rotated by any angle, scaled and placed in an image of 200 to 500 pixels a side, as
MPEG-7 images are. These are drawings from a description of the data set, not its images.

``masks(name, n, rng)`` gives ``n`` boolean masks; `write_masks` writes them as PNG files and
`load` loads those as aligned shapes, as ``planargrasp map`` does.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage
from scipy.interpolate import PchipInterpolator
from skimage.draw import polygon as fill_polygon

Parts = list[np.ndarray]


def _ellipse(cx: float, cy: float, a: float, b: float, *, egg: float = 0.0) -> np.ndarray:
    """(256, 2) outline of an ellipse (semi-axes ``a`` along x, ``b``), wider at +x for egg > 0."""
    t = np.linspace(0.0, 2 * np.pi, 256, endpoint=False)
    u = np.cos(t)
    return np.column_stack([cx + a * u, cy + b * np.sin(t) * (1 + egg * u)])


def _profile(xs, half_widths, *, n: int = 300) -> np.ndarray:
    """(2 n, 2) outline of a shape symmetric about the x axis with the given half-widths."""
    x = np.linspace(xs[0], xs[-1], n)
    w = np.maximum(PchipInterpolator(xs, half_widths)(x), 1e-3)
    return np.concatenate([np.column_stack([x, w]), np.column_stack([x, -w])[::-1]])


def _bend(parts: Parts, k: float, start: float) -> Parts:
    """Bend the parts past ``x = start`` by ``y += k (x - start)^2``."""
    return [
        p + np.column_stack([0 * p[:, 0], k * np.clip(p[:, 0] - start, 0, None) ** 2])
        for p in parts
    ]


def spoon(rng: np.random.Generator, *, ratio: tuple[float, float] = (4.0, 7.0)) -> Parts:
    """A spoon: an oval (egg) bowl at x in [0, bl], a long handle that may flare, taper or bend.

    ``ratio``: the range of the overall length over the bowl's width.
    """
    bl = rng.uniform(0.26, 0.40)  # bowl length (the spoon is 1 long)
    ratio = rng.uniform(*ratio)
    bw = 1 / ratio
    bowl = _ellipse(bl / 2, 0.0, bl / 2, bw / 2, egg=-rng.uniform(0.0, 0.25))
    neck = bw / rng.uniform(2.0, 3.5) / 2  # handle half-width at the bowl: bowl 2-3.5x wider
    end = neck * rng.uniform(0.7, 2.0)  # handle half-width at its end: tapered to flared
    mid = 0.5 * (neck + end) * rng.uniform(0.8, 1.1)
    x0 = bl * rng.uniform(0.85, 0.97)
    tip = min(end, 0.04)
    handle = _profile(
        [x0, x0 + 0.08, 0.6 + 0.4 * x0, 1.0 - tip, 1.0], [neck * 1.3, neck, mid, end, 0.35 * end]
    )
    return _bend([bowl, handle], rng.uniform(-0.25, 0.25) * rng.choice([0.0, 1.0]), x0)


def jar(rng: np.random.Generator) -> Parts:
    """A jar: a wide, bulging body, a short neck and a lip, about as tall as wide."""
    wb = rng.uniform(0.3, 0.5)  # body half-width (the jar is 1 tall)
    base, bulge = wb * rng.uniform(0.6, 0.95), wb
    neck = wb * rng.uniform(0.45, 0.8)
    lip = neck * rng.uniform(1.05, 1.3)
    xb = rng.uniform(0.3, 0.6)
    xn = rng.uniform(0.75, 0.88)
    xs = [0.0, 0.03, xb, xn, 0.95, 0.97, 1.0]
    return [_profile(xs, [base * 0.95, base, bulge, neck, neck, lip, lip])]


def bell(rng: np.random.Generator) -> Parts:
    """A bell: a small handle, a rounded crown flaring to a wide mouth with a lip."""
    mouth = rng.uniform(0.38, 0.55)  # mouth half-width at x = 0 (the bell is 1 tall)
    crown = mouth * rng.uniform(0.4, 0.6)
    waist = crown * rng.uniform(0.85, 1.0)
    xs = [0.0, 0.05, 0.25, 0.55, 0.8, 0.86]
    body = _profile(xs, [mouth, mouth * 0.97, mouth * 0.75, waist, crown, crown * 0.4])
    knob = rng.uniform(0.05, 0.1)
    return [body, _ellipse(0.86 + knob * 0.8, 0.0, knob, knob * rng.uniform(0.6, 1.0))]


def heart(rng: np.random.Generator) -> Parts:
    """A heart: the classic curve with drawn lobe depth, point length and width."""
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    cleft = rng.uniform(3.0, 7.0)
    x = 16 * np.sin(t) ** 3
    y = 13 * np.cos(t) - cleft * np.cos(2 * t) - 2 * np.cos(3 * t) - np.cos(4 * t)
    p = np.column_stack([x * rng.uniform(0.8, 1.2), y])
    return [p / 30]


def pencil(rng: np.random.Generator) -> Parts:
    """A pencil: a long shaft (8 to 14 times its width), a sharpened cone, maybe an eraser."""
    w = 1 / rng.uniform(8.0, 14.0) / 2
    cone = rng.uniform(0.07, 0.12)
    point = w * rng.uniform(0.1, 0.3)
    shaft = np.array(
        [[0.0, -w], [1 - cone, -w], [1.0, -point], [1.0, point], [1 - cone, w], [0.0, w]]
    )
    parts = [shaft]
    if rng.random() < 0.6:
        e = rng.uniform(0.04, 0.07)
        parts.append(
            np.array([[-e, -w * 0.95], [0.01, -w * 1.05], [0.01, w * 1.05], [-e, w * 0.95]])
        )
    return parts


def guitar(rng: np.random.Generator) -> Parts:
    """A guitar: two bouts and a waist, a long neck and a headstock."""
    lower = rng.uniform(0.17, 0.22)  # lower-bout half-width (the guitar is 1 long)
    upper = lower * rng.uniform(0.7, 0.85)
    waist = upper * rng.uniform(0.65, 0.85)
    body_len = rng.uniform(0.5, 0.6)
    xs = np.array([0.0, 0.03, 0.3, 0.55, 0.78, 0.97, 1.0]) * body_len
    body = _profile(xs, [lower * 0.6, lower * 0.9, lower, waist, upper, upper * 0.7, upper * 0.3])
    nw = rng.uniform(0.022, 0.032)
    head = rng.uniform(0.1, 0.14)
    neck = np.array(
        [[body_len - 0.02, -nw], [1 - head, -nw], [1 - head, nw], [body_len - 0.02, nw]]
    )
    hw = nw * rng.uniform(1.4, 2.0)
    headstock = np.array([[1 - head, -nw], [1.0, -hw], [1.0, hw], [1 - head, nw]])
    return [body, neck, headstock]


def shoe(rng: np.random.Generator) -> Parts:
    """A shoe seen from the side: a long sole with a heel, the upper rising to the ankle opening."""
    h = rng.uniform(0.3, 0.45)  # height at the ankle (the shoe is 1 long)
    toe = rng.uniform(0.12, 0.2)
    heel = rng.uniform(0.0, 0.08)
    pts = np.array(
        [
            [0.0, heel + 0.05],
            [0.02, 0.0],
            [0.2, 0.0],
            [0.3, heel * 0.5],
            [0.65, 0.0],
            [0.95, 0.0],
            [1.0, toe * 0.4],
            [0.95, toe],
            [0.7, toe + rng.uniform(0.03, 0.08)],
            [0.35, h * rng.uniform(0.8, 1.0)],
            [0.25, h],
            [0.02, h * rng.uniform(0.85, 1.0)],
        ]
    )
    return [_smooth_closed(pts, 400)]


def _smooth_closed(points: np.ndarray, n: int) -> np.ndarray:
    """A smooth closed curve through ``points`` (periodic cubic interpolation)."""
    from scipy.interpolate import CubicSpline

    closed = np.vstack([points, points[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    curve = CubicSpline(s, closed, bc_type="periodic")
    return curve(np.linspace(0, s[-1], n, endpoint=False))


def watch(rng: np.random.Generator) -> Parts:
    """A wristwatch laid flat: a round or square case, a strap out of each side."""
    r = rng.uniform(0.12, 0.18)  # case radius (the watch with straps is 1 long)
    p = 2.0 if rng.random() < 0.6 else rng.uniform(3.0, 5.0)
    t = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    cs = np.column_stack([np.cos(t), np.sin(t)])
    case = 0.5 * np.array([1.0, 0.0]) + r * np.sign(cs) * np.abs(cs) ** (2 / p)
    sw = r * rng.uniform(0.55, 0.8)
    taper = sw * rng.uniform(0.75, 1.0)
    strap = _profile([0.0, 0.04, 0.5, 0.96, 1.0], [taper * 0.8, taper, sw, taper, taper * 0.8])
    crown = _ellipse(0.5, r + 0.015, 0.015, 0.03)
    return [strap, case, crown]


def glas(rng: np.random.Generator) -> Parts:
    """A wine glass: a foot, a thin stem and a bowl."""
    foot = rng.uniform(0.22, 0.32)
    stem_len = rng.uniform(0.3, 0.45)
    stem = rng.uniform(0.02, 0.035)
    bowl = rng.uniform(0.22, 0.32)
    xs = [0.0, 0.03, 0.08, stem_len, stem_len + 0.1, 0.75, 1.0]
    return [
        _profile(
            xs, [foot, foot * 0.8, stem, stem, bowl * 0.6, bowl, bowl * rng.uniform(0.8, 1.05)]
        )
    ]


def pocket(rng: np.random.Generator) -> Parts:
    """A pocket watch: a round case with a crown and a ring on top."""
    r = 0.4
    ring = rng.uniform(0.07, 0.11)
    case = _ellipse(0.0, 0.0, r, r * rng.uniform(0.95, 1.05))
    crown = np.array([[r - 0.02, -0.04], [r + 0.06, -0.04], [r + 0.06, 0.04], [r - 0.02, 0.04]])
    return [case, crown, _ellipse(r + 0.06 + ring, 0.0, ring, ring * rng.uniform(0.9, 1.2))]


CLASSES: dict[str, Callable[..., Parts]] = {
    "spoon": spoon,
    "jar": jar,
    "bell": bell,
    "Heart": heart,
    "pencil": pencil,
    "guitar": guitar,
    "shoe": shoe,
    "watch": watch,
    "Glas": glas,
    "pocket": pocket,
}


def render(parts: Parts, rng: np.random.Generator) -> np.ndarray:
    """Rotate (any angle), scale and place the parts in an image of 200 to 500 pixels a side."""
    theta = rng.uniform(0, 2 * np.pi)
    c, s = np.cos(theta), np.sin(theta)
    parts = [p @ np.array([[c, -s], [s, c]]).T for p in parts]
    lo = np.min([p.min(axis=0) for p in parts], axis=0)
    hi = np.max([p.max(axis=0) for p in parts], axis=0)
    shape = rng.integers(200, 501, size=2)  # (rows, cols)
    scale = rng.uniform(0.6, 0.9) * np.min((shape[::-1] - 8) / (hi - lo))
    offset = (shape[::-1] - scale * (hi - lo)) / 2 - scale * lo
    mask = np.zeros(tuple(shape), dtype=bool)
    for q in (p * scale + offset for p in parts):
        mask[fill_polygon(q[:, 1], q[:, 0], shape=mask.shape)] = True
    return ndimage.binary_fill_holes(mask)


def roughen(mask: np.ndarray, rng: np.random.Generator, roughness: float) -> np.ndarray:
    """The mask with a ragged edge: smooth noise of ``roughness`` (0 to 1) moves it by pixels."""
    noise = ndimage.gaussian_filter(rng.normal(size=mask.shape), 2.0)
    soft = ndimage.gaussian_filter(mask.astype(float), 1.5) + 0.25 * roughness * noise / noise.std()
    labels, _ = ndimage.label(soft > 0.5)
    largest = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1  # no specks around it
    return ndimage.binary_fill_holes(largest)


def masks(
    name: str, n: int, rng: int | np.random.Generator | None, *, roughness: float = 0.0, **params
) -> list[np.ndarray]:
    """``n`` masks of the look-alike class ``name`` (a key of `CLASSES`, given ``params``).

    ``roughness`` > 0 gives them ragged edges (`roughen`), as a scanned silhouette may have.
    """
    rng = np.random.default_rng(rng)
    out = [render(CLASSES[name](rng, **params), rng) for _ in range(n)]
    return [roughen(m, rng, roughness) for m in out] if roughness > 0 else out


def write_masks(
    folder: Path, name: str, n: int, rng: int | np.random.Generator | None, **options
) -> list[Path]:
    """Write ``n`` `masks` of class ``name`` as ``folder/name-<k>.png`` (object 255), their paths.

    ``options``: those of `masks` (``roughness`` and the class's own).
    """
    paths = []
    for k, mask in enumerate(masks(name, n, rng, **options), start=1):
        path = Path(folder) / f"{name}-{k}.png"
        Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(path)
        paths.append(path)
    return paths


def load(folder: Path, name: str, n: int, rng: int | np.random.Generator | None, **options) -> list:
    """`write_masks` into ``folder``, then load and align them: ``n`` `AlignedShape` values."""
    from planargrasp.errors import ShapeWarning
    from planargrasp.shape.classes import load_class

    paths = write_masks(folder, name, n, rng, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        return load_class(None, name, files=paths)
