"""From camera pixels to the table (robot) frame: a planar homography and a plan's table pose.

A top-down camera sees the table plane through a homography ``H`` (3 x 3, up to scale):
``[x, y, 1] ~ H [u, v, 1]`` with ``(u, v)`` = (column, row) pixel coordinates (the
convention of OpenCV, scikit-image's ``ProjectiveTransform`` and of every image viewer: u
right, v down, pixel centres at whole numbers) and ``(x, y)`` table coordinates in the
calibration's ``units`` (mm by default) in the frame ``frame_id``, right-handed with z up out
of the table. `fit_homography` fits it from at least 4 point pairs (DLT with Hartley's
normalisation, least squares over every pair) and reports the reprojection error in table
units; `Calibration.from_pixel_size` is the affine special case (a pixel size, an origin and
a yaw).

`table_pose` states a grasp in the table frame: the jaw's centre (the midpoint of the two
contacts, each mapped exactly), its yaw (the closing axis, contact 1 to contact 2, CCW from
the table's +x), the width between the contacts, and the quaternion ``(x, y, z, w)`` of that
yaw about the table normal (``geometry_msgs/Pose``'s orientation). The reprojection error
feeds the pose noise (issue 22) as a translation standard deviation of ``rms / sqrt(2)`` per
axis in table units (divide by the local scale, `Calibration.scale_at`, for pixels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.errors import InputError

__all__ = [
    "Calibration",
    "TablePose",
    "calibration_from_dict",
    "fit_homography",
    "image_frame",
    "pose_noise_sigma",
    "table_pose",
]

_COLLINEAR = 1e-6  # smallest singular-value ratio of centred points accepted as "not collinear"
_CONDITION = 1e10  # largest condition number of H accepted


@dataclass(frozen=True, eq=False)
class Calibration:
    """A planar camera-to-table map (see the module docstring).

    Attributes
    ----------
    matrix : (3, 3) float ndarray
        The homography, ``matrix[2, 2] == 1``; read-only.
    frame_id : str
        Name of the table frame (as in ``std_msgs/Header.frame_id``).
    units : str
        Table length unit.
    rms_error, max_error : float
        Reprojection error of the fitted pairs in table units (0 for an exact map).
    n_points : int
        Point pairs it was fitted on (0 for `from_pixel_size`).
    """

    matrix: NDArray[np.float64]
    frame_id: str = "table"
    units: str = "mm"
    rms_error: float = 0.0
    max_error: float = 0.0
    n_points: int = 0
    inverse: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = np.array(self.matrix, dtype=float)
        if m.shape != (3, 3) or not np.isfinite(m).all():
            raise InputError(f"expected a finite (3, 3) homography, got {m.shape}", source="matrix")
        if abs(m[2, 2]) < 1e-300 or np.linalg.cond(m) > _CONDITION:
            raise InputError(
                f"degenerate homography (condition number {np.linalg.cond(m):.3g}, expected under"
                f" {_CONDITION:g}): it maps the image onto a line or a point",
                source="calibration",
            )
        m = m / m[2, 2]
        m.flags.writeable = False
        inv = np.linalg.inv(m)
        inv.flags.writeable = False
        object.__setattr__(self, "matrix", m)
        object.__setattr__(self, "inverse", inv)

    @classmethod
    def from_pixel_size(
        cls,
        pixel_size: float,
        *,
        origin: ArrayLike = (0.0, 0.0),
        yaw: float = 0.0,
        frame_id: str = "table",
        units: str = "mm",
    ) -> Calibration:
        """A camera looking straight down: ``pixel_size`` per pixel, then a yaw and an origin.

        The image's u axis is along the table's x rotated by ``yaw`` (radians), its v axis
        (down in the image) along the table's -y so that the table frame stays right-handed;
        pixel ``(0, 0)`` sits at ``origin`` (table units).
        """
        if not (isinstance(pixel_size, int | float) and np.isfinite(pixel_size) and pixel_size > 0):
            raise InputError(
                f"expected a positive pixel size, got {pixel_size!r}", source="pixel_size"
            )
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, -s], [s, c]]) @ np.diag([pixel_size, -pixel_size])
        m = np.eye(3)
        m[:2, :2] = rot
        m[:2, 2] = np.asarray(origin, dtype=float)
        return cls(m, frame_id=frame_id, units=units)

    def table_from_pixels(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Map ``(..., 2)`` pixel (u, v) = (col, row) positions to table (x, y)."""
        return _apply(self.matrix, np.asarray(uv, dtype=float))

    def pixels_from_table(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Map ``(..., 2)`` table (x, y) points to pixel (u, v)."""
        return _apply(self.inverse, np.asarray(xy, dtype=float))

    def scale_at(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Table length of one pixel at ``(..., 2)`` pixel positions (sqrt of the Jacobian)."""
        uv = np.asarray(uv, dtype=float)
        h = 1e-3
        du = self.table_from_pixels(uv + [h, 0]) - self.table_from_pixels(uv - [h, 0])
        dv = self.table_from_pixels(uv + [0, h]) - self.table_from_pixels(uv - [0, h])
        det = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]
        return np.sqrt(np.abs(det)) / (2 * h)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields (the matrix as nested lists)."""
        return {
            "frame_id": self.frame_id,
            "units": self.units,
            "homography": self.matrix.tolist(),
            "pixel_convention": "u = column, v = row (down), pixel centres at whole numbers",
            "rms_error": float(self.rms_error),
            "max_error": float(self.max_error),
            "n_points": int(self.n_points),
        }


@dataclass(frozen=True)
class TablePose:
    """A grasp in the table frame (`table_pose`); lengths in the calibration's units.

    Attributes
    ----------
    position : (2,) jaw centre (x, y), the midpoint of the contacts.
    yaw : closing axis angle, contact 1 to contact 2, CCW from +x, radians in (-pi, pi].
    width : distance between the contacts.
    quaternion : (4,) ``(x, y, z, w)`` of ``yaw`` about the table normal (+z).
    contacts : (2, 2) ``[finger, xy]`` the contacts.
    approach : (3,) the approach direction, straight down onto the table: ``(0, 0, -1)``.
    """

    position: NDArray[np.float64]
    yaw: float
    width: float
    quaternion: NDArray[np.float64]
    contacts: NDArray[np.float64]
    approach: NDArray[np.float64]


def fit_homography(
    pixels: ArrayLike,
    table: ArrayLike,
    *,
    frame_id: str = "table",
    units: str = "mm",
) -> Calibration:
    """Fit the homography from pixel (u, v) to table (x, y) point pairs (least squares DLT).

    Parameters
    ----------
    pixels : (N, 2) array_like
        (u, v) = (column, row) image positions, N >= 4, not collinear.
    table : (N, 2) array_like
        The same points on the table, in ``units``.
    frame_id, units
        Kept in the result.

    Returns
    -------
    Calibration
        With the reprojection error (table units) of the N pairs.

    Raises
    ------
    InputError
        Shapes that differ or are not (N, 2), fewer than 4 pairs, points that are not finite,
        collinear points (on either side), a degenerate fit (three of four points on a line,
        or points that the map sends across the horizon).
    """
    uv, xy = _pairs(pixels, table)
    tu, nu = _normaliser(uv)
    tx, nx = _normaliser(xy)
    n = len(uv)
    a = np.zeros((2 * n, 9))
    u, v = nu[:, 0], nu[:, 1]
    x, y = nx[:, 0], nx[:, 1]
    one, zero = np.ones(n), np.zeros(n)
    a[0::2] = np.c_[u, v, one, zero, zero, zero, -x * u, -x * v, -x]
    a[1::2] = np.c_[zero, zero, zero, u, v, one, -y * u, -y * v, -y]
    hn = np.linalg.svd(a)[2][-1].reshape(3, 3)
    m = np.linalg.inv(tx) @ hn @ tu
    w = uv @ m[2, :2] + m[2, 2]
    if not (np.all(w > 0) or np.all(w < 0)):
        raise InputError(
            "degenerate homography: the points fall on both sides of its horizon; check that"
            " each pixel pair matches its table point",
            source="calibration",
        )
    cal = Calibration(m, frame_id=frame_id, units=units)
    err = np.linalg.norm(cal.table_from_pixels(uv) - xy, axis=1)
    rms, top = float(np.sqrt(np.mean(err**2))), float(err.max())
    return Calibration(
        cal.matrix, frame_id=frame_id, units=units, rms_error=rms, max_error=top, n_points=n
    )


def table_pose(calibration: Calibration, contacts_rc: ArrayLike) -> TablePose:
    """The table pose of a grasp from its two contacts in an image (see the module docstring).

    Parameters
    ----------
    calibration : Calibration
    contacts_rc : (2, 2) array_like
        ``[finger, (row, col)]`` image contacts (`planargrasp.planning.frames.ImagePlan`'s
        ``contact_rc``), finite.

    Returns
    -------
    TablePose
    """
    rc = np.asarray(contacts_rc, dtype=float)
    if rc.shape != (2, 2) or not np.isfinite(rc).all():
        raise InputError(
            f"expected two finite (row, col) contacts of shape (2, 2), got {rc.shape} (a miss?)",
            source="contacts",
        )
    xy = calibration.table_from_pixels(rc[:, ::-1])
    axis = xy[1] - xy[0]
    yaw = float(np.arctan2(axis[1], axis[0]))
    q = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    return TablePose(xy.mean(axis=0), yaw, float(np.hypot(*axis)), q, xy, np.array([0.0, 0, -1]))


def calibration_from_dict(data: object, *, source: str = "calibration") -> Calibration:
    """A `Calibration` from the calibration file's fields (``planargrasp scene --calibration``).

    Parameters
    ----------
    data : dict
        Either ``{"pixels": [[u, v], ...], "table": [[x, y], ...]}`` (at least 4 pairs, fitted
        by `fit_homography`) or ``{"pixel_size": s, "origin": [x, y], "yaw": rad}``
        (`Calibration.from_pixel_size`), both with optional ``"units"`` (default ``"mm"``)
        and ``"frame_id"`` (default ``"table"``).
    source : str
        The file (or the cell file's table) named in the errors.

    Raises
    ------
    InputError
        Naming ``source``: not a table, neither form, a bad value, too few, collinear or
        degenerate points.
    """
    if not isinstance(data, dict):
        raise InputError(
            f"expected a table with pixels/table or pixel_size, got {type(data).__name__}",
            source=source,
        )
    extra = {k: data[k] for k in ("frame_id", "units") if k in data}
    for key, value in extra.items():
        if not isinstance(value, str) or not value:
            raise InputError(
                f"key {key!r}: expected a non-empty string, got {value!r}", source=source
            )
    known = {"pixels", "table", "pixel_size", "origin", "yaw", "frame_id", "units"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r} (expected keys: {', '.join(sorted(known))})",
            source=source,
        )
    try:
        if "pixels" in data or "table" in data:
            return fit_homography(data.get("pixels", []), data.get("table", []), **extra)
        if "pixel_size" in data:
            yaw = data.get("yaw", 0.0)
            if isinstance(yaw, bool) or not isinstance(yaw, int | float):
                raise InputError(f"key 'yaw': expected a number (rad), got {yaw!r}", source=source)
            size = data["pixel_size"]
            if isinstance(size, bool):
                raise InputError(
                    f"key 'pixel_size': expected a number, got {size!r}", source=source
                )
            return Calibration.from_pixel_size(
                size,
                origin=data.get("origin", (0.0, 0.0)),
                yaw=float(yaw),
                **extra,
            )
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            message = str(exc).removeprefix(f"{exc.source}: ")
        else:
            message = f"bad calibration values ({exc})"
        raise InputError(message, source=source) from None
    raise InputError(
        f'expected "pixels" and "table" point pairs or a "pixel_size", got keys {sorted(data)}',
        source=source,
    )


def image_frame(
    image_shape: tuple[int, int], *, pixel_size: float = 1.0, units: str = "pixel"
) -> Calibration:
    """The target image's own frame as a `Calibration`: x = column, y = ``H - 1 - row`` (up).

    Times ``pixel_size`` (``frame_id`` ``"metric"``) when it is not 1, else in pixels
    (``frame_id`` ``"image"``). With z toward the camera, the frame is right-handed and, for a
    top-down camera, its z is the table's normal, so `table_pose` states a plan in it as in
    the table frame.
    """
    h = int(image_shape[0])
    frame_id = "image" if pixel_size == 1.0 else "metric"
    return Calibration.from_pixel_size(
        float(pixel_size), origin=(0.0, (h - 1) * float(pixel_size)), frame_id=frame_id, units=units
    )


def pose_noise_sigma(calibration: Calibration, uv: ArrayLike, *, floor: float) -> float:
    """The pose-noise translation standard deviation (pixels per axis) a calibration implies.

    ``max(floor, rms_error / sqrt(2) / scale_at(uv))``: the fit's reprojection RMS (a 2-D
    distance, table units) split over the two axes and turned into pixels at ``uv`` (the
    target image's centre), never below ``floor`` (the default 1 px of the pose issue).
    """
    scale = float(calibration.scale_at(np.asarray(uv, dtype=float)))
    return max(float(floor), float(calibration.rms_error) / math.sqrt(2.0) / scale)


def _apply(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    w = p @ m[2, :2] + m[2, 2]
    return (p @ m[:2, :2].T + m[:2, 2]) / w[..., None]


def _pairs(pixels: ArrayLike, table: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    uv, xy = np.asarray(pixels, dtype=float), np.asarray(table, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2 or uv.shape != xy.shape:
        raise InputError(
            f"expected pixel and table points of the same shape (N, 2), got {uv.shape} and"
            f" {xy.shape}",
            source="calibration",
        )
    if len(uv) < 4:
        raise InputError(
            f"expected at least 4 point pairs for a homography, got {len(uv)}",
            source="calibration",
        )
    if not (np.isfinite(uv).all() and np.isfinite(xy).all()):
        raise InputError("expected finite points, got NaN or infinity", source="calibration")
    for name, p in (("pixel", uv), ("table", xy)):
        sv = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
        if sv[1] <= _COLLINEAR * max(sv[0], 1e-300):
            raise InputError(
                f"expected {name} points spread over the plane, got collinear points (singular"
                f" values {sv[0]:.3g}, {sv[1]:.3g})",
                source="calibration",
            )
        if len(p) == 4:
            for i, j, k in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
                d1, d2 = p[j] - p[i], p[k] - p[i]
                if abs(d1[0] * d2[1] - d1[1] * d2[0]) <= _COLLINEAR * sv[0] ** 2:
                    raise InputError(
                        f"degenerate calibration: three of the four {name} points lie on a line"
                        f" (points {i}, {j}, {k}); expected points in general position",
                        source="calibration",
                    )
    return uv, xy


def _normaliser(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hartley's similarity: centroid to 0, mean distance sqrt(2); and the moved points."""
    c = p.mean(axis=0)
    d = np.linalg.norm(p - c, axis=1).mean()
    s = np.sqrt(2) / d
    t = np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])
    return t, (p - c) * s
