"""NetCDF-4 maps written with h5netcdf alone: the file `xarray.Dataset.to_netcdf` writes, no xarray.

Importing xarray for one write costs about 1 s at start-up (pandas, and dask with distributed,
which ``to_netcdf`` imports for its locks). A map dataset is plain: float64 variables over
named dimensions, a dimension coordinate per dimension, two auxiliary coordinates
(``center_x``, ``center_y``) and attributes that are already NetCDF-safe
(`planargrasp.planning.dataset`). For it this module writes what xarray's h5netcdf backend
writes, step for step: the global attributes, the dimensions, then each variable (data
variables first, then coordinates, in their order) created with ``_FillValue`` NaN, gzip at
the given level for the data variables, the variable's attributes and a ``coordinates``
attribute naming the auxiliary coordinates whose dimensions it spans (sorted, as xarray's CF
encoder does). `xarray.open_dataset` reads the result back identical to the dataset
(``tests/test_maps.py::test_netcdf_writer_matches_xarray``).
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
    complevel: int = 4,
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
        Gzip level of the data variables; 0 writes them uncompressed.

    Returns
    -------
    bytes
        The file.
    """
    import h5netcdf

    sizes: dict[str, int] = {}
    for dims, array, _ in (*data.values(), *coords.values()):
        sizes.update(zip(dims, np.shape(array), strict=True))
    auxiliary = {name: part[0] for name, part in coords.items() if part[0] != (name,)}
    buffer = io.BytesIO()
    with h5netcdf.File(buffer, "w", invalid_netcdf=None, decode_vlen_strings=False) as f:
        for key, value in attrs.items():
            f.attrs[key] = value
        for name, size in sizes.items():  # in order of first use, as xarray
            f.dimensions[name] = size
        for name, (dims, array, var_attrs) in {**data, **coords}.items():
            kwargs: dict[str, Any] = {}
            if name in data and complevel and np.ndim(array):
                kwargs = {"compression": "gzip", "compression_opts": complevel}
            var = f.create_variable(  # the data at creation: one write, no per-write lookups
                name,
                dimensions=dims,
                dtype=np.float64,
                data=np.asarray(array, dtype=np.float64),
                fillvalue=np.nan,
                **kwargs,
            )
            for key, value in var_attrs.items():
                var.attrs[key] = value
            spanned = sorted(
                aux
                for aux, aux_dims in auxiliary.items()
                if name not in auxiliary and name not in dims and set(aux_dims) <= set(dims)
            )
            if spanned:
                var.attrs["coordinates"] = " ".join(spanned)
    return buffer.getvalue()
