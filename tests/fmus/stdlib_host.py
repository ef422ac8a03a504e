"""A Python host with the standard library only (ctypes): a Python tool that is not fmpy, or a
Python without numpy.  Run by tests/fmus/test_python_hosts.py, often as ``python -S`` (no
site-packages at all).

    python stdlib_host.py FMU_FOLDER MODEL STEPS

FMU_FOLDER is the unzipped FMU.  The host instantiates the model (a controller: inputs x1..x3
held at fixed values), steps it STEPS times at 1 ms and prints one JSON object: whether the
instance was made, and the outputs after each step.  The loader's message for a refused
instance is on stderr.
"""
import ctypes
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def main(folder, model, steps):
    folder = Path(folder).resolve()
    root = ET.parse(folder / "modelDescription.xml").getroot()
    refs = {v.get("name"): int(v.get("valueReference")) for v in root.iter("ScalarVariable")}
    fmu = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{model}.so"))
    fmu.fmi2Instantiate.restype = ctypes.c_void_p
    fmu.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    callbacks = (ctypes.c_void_p * 5)()         # no logger: the message goes to stderr
    instance = fmu.fmi2Instantiate(b"host", 1, root.get("guid").encode(),
                                   (folder / "resources").as_uri().encode(), callbacks, 0, 0)
    if not instance:
        return {"instantiated": False, "outputs": []}
    c = ctypes.c_void_p(instance)
    fmu.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                        ctypes.c_double, ctypes.c_int, ctypes.c_double]
    fmu.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert fmu.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0
    assert fmu.fmi2EnterInitializationMode(c) == 0
    assert fmu.fmi2ExitInitializationMode(c) == 0
    inputs = [refs[n] for n in ("x1", "x2", "x3")]
    outputs = [refs[n] for n in ("u1", "u2", "x1d", "x2d", "x3d")]
    in_refs, out_refs = (ctypes.c_uint * 3)(*inputs), (ctypes.c_uint * 5)(*outputs)
    x, values, rows = (ctypes.c_double * 3)(2.5, 0.5, 0.5), (ctypes.c_double * 5)(), []
    for k in range(steps):
        assert fmu.fmi2SetReal(c, in_refs, ctypes.c_size_t(3), x) == 0
        assert fmu.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == 0
        assert fmu.fmi2GetReal(c, out_refs, ctypes.c_size_t(5), values) == 0
        rows.append(list(values))
    fmu.fmi2Terminate(c)
    fmu.fmi2FreeInstance(c)
    return {"instantiated": True, "outputs": rows}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], sys.argv[2], int(sys.argv[3]))), flush=True)
