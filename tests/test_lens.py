"""Lens undistortion of a calibration (`planargrasp.planning.calibration`, OpenCV's model)."""

from __future__ import annotations

import numpy as np
import pytest

from planargrasp.errors import InputError
from planargrasp.planning.calibration import (
    Calibration,
    LensDistortion,
    fit_homography,
    fit_homography_with_lens,
    lens_from_dict,
    table_pose,
    with_lens,
)

# A 640 x 480 camera with a noticeable barrel distortion and some tangential distortion:
# about 18 px of displacement in the corners.
LENS = LensDistortion(
    fx=600.0, fy=610.0, cx=322.0, cy=236.0, k1=-0.12, k2=0.05, p1=1e-3, p2=-8e-4, k3=-0.01
)
# The ideal (undistorted) camera: table (mm) -> pixels, a slight tilt, ~0.5 mm per pixel.
CAMERA = np.array([[2.0, 0.2, 20.0], [0.1, -2.05, 460.0], [1e-4, 5e-5, 1.0]])


def _ideal(xy):
    return Calibration(CAMERA).table_from_pixels(xy)  # the camera map itself (table -> px)


def test_undistortion_recovers_distorted_points_within_a_micro_pixel():
    rng = np.random.default_rng(0)
    uv = np.c_[rng.uniform(0, 640, 2000), rng.uniform(0, 480, 2000)]
    seen = LENS.distort(uv)
    shift = np.linalg.norm(seen - uv, axis=1)
    assert shift.max() > 5  # the distortion is not negligible
    np.testing.assert_allclose(LENS.undistort(seen), uv, rtol=0, atol=1e-6)
    # batch axes first: any leading shape
    np.testing.assert_allclose(LENS.undistort(seen.reshape(20, 100, 2)), uv.reshape(20, 100, 2))


def test_opencv_arrays_give_the_same_lens():
    k = [[600.0, 0, 322.0], [0, 610.0, 236.0], [0, 0, 1]]
    lens = LensDistortion.from_opencv(k, [-0.12, 0.05, 1e-3, -8e-4, -0.01])
    assert lens == LENS
    assert lens_from_dict({"camera_matrix": k, "dist_coeffs": [-0.12, 0.05, 1e-3, -8e-4]}).k3 == 0
    assert lens_from_dict(LENS.as_dict()) == LENS
    assert lens_from_dict(None) is None


@pytest.mark.parametrize("k", range(4))
def test_table_pose_through_a_distorting_lens_equals_the_known_pose(k):
    rng = np.random.default_rng(20 + k)
    gx, gy = np.meshgrid(np.linspace(0, 300, 6), np.linspace(0, 200, 5))
    xy = np.c_[gx.ravel(), gy.ravel()]
    seen = LENS.distort(_ideal(xy)) + rng.normal(scale=0.2, size=xy.shape)  # px
    cal = fit_homography_with_lens(seen, xy, lens=LENS)
    plain = fit_homography(seen, xy)  # the lens ignored
    assert cal.rms_error < 0.3 < plain.rms_error  # in mm
    centre, yaw, width = rng.uniform([40, 40], [260, 160]), rng.uniform(-np.pi, np.pi), 60.0
    axis = np.array([np.cos(yaw), np.sin(yaw)])
    contacts = np.stack([centre - width / 2 * axis, centre + width / 2 * axis])
    rc = LENS.distort(_ideal(contacts))[:, ::-1]  # the grasp's contacts as the camera sees them
    pose = table_pose(cal, rc)
    assert np.linalg.norm(pose.position - centre) < 0.5
    assert abs(np.angle(np.exp(1j * (pose.yaw - yaw)))) < np.deg2rad(0.2)
    assert abs(pose.width - width) < 0.5
    # the way back shows the camera's pixels
    np.testing.assert_allclose(cal.pixels_from_table(pose.contacts), rc[:, ::-1], atol=1e-6)


def test_with_lens_keeps_the_homography_and_records_the_lens():
    cal = with_lens(Calibration(CAMERA, units="mm"), LENS)
    d = cal.as_dict()
    assert d["lens"] == LENS.as_dict() and d["homography_of"] == "undistorted pixels"
    np.testing.assert_allclose(cal.matrix, Calibration(CAMERA).matrix)
    assert with_lens(cal, None) is cal


def test_bad_lenses_are_clear_errors():
    with pytest.raises(InputError, match="positive focal length"):
        LensDistortion(fx=0.0, fy=1.0, cx=0.0, cy=0.0)
    with pytest.raises(InputError, match="finite"):
        LensDistortion(fx=1.0, fy=1.0, cx=0.0, cy=0.0, k1=float("nan"))
    with pytest.raises(InputError, match="4 or 5 distortion coefficients"):
        LensDistortion.from_opencv(np.eye(3), [0.1, 0.2])
    with pytest.raises(InputError, match="fx, fy, cx, cy required"):
        lens_from_dict({"fx": 1.0, "k1": 0.1})
    with pytest.raises(InputError, match="LensDistortion"):
        with_lens(Calibration(CAMERA), {"fx": 1.0})
    folded = LensDistortion(fx=100.0, fy=100.0, cx=0.0, cy=0.0, k1=-0.5)  # folds at r = 0.8
    with pytest.raises(InputError, match="cannot invert"):
        folded.undistort([[150.0, 0.0]])
