"""Save and load fitted shape classes and shape models (``.npz`` with JSON metadata).

One file holds one of: a fitted class (the `AlignedShape` list `load_class` returns: aligned
splines, their maps back to the images, fit reports), a `ShapeSet`, an `AffineShapeSpace`
(Gaussian ``q``; a user sampler cannot be saved), a `MatchingErrorModel` or a
`PCAShapeModel`. The format is documented in ``docs/file-formats.md``: a NumPy ``.npz``
archive (no pickles) of float64/int64 arrays plus ``metadata``, UTF-8 JSON bytes with
``format = "planargrasp-shapes"``, ``format_version``, ``kind``, the writing
``planargrasp_version`` and the SHA-256 of every array. Floats are stored bit for bit, so maps
from a loaded file are bit-identical to maps from the objects that were saved.

Reading checks, before anything is inflated, the archive's members (at most `MAX_MEMBERS`,
their inflated sizes at most `MAX_INFLATED_BYTES` in all, the metadata at most
`MAX_METADATA_BYTES`) and each array's ``.npy`` header (float64 or int64 only: no complex,
string or object arrays; a size that fits its member); then the zip CRCs, the JSON's nesting
depth (at most `MAX_JSON_DEPTH`), the format name, the version (a newer one is refused with the
reason), every array's checksum, every value (finite everywhere; an invertible alignment, a
positive pixel size, an image shape of two whole numbers from 1 to `MAX_IMAGE_SIDE`, ...) and
the objects' own invariants. Any failure is an `InputError` naming the file and the field.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import stat
import zipfile
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

import planargrasp
from planargrasp.errors import InputError
from planargrasp.shape.classes import AlignedShape
from planargrasp.shape.fit import FitReport
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.affine_space import AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel
from planargrasp.uncertainty.shapes import ShapeSet

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "KINDS",
    "MAX_IMAGE_SIDE",
    "MAX_INFLATED_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_MEMBERS",
    "MAX_METADATA_BYTES",
    "load_shapes",
    "save_shapes",
]

FORMAT = "planargrasp-shapes"
FORMAT_VERSION = 2
"""Version of the layout written by `save_shapes`; `load_shapes` reads versions 1 to this.

Version 2 adds ``length_scale`` to a set and to the shape models (the class-frame length of one
source unit, which converts a `Gripper`'s lengths); a version-1 file has none and reads with
length scale 1 (its gripper lengths are then in class-frame units)."""
KINDS = ("class", "set", "affine", "matching", "pca")
MAX_INFLATED_BYTES = 2**30
"""Largest sum of the inflated member sizes read (1 GiB; a class of 1000 shapes of 500 control
points is 8 MB)."""
MAX_METADATA_BYTES = 16 * 2**20
"""Largest JSON metadata read (its ``sources`` list of paths is the only part that grows)."""
MAX_MEMBERS = 64
"""Most archive members read (the kinds have 4 to 10 arrays and the metadata)."""
MAX_JSON_DEPTH = 16
"""Deepest nesting of the JSON metadata read (written files have 2)."""
MAX_IMAGE_SIDE = 1_000_000
"""Largest recorded image side (rows or columns) read."""
_MAX_CONDITION = 1e8  # of a stored alignment matrix: larger is taken as singular
_MAX_SOURCE_CHARS = 4096
_INT_FIELDS = {"n_ctrl", "base_n_ctrl", "outline_n_ctrl", "fit_counts", "image_shape"}
_SPLINE = ("coef", "n_ctrl", "period")
_FIELDS = {
    "class": {*_SPLINE, "matrix", "offset", "fit_error", "fit_counts", "image_shape", "pixel_size"},
    "set": {*_SPLINE, "weights"},
    "affine": {*(f"base_{n}" for n in _SPLINE), "base_z", "mean", "cov"},
    "matching": {*(f"outline_{n}" for n in _SPLINE), "keypoints", "noise_sigma"}
    | {"observed_transform"},
    "pca": {"mean", "modes", "variances", "scalars"},
}
_SCALED = ("set", "affine", "matching", "pca")  # kinds that store ``length_scale`` (version 2)


def _fields(kind: str, version: int) -> set[str]:
    """The array names of a saved ``kind`` in format ``version``."""
    return _FIELDS[kind] | ({"length_scale"} if version >= 2 and kind in _SCALED else set())


Stored = list[AlignedShape] | ShapeSet | AffineShapeSpace | MatchingErrorModel | PCAShapeModel


def _splines(shapes: list[ClosedBSpline], prefix: str = "") -> dict[str, np.ndarray]:
    return {
        f"{prefix}coef": np.concatenate([s.coef for s in shapes]),
        f"{prefix}n_ctrl": np.array([s.n_ctrl for s in shapes], dtype=np.int64),
        f"{prefix}period": np.array([s.period for s in shapes]),
    }


def _unsplines(arrays: dict[str, np.ndarray], prefix: str = "") -> list[ClosedBSpline]:
    coef, counts = arrays[f"{prefix}coef"], arrays[f"{prefix}n_ctrl"]
    periods = arrays[f"{prefix}period"]
    if coef.ndim != 2 or counts.sum() != len(coef) or len(periods) != len(counts):
        raise ValueError("control points and counts disagree")
    parts = np.split(coef, np.cumsum(counts)[:-1])
    return [ClosedBSpline(c, float(p)) for c, p in zip(parts, periods, strict=True)]


def _encode(obj: object) -> tuple[str, dict[str, np.ndarray], dict[str, Any]]:
    """``kind``, arrays and JSON metadata of an object to store."""
    if isinstance(obj, list | tuple) and obj and all(isinstance(a, AlignedShape) for a in obj):
        arrays = _splines([a.spline for a in obj])
        arrays["matrix"] = np.stack([a.matrix for a in obj]).astype(np.float64)
        arrays["offset"] = np.stack([a.offset for a in obj]).astype(np.float64)
        arrays["fit_error"] = np.array([[a.fit.max_error, a.fit.rms_error] for a in obj])
        arrays["fit_counts"] = np.array([[a.fit.n_ctrl, a.fit.n_points] for a in obj], np.int64)
        arrays["image_shape"] = np.array(
            [a.image_shape if a.image_shape is not None else (-1, -1) for a in obj], np.int64
        )
        arrays["pixel_size"] = np.array([a.pixel_size for a in obj], dtype=np.float64)
        return "class", arrays, {"sources": [a.source for a in obj]}
    if isinstance(obj, ShapeSet):
        arrays = {**_splines(list(obj.shapes)), "weights": np.array(obj.weights)}
        return "set", {**arrays, "length_scale": np.array(obj.length_scale, dtype=float)}, {}
    if isinstance(obj, AffineShapeSpace):
        if obj.q_sampler is not None:
            raise InputError(
                "an affine shape space with a user sampler of q cannot be saved; give it a "
                "covariance",
                source="shapes",
            )
        arrays = {**_splines([obj.base], "base_"), "base_z": np.array(obj.base_z)}
        arrays |= {"mean": np.array(obj.mean), "cov": np.array(obj.cov)}
        return "affine", {**arrays, "length_scale": np.array(obj.length_scale)}, {}
    if isinstance(obj, MatchingErrorModel):
        arrays = {
            **_splines([obj.outline], "outline_"),
            "keypoints": np.array(obj.keypoints),
            "noise_sigma": np.array(obj.noise_sigma),
            "observed_transform": np.array(obj.observed_transform),
            "length_scale": np.array(obj.length_scale),
        }
        return "matching", arrays, {}
    if isinstance(obj, PCAShapeModel):
        arrays = {name: np.array(getattr(obj, name)) for name in ("mean", "modes", "variances")}
        arrays["scalars"] = np.array([obj.period, obj.total_variance])
        arrays["length_scale"] = np.array(obj.length_scale)
        return "pca", arrays, {}
    raise InputError(
        f"expected a list of AlignedShape, a ShapeSet, an AffineShapeSpace, a "
        f"MatchingErrorModel or a PCAShapeModel, got {type(obj).__name__}",
        source="shapes",
    )


def _decode(kind: str, a: dict[str, np.ndarray], meta: dict[str, Any]) -> Stored:
    if kind == "class":
        splines = _unsplines(a)
        sources = meta.get("sources", [None] * len(splines))
        out = []
        for i, spline in enumerate(splines):
            shape = tuple(int(v) for v in a["image_shape"][i])
            fit = FitReport(
                *(float(v) for v in a["fit_error"][i]), *(int(v) for v in a["fit_counts"][i])
            )
            out.append(
                AlignedShape(
                    spline,
                    a["matrix"][i],
                    a["offset"][i],
                    fit,
                    sources[i],
                    None if shape[0] < 0 else shape,
                    float(a["pixel_size"][i]),
                )
            )
        return out
    if kind == "set":
        scales = a.get("length_scale")  # None in a version-1 file: 1 per plain spline
        return ShapeSet(_unsplines(a), a["weights"], length_scale=scales)
    scale = float(a["length_scale"]) if "length_scale" in a else 1.0
    if kind == "affine":
        base = _unsplines(a, "base_")[0]
        return AffineShapeSpace(base, a["base_z"], a["mean"], a["cov"], length_scale=scale)
    if kind == "matching":
        outline = _unsplines(a, "outline_")[0]
        return MatchingErrorModel(
            outline,
            a["keypoints"],
            float(a["noise_sigma"]),
            a["observed_transform"],
            length_scale=scale,
        )
    period, total = (float(v) for v in a["scalars"])
    return PCAShapeModel(a["mean"], a["modes"], a["variances"], period, total, scale)


def _digest(array: np.ndarray) -> str:
    h = hashlib.sha256(f"{array.dtype.str}{array.shape}".encode())
    h.update(np.asarray(array, order="C").tobytes())
    return h.hexdigest()


def save_shapes(obj: Stored, path: str | os.PathLike[str] | BinaryIO) -> Path | BinaryIO:
    """Write a fitted class or a shape model to ``path`` (``.npz`` layout, see module doc).

    Parameters
    ----------
    obj : list of AlignedShape, ShapeSet, AffineShapeSpace, MatchingErrorModel or PCAShapeModel
        What to store (an `AffineShapeSpace` needs a covariance, not a sampler).
    path : path or binary file
        Target file, written as given (no suffix added), or a binary file open for writing.
        The write is not atomic: the CLI writes to a temporary file and renames it.

    Returns
    -------
    Path or binary file
        ``path``.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from planargrasp.shape.analytic import ellipse_points
    >>> from planargrasp.shape.fit import fit_closed_spline
    >>> ellipse, _ = fit_closed_spline(ellipse_points(2.0, 1.0).points, n_ctrl=12)
    >>> f = save_shapes(ShapeSet([ellipse]), tempfile.mkdtemp() + "/e.npz")
    >>> bool(np.array_equal(load_shapes(f).shapes[0].coef, ellipse.coef))
    True
    """
    kind, arrays, meta = _encode(obj)
    arrays = {name: np.asarray(v, order="C") for name, v in arrays.items()}
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "planargrasp_version": planargrasp.__version__,
        **meta,
        "sha256": {name: _digest(v) for name, v in arrays.items()},
    }
    text = json.dumps(meta, allow_nan=False, sort_keys=True).encode()
    if hasattr(path, "write"):
        np.savez(path, metadata=np.frombuffer(text, dtype=np.uint8), **arrays)
        return path
    path = Path(path)
    with open(path, "wb") as f:
        np.savez(f, metadata=np.frombuffer(text, dtype=np.uint8), **arrays)
    return path


class _Invalid(ValueError):
    """A stored value out of range: reported as the field and what was expected."""


def _bad(field: str, message: str) -> _Invalid:
    return _Invalid(f"field {field!r}: {message}")


def _check_archive(zf: zipfile.ZipFile, path: Path) -> dict[str, zipfile.ZipInfo]:
    """The members by array name, after the limits on their number and inflated sizes."""
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise ValueError(f"expected at most {MAX_MEMBERS} arrays, got {len(infos)} archive members")
    total = sum(info.file_size for info in infos)
    if total > MAX_INFLATED_BYTES:
        largest = max(infos, key=lambda info: info.file_size)
        raise InputError(
            f"expected at most {MAX_INFLATED_BYTES / 2**30:g} GiB of arrays once inflated, got "
            f"{total / 1e9:.2f} GB declared by a {path.stat().st_size / 1e6:.2f} MB file (the "
            f"largest, {largest.filename!r}, inflates to {largest.file_size / 1e9:.2f} GB); "
            "nothing was inflated: planargrasp writes no file this large, so this one is "
            "corrupted or hostile",
            source=str(path),
        )
    members: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        name = info.filename.removesuffix(".npy")
        if name == info.filename or name in members or info.is_dir():
            raise ValueError(f"expected distinct .npy archive members, got {info.filename!r}")
        members[name] = info
    if "metadata" not in members:
        raise ValueError("no metadata")
    if members["metadata"].file_size > MAX_METADATA_BYTES:
        raise _bad(
            "metadata",
            f"expected at most {MAX_METADATA_BYTES / 2**20:g} MiB of JSON once inflated, got "
            f"{members['metadata'].file_size / 2**20:.1f} MiB",
        )
    return members


def _expected_dtype(name: str) -> np.dtype:
    if name == "metadata":
        return np.dtype(np.uint8)
    return np.dtype(np.int64 if name in _INT_FIELDS else np.float64)


def _read_member(zf: zipfile.ZipFile, name: str, info: zipfile.ZipInfo) -> np.ndarray:
    """One array, its header checked (dtype, size) before its data is read."""
    with zf.open(info) as f:
        version = np.lib.format.read_magic(f)
        if version not in ((1, 0), (2, 0)):
            raise _bad(name, f"expected a .npy array of version 1.0 or 2.0, got {version}")
        read_header = (
            np.lib.format.read_array_header_1_0
            if version == (1, 0)
            else np.lib.format.read_array_header_2_0
        )
        shape, fortran, dtype = read_header(f)
        expected = _expected_dtype(name)
        if dtype.kind != expected.kind or dtype.itemsize != expected.itemsize:
            raise _bad(
                name,
                f"expected a real {expected.name} array, got dtype {dtype} (complex, string and "
                "object arrays are refused)",
            )
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes > info.file_size:
            raise _bad(
                name,
                f"expected an array that fits its {info.file_size} bytes, got a header "
                f"declaring {shape} ({nbytes} bytes)",
            )
        data = f.read(nbytes)
        if len(data) != nbytes or f.read(1):
            raise _bad(name, f"expected {nbytes} bytes of data for shape {shape}, got another size")
    array = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return array.copy(order="K")


def _json_depth(text: str) -> int:
    """Deepest nesting of brackets in a JSON text, outside strings (no recursion)."""
    bare = re.sub(r'"(?:[^"\\]|\\.)*"', "", text).encode()
    codes = np.frombuffer(bare, dtype=np.uint8)
    step = np.isin(codes, (ord("["), ord("{"))).astype(np.int64)
    step -= np.isin(codes, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def _read(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    with zipfile.ZipFile(path) as zf:
        members = _check_archive(zf, path)
        raw = _read_member(zf, "metadata", members["metadata"])
        text = raw.tobytes().decode()
        depth = _json_depth(text)
        if depth > MAX_JSON_DEPTH:
            raise _bad(
                "metadata",
                f"expected JSON nested at most {MAX_JSON_DEPTH} deep, got {depth} levels",
            )
        meta = json.loads(text)
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError("not a planargrasp shapes file")
        version = meta.get("format_version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise ValueError(f"bad format version {version!r}")
        if version > FORMAT_VERSION:
            raise InputError(
                f"written by planargrasp {meta.get('planargrasp_version', '?')} in format "
                f"version {version}; this planargrasp ({planargrasp.__version__}) reads "
                f"versions 1 to {FORMAT_VERSION}: upgrade planargrasp or re-save the file with "
                "this version",
                source=str(path),
            )
        kind = meta.get("kind")
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r} (expected one of {KINDS})")
        names = set(members) - {"metadata"}
        expected = _fields(kind, version)
        if names != expected:
            missing, extra = sorted(expected - names), sorted(names - expected)
            raise _Invalid(
                f"expected the arrays of a saved {kind!r}, got {missing or 'none'} missing and "
                f"{extra or 'none'} unexpected"
            )
        arrays = {name: _read_member(zf, name, members[name]) for name in sorted(names)}
    return meta, arrays


def _check_splines(a: dict[str, np.ndarray], prefix: str = "", count: int | None = None) -> int:
    """Number of splines of the concatenated layout (shapes and counts checked)."""
    coef, counts, periods = (a[f"{prefix}{n}"] for n in _SPLINE)
    if coef.ndim != 2 or coef.shape[1] != 2:
        raise _bad(f"{prefix}coef", f"expected control points (n, 2), got shape {coef.shape}")
    if counts.ndim != 1 or len(counts) < 1 or (count is not None and len(counts) != count):
        want = "at least one" if count is None else str(count)
        raise _bad(f"{prefix}n_ctrl", f"expected {want} counts (m,), got shape {counts.shape}")
    if counts.min() < 4 or counts.sum() != len(coef):
        raise _bad(
            f"{prefix}n_ctrl",
            f"expected counts of at least 4 summing to the {len(coef)} control points, got "
            f"{counts.min()} to {counts.max()} summing to {counts.sum()}",
        )
    if periods.shape != counts.shape or not (periods > 0).all():
        raise _bad(
            f"{prefix}period",
            f"expected {len(counts)} periods > 0, got shape {periods.shape}, smallest "
            f"{periods.min() if periods.size else 'none'}",
        )
    return len(counts)


def _check_shape(a: dict[str, np.ndarray], name: str, shape: tuple[int, ...]) -> np.ndarray:
    if a[name].shape != shape:
        raise _bad(name, f"expected shape {shape}, got {a[name].shape}")
    return a[name]


def _check_at_least(a: dict[str, np.ndarray], name: str, low: float, strict: bool) -> None:
    v = a[name]
    bad = v <= low if strict else v < low
    if bad.any():
        rel = ">" if strict else ">="
        raise _bad(name, f"expected values {rel} {low:g}, got {v[bad].reshape(-1)[0]!r}")


def _check_class(a: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    m = _check_splines(a)
    matrix = _check_shape(a, "matrix", (m, 2, 2))
    singular = np.linalg.svd(matrix, compute_uv=False)
    bad = ~(singular[:, 1] > singular[:, 0] / _MAX_CONDITION)
    if bad.any():
        i = int(np.argmax(bad))
        raise _bad(
            "matrix",
            f"expected invertible alignments (condition number below {_MAX_CONDITION:g}), got "
            f"{matrix[i].tolist()} for shape {i}",
        )
    _check_shape(a, "offset", (m, 2))
    _check_shape(a, "fit_error", (m, 2))
    _check_at_least(a, "fit_error", 0.0, strict=False)
    counts = _check_shape(a, "fit_counts", (m, 2))
    if (counts < 0).any() or (counts > 2**31).any():
        raise _bad("fit_counts", f"expected counts from 0 to 2**31, got {counts.tolist()}")
    shape = _check_shape(a, "image_shape", (m, 2))
    none = (shape == -1).all(axis=1)
    sane = ((shape >= 1) & (shape <= MAX_IMAGE_SIDE)).all(axis=1)
    if not (none | sane).all():
        i = int(np.argmax(~(none | sane)))
        raise _bad(
            "image_shape",
            f"expected (rows, cols) from 1 to {MAX_IMAGE_SIDE} (or -1, -1 for a point list), "
            f"got {tuple(shape[i].tolist())} for shape {i}",
        )
    _check_shape(a, "pixel_size", (m,))
    _check_at_least(a, "pixel_size", 0.0, strict=True)
    sources = meta.get("sources", [None] * m)
    if not isinstance(sources, list) or len(sources) != m:
        raise _bad("sources", f"expected a list of {m} paths, got {type(sources).__name__}")
    for i, source in enumerate(sources):
        ok = source is None or (
            isinstance(source, str) and 0 < len(source) <= _MAX_SOURCE_CHARS and "\0" not in source
        )
        if not ok:
            raise _bad(
                "sources",
                f"expected a path (a string of 1 to {_MAX_SOURCE_CHARS} characters, no NUL) or "
                f"null, got {str(source)[:80]!r} for shape {i}",
            )


def _check_values(kind: str, a: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Every stored value finite and in range (the objects check their own invariants)."""
    for name, value in a.items():
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            n = int(np.count_nonzero(~np.isfinite(value)))
            raise _bad(name, f"expected finite values, got {n} NaN or infinite")
    if kind == "class":
        _check_class(a, meta)
    elif kind == "set":
        m = _check_splines(a)
        _check_shape(a, "weights", (m,))
        _check_at_least(a, "weights", 0.0, strict=False)
    elif kind == "affine":
        _check_splines(a, "base_", count=1)
        if a["base_z"].ndim != 1:
            raise _bad("base_z", f"expected shape (n,), got {a['base_z'].shape}")
        _check_shape(a, "mean", (8,))
        _check_shape(a, "cov", (8, 8))
    elif kind == "matching":
        _check_splines(a, "outline_", count=1)
        if a["keypoints"].ndim != 2 or a["keypoints"].shape[1] != 2:
            raise _bad("keypoints", f"expected shape (k, 2), got {a['keypoints'].shape}")
        _check_shape(a, "noise_sigma", ())
        _check_at_least(a, "noise_sigma", 0.0, strict=False)
        _check_shape(a, "observed_transform", (2, 3))
    else:
        mean, modes = a["mean"], a["modes"]
        if mean.ndim != 1 or modes.ndim != 2 or modes.shape[1] != len(mean):
            raise _bad("modes", f"expected (k, {len(mean)}), got {modes.shape}")
        _check_shape(a, "variances", (len(modes),))
        _check_at_least(a, "variances", 0.0, strict=False)
        period, total = _check_shape(a, "scalars", (2,))
        if not (period > 0 and total >= 0):
            raise _bad("scalars", f"expected a period > 0 and a variance >= 0, got {period, total}")


def _check_path(path: Path) -> None:
    """A regular file (a FIFO is never opened: it would block)."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise InputError(
            "expected a saved shapes file, got no such file", source=str(path)
        ) from None
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise InputError(
            f"cannot read the saved shapes file ({reason})", source=str(path)
        ) from None
    if not stat.S_ISREG(mode):
        kind = (
            "a folder"
            if stat.S_ISDIR(mode)
            else "a FIFO (named pipe)"
            if stat.S_ISFIFO(mode)
            else "a device or other special file"
        )
        raise InputError(
            f"expected a saved shapes file, got {kind}: not a regular file", source=str(path)
        )


def load_shapes(path: str | os.PathLike[str]) -> Stored:
    """Read a file written by `save_shapes`.

    Parameters
    ----------
    path : path
        A ``.npz`` file of format ``planargrasp-shapes``.

    Returns
    -------
    list of AlignedShape, ShapeSet, AffineShapeSpace, MatchingErrorModel or PCAShapeModel
        What was saved, equal bit for bit.

    Raises
    ------
    InputError
        Naming the file: missing or not a regular file, not a shapes file, truncated or
        corrupted (zip CRC or array checksum), over the size limits (inflated size, metadata
        size or nesting depth: checked before reading), written in a newer format version
        (with the versions involved), or holding invalid values (naming the field: e.g. NaN,
        a singular alignment, a pixel size <= 0, an absurd image shape, complex or string
        control points).
    """
    path = Path(path)
    _check_path(path)
    if not zipfile.is_zipfile(path):
        raise InputError(
            f"expected a planargrasp shapes file (.npz, format {FORMAT}), got a file that is "
            "not an .npz archive (truncated, or of another kind)",
            source=str(path),
        )
    try:
        meta, arrays = _read(path)
        digests = meta.get("sha256", {})
        if not isinstance(digests, dict) or set(digests) != set(arrays):
            raise ValueError("array checksums do not match the metadata")
        if any(_digest(v) != digests[k] for k, v in arrays.items()):
            raise ValueError("array checksums do not match the metadata")
        kind = meta["kind"]
        _check_values(kind, arrays, meta)
        return _decode(kind, arrays, meta)
    except InputError as exc:
        if exc.source == str(path):
            raise
        raise InputError(f"invalid saved shapes: {exc}", source=str(path)) from None
    except _Invalid as exc:
        raise InputError(f"invalid saved shapes, {exc}", source=str(path)) from None
    except (
        OSError,
        EOFError,
        ValueError,
        KeyError,
        IndexError,
        TypeError,
        RecursionError,
        zipfile.BadZipFile,
    ) as exc:
        raise InputError(
            f"expected a planargrasp shapes file (.npz, format {FORMAT} version <= "
            f"{FORMAT_VERSION}); the file is corrupted, truncated or of another kind "
            f"({type(exc).__name__}: {exc})",
            source=str(path),
        ) from None
