"""A case function for tests/studies/test_cluster.py that the workers import (the test puts
this folder on their PYTHONPATH): it kills its worker process with a segmentation fault when
its parameters say so, as a broken FMU would, after noting the attempt in a file."""
import ctypes


def run(params):
    if params.get("crash"):
        with open(params["attempts"], "a") as f:
            f.write("attempt\n")
        ctypes.string_at(0)             # SIGSEGV in the worker process
    return {"twice": 2 * params["x"]}
