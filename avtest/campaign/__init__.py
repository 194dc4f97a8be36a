"""Campaign files, the runner, executors (local processes, Dask) and reports."""
