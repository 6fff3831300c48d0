"""The xarray-free NetCDF writer (`MapStack.netcdf`) against today's writer (`save_maps`)."""

import io
import subprocess
import sys

import h5py
import numpy as np
import pytest
import xarray as xr

from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.maps import load_maps, map_estimates, save_maps
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline


@pytest.fixture(scope="module")
def ellipses():
    return [fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=48)[0] for b in (0.6, 0.8)]


def _attribute(obj, key: str) -> tuple:
    """An attribute's HDF5 form: its type class (with a string's encoding and whether it is
    variable-length), its shape and its value; references as the names they point to."""
    aid = obj.attrs.get_id(key)
    kind = aid.get_type()
    form = [type(kind).__name__, aid.get_space().get_simple_extent_dims()]
    if isinstance(kind, h5py.h5t.TypeStringID):
        form += [kind.is_variable_str(), kind.get_cset()]
    value = obj.attrs[key]
    if key == "DIMENSION_LIST":
        value = [[obj.file[r].name for r in refs] for refs in value]
    elif key == "REFERENCE_LIST":
        value = sorted((obj.file[r].name, int(i)) for r, i in value)
    elif isinstance(value, np.ndarray):
        value = (value.dtype.str, value.tolist())
    return (*form, repr(value))


def _layout(data: bytes) -> dict:
    """Each HDF5 object's attributes (`_attribute`), dtype, fill value, chunks and filters,
    and the file's attributes (all but the writer's name and versions)."""
    out = {}
    with h5py.File(io.BytesIO(data), "r") as f:
        out["/"] = {k: _attribute(f, k) for k in f.attrs if k != "_NCProperties"}
        out["/_NCProperties"] = _attribute(f, "_NCProperties")[:4]  # a fixed-length ASCII text

        def visit(name, obj):
            out[name] = (
                {k: _attribute(obj, k) for k in obj.attrs},
                obj.dtype.str,
                repr(obj.fillvalue),
                obj.chunks,
                obj.compression,
                obj.compression_opts,
                obj.shuffle,
                obj.id.get_create_plist().get_attr_creation_order(),
            )

        f.visititems(visit)
    return out


@pytest.mark.parametrize("kind", ["independent", "parallel"])
@pytest.mark.parametrize("compress", [True, False])
def test_netcdf_writer_matches_xarray(tmp_path, ellipses, kind, compress):
    stack = map_estimates(ellipses, [0.0, 0.4], resolution=24, gripper=Gripper(kind=kind))
    extra = {"center_warnings": "a note"}
    ds = stack.to_dataset()
    ds.attrs.update(extra)
    old = io.BytesIO()
    save_maps(ds, old, compress=compress)
    new = stack.netcdf(attrs=extra, compress=compress)
    (tmp_path / "new.nc").write_bytes(new)
    back = load_maps(tmp_path / "new.nc")
    xr.testing.assert_identical(back, ds)
    (tmp_path / "old.nc").write_bytes(old.getvalue())
    xr.testing.assert_identical(back, load_maps(tmp_path / "old.nc"))
    assert list(back.variables) == list(ds.variables)
    # the same attributes (HDF5 types and values), dimension scales, chunks and filters
    assert _layout(new) == _layout(old.getvalue())
    for name in ds.variables:
        with xr.open_dataset(tmp_path / "new.nc", engine="h5netcdf") as a:
            with xr.open_dataset(tmp_path / "old.nc", engine="h5netcdf") as b:
                assert a[name].encoding.get("coordinates") == b[name].encoding.get("coordinates")
                assert a[name].encoding["zlib"] == b[name].encoding["zlib"]


def test_netcdf_writer_needs_no_xarray(tmp_path, ellipses):
    code = (
        "import sys\n"
        "from planargrasp.planning.maps import map_estimates\n"
        "from planargrasp.shape.analytic import ellipse_points\n"
        "from planargrasp.shape.fit import fit_closed_spline\n"
        "s = [fit_closed_spline(ellipse_points(2.0, 0.7).points, n_ctrl=48)[0]] * 2\n"
        "data = map_estimates(s, [0.0], resolution=16).netcdf()\n"
        "assert data[:4] == b'\\x89HDF', data[:8]\n"
        "print(sorted(m for m in ('xarray', 'pandas', 'dask') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_netcdf_writer_leaves_min_friction_to_xarray(tmp_path, ellipses):
    from planargrasp.grasp.metric import Metric

    stack = map_estimates(ellipses, [0.0], resolution=16, metric=Metric(kind="min-friction"))
    assert stack.ladder is not None
    with pytest.raises(ValueError, match="ladder is written through to_dataset"):
        stack.netcdf()
    ds = stack.to_dataset()
    xr.testing.assert_identical(load_maps(save_maps(ds, tmp_path / "m.nc")), ds)
    assert np.isfinite(ds["probability"]).any()


def test_netcdf_writer_wants_a_coordinate_per_dimension():
    from planargrasp.planning._netcdf import netcdf_bytes

    data = {"p": (("center", "theta"), np.zeros((1, 4)), {})}
    coords = {"center": (("center",), np.zeros(1), {})}
    with pytest.raises(ValueError, match=r"coordinate variable per dimension.*\['theta'\]"):
        netcdf_bytes(data, coords, {})
    full = netcdf_bytes(data, {**coords, "theta": (("theta",), np.arange(4.0), {})}, {"a": 1})
    with h5py.File(io.BytesIO(full), "r") as f:
        assert [s.name for s in f["p"].dims[1].values()] == ["/theta"]
        assert f.attrs["a"].tolist() == [1]


@pytest.mark.parametrize(
    "value",
    ["", "µ-Grad ünïcode", 3, np.int64(5), 0.5, np.arange(3), [1.0, 2.0], ["a", "b"], b"abc"],
)
def test_netcdf_writer_attributes_are_h5netcdfs(value):
    """Each NetCDF attribute type is written as h5netcdf writes it (HDF5 type, shape, value),
    and what NetCDF has not (booleans, None) is refused by name, as h5netcdf refuses it."""
    import h5netcdf

    from planargrasp.planning._netcdf import netcdf_bytes

    ref = io.BytesIO()
    with h5netcdf.File(ref, "w", invalid_netcdf=None, decode_vlen_strings=False) as f:
        f.attrs["a"] = value
    one = {"c": (("c",), np.zeros(1), {})}
    new = netcdf_bytes({"p": (("c",), np.zeros(1), {})}, one, {"a": value})
    with h5py.File(io.BytesIO(ref.getvalue()), "r") as f, h5py.File(io.BytesIO(new), "r") as g:
        assert _attribute(g, "a") == _attribute(f, "a")


@pytest.mark.parametrize("value", [True, np.bool_(False), None, np.zeros((2, 2))])
def test_netcdf_writer_refuses_what_netcdf_has_not(value):
    from planargrasp.planning._netcdf import netcdf_bytes

    one = {"c": (("c",), np.zeros(1), {})}
    with pytest.raises(TypeError, match="attribute 'a' to be a string, a number"):
        netcdf_bytes({"p": (("c",), np.zeros(1), {"a": value})}, one, {})
