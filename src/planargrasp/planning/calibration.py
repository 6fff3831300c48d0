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
    "LensCalibration",
    "LensDistortion",
    "TablePose",
    "calibration_from_dict",
    "fit_homography",
    "fit_homography_with_lens",
    "image_frame",
    "lens_from_dict",
    "pose_noise_sigma",
    "table_pose",
    "with_lens",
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
        (`Calibration.from_pixel_size`), both with optional ``"units"`` (default ``"mm"``),
        ``"frame_id"`` (default ``"table"``) and ``"lens"`` (`lens_from_dict`: the pixels are
        undistorted before the homography, which is then fitted on undistorted pixels).
    source : str
        The file (or the cell file's table) named in the errors.

    Returns
    -------
    Calibration
        A `LensCalibration` when the data has a ``"lens"``.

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
    known = {"pixels", "table", "pixel_size", "origin", "yaw", "frame_id", "units", "lens"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r} (expected keys: {', '.join(sorted(known))})",
            source=source,
        )
    try:
        lens = lens_from_dict(data.get("lens"))
        if "pixels" in data or "table" in data:
            pixels, table = data.get("pixels", []), data.get("table", [])
            return fit_homography_with_lens(pixels, table, lens=lens, **extra)
        if "pixel_size" in data:
            yaw = data.get("yaw", 0.0)
            if isinstance(yaw, bool) or not isinstance(yaw, int | float):
                raise InputError(f"key 'yaw': expected a number (rad), got {yaw!r}", source=source)
            size = data["pixel_size"]
            if isinstance(size, bool):
                raise InputError(
                    f"key 'pixel_size': expected a number, got {size!r}", source=source
                )
            cal = Calibration.from_pixel_size(
                size,
                origin=data.get("origin", (0.0, 0.0)),
                yaw=float(yaw),
                **extra,
            )
            return with_lens(cal, lens)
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

    Parameters
    ----------
    image_shape : (int, int)
        The target image's rows and columns.
    pixel_size : float
        The length of one pixel (1: pixels).
    units : str
        The name of the lengths' unit.

    Returns
    -------
    Calibration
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

    Parameters
    ----------
    calibration : Calibration
    uv : (2,) array_like
        Where the scale is taken, (u, v) pixels.
    floor : float
        The smallest value returned (pixels).

    Returns
    -------
    float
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


# ----------------------------------------------------------------------------- lens undistortion


@dataclass(frozen=True)
class LensDistortion:
    """A camera's lens distortion, in OpenCV's convention (Brown-Conrady, radial + tangential).

    A pixel ``(u, v)`` of the ideal (pinhole) camera has normalised coordinates
    ``x = (u - cx) / fx``, ``y = (v - cy) / fy``; the lens moves it to ``(x_d, y_d)`` with
    ``r^2 = x^2 + y^2``::

        x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
        y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y

    and the image shows it at ``(fx x_d + cx, fy y_d + cy)`` (OpenCV's ``distCoeffs`` =
    ``(k1, k2, p1, p2[, k3])`` with the camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``).
    `undistort` inverts it as OpenCV's ``undistortPoints`` does (the fixed point
    ``x = (x_d - tangential(x)) / radial(x)``), then polishes with Newton steps so that the
    result maps back within 1e-9 px (`distort` of it).

    Attributes
    ----------
    fx, fy : float
        Focal lengths in pixels (> 0).
    cx, cy : float
        Principal point in pixels (u = column, v = row).
    k1, k2, k3 : float
        Radial coefficients.
    p1, p2 : float
        Tangential coefficients.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"expected a number, got {value!r}", source=name)
            if not np.isfinite(value) or (name in ("fx", "fy") and value <= 0):
                what = "a positive focal length in pixels" if name in ("fx", "fy") else "finite"
                raise InputError(f"expected {what}, got {value!r}", source=name)
            object.__setattr__(self, name, float(value))

    @classmethod
    def from_opencv(cls, camera_matrix: ArrayLike, dist_coeffs: ArrayLike) -> LensDistortion:
        """From OpenCV's ``cameraMatrix`` (3, 3) and ``distCoeffs`` (4 or 5: k1, k2, p1, p2, k3)."""
        k = np.asarray(camera_matrix, dtype=float)
        d = np.asarray(dist_coeffs, dtype=float).ravel()
        if k.shape != (3, 3):
            raise InputError(f"expected a (3, 3) camera matrix, got {k.shape}", source="camera")
        if d.size not in (4, 5):
            raise InputError(
                f"expected 4 or 5 distortion coefficients (k1, k2, p1, p2[, k3]), got {d.size}",
                source="dist_coeffs",
            )
        d = np.r_[d, 0.0][:5]
        return cls(k[0, 0], k[1, 1], k[0, 2], k[1, 2], d[0], d[1], d[2], d[3], d[4])

    def _normalised(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (uv[..., 0] - self.cx) / self.fx, (uv[..., 1] - self.cy) / self.fy

    def _forward(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r2 = x * x + y * y
        radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xd = x * radial + 2 * self.p1 * x * y + self.p2 * (r2 + 2 * x * x)
        yd = y * radial + self.p1 * (r2 + 2 * y * y) + 2 * self.p2 * x * y
        return xd, yd

    def distort(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Where the lens shows ``(..., 2)`` ideal pixel positions (u, v)."""
        uv = np.asarray(uv, dtype=float)
        xd, yd = self._forward(*self._normalised(uv))
        return np.stack([self.fx * xd + self.cx, self.fy * yd + self.cy], axis=-1)

    def undistort(self, uv: ArrayLike) -> NDArray[np.float64]:
        """The ideal pixel positions of ``(..., 2)`` observed (distorted) ones (u, v).

        Raises
        ------
        InputError
            Points the iteration cannot invert (beyond the lens model's fold, or not finite).
        """
        uv = np.asarray(uv, dtype=float)
        xd, yd = self._normalised(uv)
        x, y = xd.copy(), yd.copy()
        for _ in range(20):  # OpenCV's fixed point
            r2 = x * x + y * y
            radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
            dx = 2 * self.p1 * x * y + self.p2 * (r2 + 2 * x * x)
            dy = self.p1 * (r2 + 2 * y * y) + 2 * self.p2 * x * y
            x, y = (xd - dx) / radial, (yd - dy) / radial
        for _ in range(8):  # Newton on forward(x, y) = (xd, yd)
            fx_, fy_ = self._forward(x, y)
            ex, ey = fx_ - xd, fy_ - yd
            (a, b), (c, d) = self._jacobian(x, y)
            det = a * d - b * c
            with np.errstate(divide="ignore", invalid="ignore"):
                x, y = x - (d * ex - b * ey) / det, y - (a * ey - c * ex) / det
        out = np.stack([self.fx * x + self.cx, self.fy * y + self.cy], axis=-1)
        back = self.distort(out)
        if not (np.isfinite(out).all() and np.allclose(back, uv, rtol=0, atol=1e-6)):
            raise InputError(
                "expected pixel positions inside the lens model's valid region, got points that"
                " the undistortion cannot invert (check the distortion coefficients)",
                source="lens",
            )
        return out

    def _jacobian(self, x: np.ndarray, y: np.ndarray) -> tuple[tuple, tuple]:
        r2 = x * x + y * y
        radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        dradial = self.k1 + r2 * (2 * self.k2 + 3 * self.k3 * r2)  # d radial / d r2
        p1, p2 = self.p1, self.p2
        a = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x
        b = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y
        c = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y
        d = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x
        return (a, b), (c, d)

    def as_dict(self) -> dict[str, float]:
        """JSON-ready fields (OpenCV's names)."""
        return {k: getattr(self, k) for k in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")}


@dataclass(frozen=True, eq=False)
class LensCalibration(Calibration):
    """A `Calibration` whose pixels are first undistorted by a `LensDistortion`.

    ``matrix`` maps *undistorted* pixels to the table; `table_from_pixels` takes the pixels as
    the camera shows them (distorted), undistorts them, then applies the homography;
    `pixels_from_table` is the way back (homography inverse, then `LensDistortion.distort`).
    Everything that maps points through a calibration (`table_pose`, scenes) thus corrects the
    lens. Build one with `with_lens` or `fit_homography_with_lens`.

    Attributes
    ----------
    matrix, frame_id, units, rms_error, max_error, n_points
        As in `Calibration` (``matrix`` of the undistorted pixels).
    lens : LensDistortion or None
        The lens in front of the homography.
    """

    lens: LensDistortion | None = None

    def table_from_pixels(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Map ``(..., 2)`` observed pixel (u, v) positions to table (x, y) (undistorted first)."""
        uv = np.asarray(uv, dtype=float)
        if self.lens is not None:
            uv = self.lens.undistort(uv)
        return _apply(self.matrix, uv)

    def pixels_from_table(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Map ``(..., 2)`` table (x, y) points to the pixels (u, v) the camera shows."""
        uv = _apply(self.inverse, np.asarray(xy, dtype=float))
        return uv if self.lens is None else self.lens.distort(uv)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields, with ``lens`` (the coefficients) and the homography's convention."""
        out = super().as_dict()
        out["lens"] = None if self.lens is None else self.lens.as_dict()
        out["homography_of"] = "undistorted pixels" if self.lens is not None else "pixels"
        return out


def with_lens(calibration: Calibration, lens: LensDistortion | None) -> Calibration:
    """``calibration`` (its homography taken on undistorted pixels) with ``lens`` in front.

    Parameters
    ----------
    calibration : Calibration
        The homography of undistorted pixels (``from_pixel_size`` or `fit_homography`).
    lens : LensDistortion or None
        None returns ``calibration`` itself.

    Returns
    -------
    Calibration
        A `LensCalibration`.
    """
    if lens is None:
        return calibration
    if not isinstance(lens, LensDistortion):
        raise InputError(f"expected a LensDistortion, got {type(lens).__name__}", source="lens")
    return LensCalibration(
        calibration.matrix,
        frame_id=calibration.frame_id,
        units=calibration.units,
        rms_error=calibration.rms_error,
        max_error=calibration.max_error,
        n_points=calibration.n_points,
        lens=lens,
    )


def fit_homography_with_lens(
    pixels: ArrayLike,
    table: ArrayLike,
    *,
    lens: LensDistortion | None,
    frame_id: str = "table",
    units: str = "mm",
) -> Calibration:
    """`fit_homography` on observed pixels undistorted by ``lens`` first (``None``: as it is).

    Parameters
    ----------
    pixels : (N, 2) array_like
        Observed (distorted) (u, v) = (column, row) positions, N >= 4.
    table : (N, 2) array_like
        The same points on the table, in ``units``.
    lens : LensDistortion or None
        The camera's lens.
    frame_id, units
        As in `fit_homography`.

    Returns
    -------
    Calibration
        A `LensCalibration` with the reprojection error of the undistorted pixels (table
        units).
    """
    uv = np.asarray(pixels, dtype=float)
    if lens is not None and uv.ndim == 2 and uv.shape[-1] == 2 and np.isfinite(uv).all():
        uv = lens.undistort(uv)
    return with_lens(fit_homography(uv, table, frame_id=frame_id, units=units), lens)


def lens_from_dict(data: object) -> LensDistortion | None:
    """The lens of a calibration file's ``"lens"`` entry (None when absent).

    Either OpenCV's names ``{"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}`` (the
    coefficients default to 0, ``fx``, ``fy``, ``cx``, ``cy`` required), or OpenCV's arrays
    ``{"camera_matrix": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], "dist_coeffs": [k1, k2, p1,
    p2(, k3)]}``.

    Parameters
    ----------
    data : dict or None
        The entry as read from JSON or TOML.

    Returns
    -------
    LensDistortion or None
    """
    if data is None:
        return None
    if not isinstance(data, dict):
        raise InputError(
            f"expected the lens as an object of fx, fy, cx, cy, k1, k2, p1, p2, k3, got {data!r}",
            source="lens",
        )
    if "camera_matrix" in data or "dist_coeffs" in data:
        return LensDistortion.from_opencv(
            data.get("camera_matrix", np.zeros((0,))), data.get("dist_coeffs", [])
        )
    names = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
    unknown = sorted(set(data) - set(names))
    missing = [k for k in names[:4] if k not in data]
    if unknown or missing:
        raise InputError(
            f"expected lens keys {', '.join(names)} (fx, fy, cx, cy required), got {sorted(data)}",
            source="lens",
        )
    return LensDistortion(**data)
