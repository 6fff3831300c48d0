"""Whole datasets on Dask: a resumable batch runner writing one labelled store.

Modules: ``settings`` (the settings of a run), ``tasks`` (the task list, one task per class and
piece, and the functions the workers run: a class's fit, a piece), ``store`` (`BatchStore`: a
folder of checksummed NetCDF pieces with a settings file, a manifest and a log), ``lock`` (the
store's lock: pid, start time, host), ``engine`` (`run_batch`: the missing tasks on a Dask
cluster).

Dask is the "batch" extra (``pip install 'planargrasp[batch]'``): none of these modules
imports it, only `run_batch` needs it (and says so, `planargrasp.batch.engine.require_dask`).
"""

import lazy_loader as _lazy

# The public names are those of __init__.pyi, each imported from its module on first use.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
