"""Whole datasets on Dask: a resumable batch runner writing one labelled store.

`planargrasp.batch.tasks` lists the work (one task per class and piece: maps per gripper, the
planner's plans) and holds the functions the workers run (a class's fit, a piece);
`planargrasp.batch.store` is the store (a folder of NetCDF pieces with a settings file, a
manifest and a log); `planargrasp.batch.settings` holds the settings of a run;
`planargrasp.batch.engine` runs the missing tasks on a Dask cluster (`run_batch`).

Dask is the ``batch`` extra (``pip install 'planargrasp[batch]'``): none of these modules
imports it, only `run_batch` needs it (and says so, `planargrasp.batch.engine.require_dask`).
"""

__all__: list[str] = []
