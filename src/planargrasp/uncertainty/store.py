"""Save and load fitted shape classes and shape models (``.npz`` with JSON metadata).

One file holds one of: a fitted class (the `AlignedShape` list `load_class` returns: aligned
splines, their maps back to the images, fit reports), a `ShapeSet`, an `AffineShapeSpace`
(Gaussian ``q``; a user sampler cannot be saved), a `MatchingErrorModel` or a
`PCAShapeModel`. The format is documented in ``docs/file-formats.md``: a NumPy ``.npz``
archive (no pickles) of float64/int64 arrays plus ``metadata``, UTF-8 JSON bytes with
``format = "planargrasp-shapes"``, ``format_version``, ``kind``, the writing
``planargrasp_version`` and the SHA-256 of every array. Floats are stored bit for bit, so maps
from a loaded file are bit-identical to maps from the objects that were saved.

Reading checks the archive (zip CRC), the format name, the version (a newer one is refused
with the reason), every array's checksum and the objects' own invariants; any failure is an
`InputError` naming the file.
"""

from __future__ import annotations

import hashlib
import json
import os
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

__all__ = ["FORMAT", "FORMAT_VERSION", "KINDS", "load_shapes", "save_shapes"]

FORMAT = "planargrasp-shapes"
FORMAT_VERSION = 1
"""Version of the layout written by `save_shapes`; `load_shapes` reads versions 1 to this."""
KINDS = ("class", "set", "affine", "matching", "pca")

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
        return "set", {**_splines(list(obj.shapes)), "weights": np.array(obj.weights)}, {}
    if isinstance(obj, AffineShapeSpace):
        if obj.q_sampler is not None:
            raise InputError(
                "an affine shape space with a user sampler of q cannot be saved; give it a "
                "covariance",
                source="shapes",
            )
        arrays = {**_splines([obj.base], "base_"), "base_z": np.array(obj.base_z)}
        return "affine", {**arrays, "mean": np.array(obj.mean), "cov": np.array(obj.cov)}, {}
    if isinstance(obj, MatchingErrorModel):
        arrays = {
            **_splines([obj.outline], "outline_"),
            "keypoints": np.array(obj.keypoints),
            "noise_sigma": np.array(obj.noise_sigma),
            "observed_transform": np.array(obj.observed_transform),
        }
        return "matching", arrays, {}
    if isinstance(obj, PCAShapeModel):
        arrays = {name: np.array(getattr(obj, name)) for name in ("mean", "modes", "variances")}
        arrays["scalars"] = np.array([obj.period, obj.total_variance])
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
        return ShapeSet(_unsplines(a), a["weights"])
    if kind == "affine":
        return AffineShapeSpace(_unsplines(a, "base_")[0], a["base_z"], a["mean"], a["cov"])
    if kind == "matching":
        outline = _unsplines(a, "outline_")[0]
        return MatchingErrorModel(
            outline, a["keypoints"], float(a["noise_sigma"]), a["observed_transform"]
        )
    period, total = (float(v) for v in a["scalars"])
    return PCAShapeModel(a["mean"], a["modes"], a["variances"], period, total)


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


def _read(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as archive:
        if "metadata" not in archive.files:
            raise ValueError("no metadata")
        meta = json.loads(archive["metadata"].tobytes().decode())
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError("not a planargrasp shapes file")
        version = meta.get("format_version")
        if not isinstance(version, int) or version < 1:
            raise ValueError(f"bad format version {version!r}")
        if version > FORMAT_VERSION:
            raise InputError(
                f"written by planargrasp {meta.get('planargrasp_version', '?')} in format "
                f"version {version}; this planargrasp ({planargrasp.__version__}) reads "
                f"versions 1 to {FORMAT_VERSION}: upgrade planargrasp or re-save the file with "
                "this version",
                source=str(path),
            )
        arrays = {name: archive[name] for name in archive.files if name != "metadata"}
    return meta, arrays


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
        Naming the file: missing, not a shapes file, truncated or corrupted (zip CRC or array
        checksum), written in a newer format version (with the versions involved), or holding
        invalid values.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("expected a saved shapes file, got no such file", source=str(path))
    if not zipfile.is_zipfile(path):
        raise InputError(
            f"expected a planargrasp shapes file (.npz, format {FORMAT}), got a file that is "
            "not an .npz archive (truncated, or of another kind)",
            source=str(path),
        )
    try:
        meta, arrays = _read(path)
        digests = meta.get("sha256", {})
        if set(digests) != set(arrays) or any(_digest(v) != digests[k] for k, v in arrays.items()):
            raise ValueError("array checksums do not match the metadata")
        kind = meta.get("kind")
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r} (expected one of {KINDS})")
        return _decode(kind, arrays, meta)
    except InputError as exc:
        if exc.source == str(path):
            raise
        raise InputError(f"invalid saved shapes: {exc}", source=str(path)) from None
    except (
        OSError,
        EOFError,
        ValueError,
        KeyError,
        IndexError,
        TypeError,
        zipfile.BadZipFile,
    ) as exc:
        raise InputError(
            f"expected a planargrasp shapes file (.npz, format {FORMAT} version <= "
            f"{FORMAT_VERSION}); the file is corrupted, truncated or of another kind "
            f"({type(exc).__name__}: {exc})",
            source=str(path),
        ) from None
