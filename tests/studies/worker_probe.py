"""What tests/studies/test_cluster.py asks a worker about (the workers import this folder's
modules, not the test module)."""
from harness.core import fmu


def extracted_fmus(dask_worker):
    """The FMU files this process has extracted, and the worker's local directory (Dask's
    Client.run passes the worker as `dask_worker`)."""
    return [str(path) for path in fmu._EXTRACTED], dask_worker.local_directory
