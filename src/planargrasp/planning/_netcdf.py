"""NetCDF-4 maps written with h5py alone: the file `xarray.Dataset.to_netcdf` writes, no xarray.

Importing xarray for one write costs about 1 s at start-up (pandas, and dask with distributed,
which ``to_netcdf`` imports for its locks), and h5netcdf's bookkeeping (it looks every
dimension up again through h5py at each variable) cost 45 ms of the 77 ms a 20-bottle map
took to write. A map dataset is plain: float64 variables over named dimensions, a dimension
coordinate per dimension, two auxiliary coordinates (``center_x``, ``center_y``) and
attributes that are already NetCDF-safe (`planargrasp.planning.dataset`). For it this module
writes what xarray's h5netcdf backend writes, in the NetCDF-4 format's HDF5 conventions: the
global attributes (a string as one UTF-8 string, a number as a 1-D array), each variable
(data variables first, then coordinates, in their order; the groups track creation order)
created with a NaN fill value, gzip at the given level after HDF5's byte shuffle for the data
variables; each dimension
coordinate made a dimension scale with its ``_Netcdf4Dimid``; every other variable's axes
attached to their scales, its ``_Netcdf4Coordinates`` (the dimension ids), ``_FillValue``
NaN, its attributes and a ``coordinates`` attribute naming the auxiliary coordinates whose
dimensions it spans (sorted, as xarray's CF encoder does); last ``_NCProperties``.
``tests/test_netcdf_writer.py`` checks each object's attributes (HDF5 types and values), the
scales, chunks and filters against the file xarray writes, and that `xarray.open_dataset`
reads it back identical to the dataset; netCDF4-python (netcdf-c 4.10.1) read the two files
the same too (a try-out, not a test: netcdf-c is not a dependency).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__: list[str] = []  # netcdf_bytes: save_maps's writer

Part = tuple[tuple[str, ...], np.ndarray, Mapping[str, Any]]


def netcdf_bytes(
    data: Mapping[str, Part],
    coords: Mapping[str, Part],
    attrs: Mapping[str, Any],
    *,
    complevel: int = 1,
) -> bytes:
    """A NetCDF-4 file of float64 variables, as `xarray.Dataset.to_netcdf` (h5netcdf) writes it.

    Parameters
    ----------
    data : mapping name -> (dims, array, attrs)
        The data variables, float64, in file order.
    coords : mapping name -> (dims, array, attrs)
        The coordinates, float64: one per dimension named after it, and auxiliary ones.
    attrs : mapping
        The dataset attributes (NetCDF-safe: str, int, float or a 1-D numeric array).
    complevel : int
        Gzip level of the data variables (after the byte shuffle); 0 writes them uncompressed.

    Returns
    -------
    bytes
        The file.

    Raises
    ------
    ValueError
        A dimension without its coordinate variable (the map datasets have one for each).
    """
    import h5py

    sizes: dict[str, int] = {}
    for dims, array, _ in (*data.values(), *coords.values()):
        sizes.update(zip(dims, np.shape(array), strict=True))
    lacking = [name for name in sizes if coords.get(name, ((),))[0] != (name,)]
    if lacking:
        raise ValueError(f"expected a coordinate variable per dimension, got none for {lacking}")
    auxiliary = {name: part[0] for name, part in coords.items() if part[0] != (name,)}
    dim_ids = {name: np.int32(i) for i, name in enumerate(sizes)}  # in order of first use
    variables = {**data, **coords}
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", track_order=True) as f:  # variables listed in creation order
        for key, value in attrs.items():
            f.attrs[key] = _attribute(key, value)
        made = {}
        for name, (_, array, _) in variables.items():
            kwargs: dict[str, Any] = {}
            if name in data and complevel and np.ndim(array):
                kwargs = {"compression": "gzip", "compression_opts": complevel, "shuffle": True}
            made[name] = f.create_dataset(
                name,
                data=np.asarray(array, dtype=np.float64),
                fillvalue=np.nan,
                track_order=True,
                **kwargs,
            )
        for name in sizes:  # the dimensions: their coordinate variables, as scales
            made[name].attrs["_Netcdf4Dimid"] = dim_ids[name]
            made[name].make_scale(name)
        for name, (dims, _, var_attrs) in variables.items():
            var = made[name]
            for axis, dim in enumerate(dims):
                if dim != name:
                    var.dims[axis].attach_scale(made[dim])
            var.attrs["_Netcdf4Coordinates"] = np.array([dim_ids[d] for d in dims], np.int32)
            var.attrs["_FillValue"] = np.array([np.nan])
            for key, value in var_attrs.items():
                var.attrs[key] = _attribute(key, value)
            spanned = sorted(
                aux
                for aux, aux_dims in auxiliary.items()
                if name not in auxiliary and name not in dims and set(aux_dims) <= set(dims)
            )
            if spanned:
                var.attrs["coordinates"] = " ".join(spanned)
        f.attrs["_NCProperties"] = np.bytes_(
            f"version=2,h5py={h5py.__version__},hdf5={h5py.version.hdf5_version}"
        )
    return buffer.getvalue()


def _attribute(key: str, value: Any) -> Any:
    """An attribute as NetCDF-4 holds it (as h5netcdf writes it): a string as one UTF-8 string
    (bytes: ASCII), strings as an array of them, a number or numbers as a 1-D array (a NetCDF
    attribute has no scalar form). Booleans and other objects are not NetCDF: a `TypeError`
    naming ``key``."""
    import h5py

    if isinstance(value, bytes | np.bytes_):  # an ASCII string
        return np.array(value, dtype=h5py.string_dtype("ascii"))
    if isinstance(value, str):
        return value
    array = np.atleast_1d(np.asarray(value))
    if array.dtype.kind in "US" and array.ndim == 1:
        return np.array([str(v) for v in array], dtype=h5py.string_dtype())
    if array.dtype.kind not in "iuf" or array.ndim != 1:
        raise TypeError(
            f"expected attribute {key!r} to be a string, a number or a 1-D array of numbers "
            f"or strings (NetCDF), got {value!r}"
        )
    return array
