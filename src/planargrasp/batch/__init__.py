"""Whole datasets on Dask: a resumable batch runner writing one labelled store.

`planargrasp.batch.tasks` lists the work (one task per class and piece: maps per gripper, the
planner's plans) and holds the functions the workers run; `planargrasp.batch.store` is the
store (a folder of NetCDF pieces with a settings file, a manifest and a log);
`planargrasp.batch.settings` holds the settings of a run; `planargrasp.batch.engine` runs the
missing tasks on a Dask cluster (`run_batch`).
"""

__all__: list[str] = []
