"""The project's C under the sanitizers: the masters' loop (harness/core/native/stepping.c)
and the FMUs' loader (fmu_src/native/fmu_loader.c).  The CI's sanitizer job, .ci/sanitize:

    python -m pytest -q -p no:xdist -o addopts= tests/native/sanitizer_checks.py

Its name is not a test file's, so `python -m pytest -q` (the README's suite) leaves it out: it
needs valgrind, which .ci/run installs, and the suite does not.  Named on the command line,
pytest collects it.  A missing tool (cc, its sanitizer runtimes, valgrind) fails, never skips.

* stepping_driver.c runs the loop on fake FMI functions under AddressSanitizer and UBSan,
  every buffer at its exact size, and checks its rows, counts, times and failures; and the
  Call it prints is the layout of harness/core/stepping.py's ctypes Call.
* fmi_host.c, a host with no Python in it, runs NWRPlant and T3Controller in the paper's loop
  (and the loader's other paths, see there) twice:
  - with the loader built by loader.py's compile_loader with AddressSanitizer, UBSan and
    LeakSanitizer added (the host too).  PYTHONMALLOC=malloc: Python's objects, the value
    cache's arrays among them, are then malloc's, which ASan guards (a ctypes array of up to
    16 bytes sits inside its object, unguarded).  Leaks of Python are suppressed (lsan.supp:
    Python is never finalised), the loader's are not.  ASan cannot see libpython's own
    (uninstrumented) accesses, so
  - with the loader as shipped, under valgrind, for the ordinary FMUs and for the standalone
    ones (their own libpython): that sees every access, every use of an uninitialised value
    and the process's exit; valgrind.supp names the false reports it leaves out.
* A canary: a heap overflow, a signed overflow and a leak, each must be reported.
"""
import ctypes
import json
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

import build_fmu
from harness.core import stepping

HERE = Path(__file__).resolve().parent
STRICT = ("-O2", "-Wall", "-Wextra", "-Werror")
SANITIZE = ("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer")
STEPS = 400                 # of the paper's loop, h = 1 ms: under valgrind, half as many
# what ASan, LSan and UBSan print when they find something (valgrind: its exit status)
REPORTS = re.compile(r"ERROR: (Address|Leak)Sanitizer|runtime error:")
CANARY = r'''
#include <limits.h>
#include <stdlib.h>
#include <string.h>
int main(int argc, char **argv) {
    (void)argc;
    volatile int big = INT_MAX;
    volatile char *p = malloc(8);
    if (!strcmp(argv[1], "overflow")) p[strlen(argv[1])] = 1;      /* p[8] */
    if (!strcmp(argv[1], "ub")) big += 1;
    if (strcmp(argv[1], "leak")) free((char *)p);
    p = NULL;
    return big == 0;
}
'''


def tool(name):
    path = shutil.which(name)
    assert path, f"{name} is not on PATH: the sanitizer job needs it (.ci/run installs it)"
    return path


def compile_c(out, *args):
    cmd = [tool("cc"), *STRICT, *map(str, args), "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, f"{' '.join(cmd)}:\n{r.stderr}"
    return out


def sanitizer_env(**more):
    return {**os.environ,
            "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:abort_on_error=0:exitcode=86",
            "LSAN_OPTIONS": f"suppressions={HERE / 'lsan.supp'}:print_suppressions=0",
            "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", **more}


def run(cmd, env, timeout=300):
    """(the process, its stderr without the lines that quote fmi_host's overlong URI)."""
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env,
                       timeout=timeout)
    return r, "\n".join(line for line in r.stderr.splitlines() if len(line) < 2000)


def assert_clean(r, stderr):
    report = REPORTS.search(stderr)
    assert r.returncode == 0 and not report, (
        f"exit status {r.returncode}; {'a report' if report else 'no report'}:\n{stderr[-8000:]}")


def test_the_sanitizers_report_what_they_should(tmp_path):
    """The job's tools and options, on errors made on purpose: each is reported, with a
    non-zero exit status."""
    (tmp_path / "canary.c").write_text(CANARY)
    sanitized = compile_c(tmp_path / "canary", *SANITIZE, tmp_path / "canary.c")
    plain = compile_c(tmp_path / "canary-plain", "-g", tmp_path / "canary.c")
    for case, report in (("overflow", "heap-buffer-overflow|insufficient space"),
                         ("ub", "signed integer overflow"), ("leak", "detected memory leaks")):
        r, stderr = run([sanitized, case], sanitizer_env())       # (UBSan sees p[8] first)
        assert r.returncode != 0 and REPORTS.search(stderr) and re.search(report, stderr), (
            case, r.returncode, stderr)
    r, stderr = run([sanitized, "none"], sanitizer_env())
    assert_clean(r, stderr)
    r, stderr = run([tool("valgrind"), "-q", "--error-exitcode=99", plain, "overflow"], os.environ)
    assert r.returncode == 99 and "Invalid write of size 1" in stderr, stderr


def test_the_stepping_loop_under_asan_and_ubsan(tmp_path):
    driver = compile_c(tmp_path / "stepping_driver", *SANITIZE, "-I", stepping.SOURCE.parent,
                       HERE / "stepping_driver.c")
    r, stderr = run([driver], sanitizer_env())
    assert_clean(r, stderr)
    assert r.stdout.splitlines()[-1] == "stepping_driver: all checks passed", r.stdout
    words = r.stdout.split()
    layout = dict(zip(words[0:16:2], map(int, words[1:16:2])))
    assert layout == {"sizeof": ctypes.sizeof(stepping.Call),
                      **{name: getattr(stepping.Call, name).offset
                         for name, _ in stepping.Call._fields_}}


def variables(folder):
    """(guid, {causality: [(name, value reference)] in the model description's order})."""
    root = ET.parse(folder / "modelDescription.xml").getroot()
    found = {}
    for v in root.iter("ScalarVariable"):
        found.setdefault(v.get("causality"), []).append((v.get("name"), v.get("valueReference")))
    return root.get("guid"), found


def host_arguments(folders):
    """fmi_host's arguments for the paper's loop: x from the plant to the controller, u back."""
    plant, controller = folders["NWRPlant"], folders["T3Controller"]
    (plant_guid, p), (controller_guid, c) = variables(plant), variables(controller)
    names = lambda pairs: [name for name, _ in pairs]
    vrs = lambda pairs: ",".join(vr for _, vr in pairs)
    assert names(p["input"]) == ["u1", "u2"] and names(p["output"]) == ["x1", "x2", "x3"]
    assert names(c["input"]) == ["x1", "x2", "x3"] and names(c["output"])[:2] == ["u1", "u2"]
    return [plant, "NWRPlant", plant_guid, vrs(p["input"]), vrs(p["output"]),
            controller, "T3Controller", controller_guid, vrs(c["input"]), vrs(c["output"])]


def extract(dist, folder):
    """The two FMUs unzipped under folder (a name with a space: the resource URIs hold %20)."""
    folders = {}
    for model in ("NWRPlant", "T3Controller"):
        folders[model] = folder / model
        with zipfile.ZipFile(dist / f"{model}.fmu") as fmu:
            fmu.extractall(folders[model])
    return folders


def assert_host_ran(r, steps):
    lines = r.stdout.splitlines()
    assert lines[-2:-1] == ["fmi_host: ok"], r.stdout
    summary = json.loads(lines[-1])
    assert summary["steps"] == steps and len(summary["x"]) == 3, summary
    return summary


def test_the_loader_under_asan_ubsan_and_lsan(dist, tmp_path):
    folders = extract(dist, tmp_path / "fmus with space")
    for model, folder in folders.items():
        binary = folder / "binaries" / "linux64"
        (binary / f"{model}.so").write_bytes(
            build_fmu.native_loader.compile_loader(model, extra_flags=SANITIZE))
    host = compile_c(tmp_path / "fmi_host", *SANITIZE, HERE / "fmi_host.c", "-ldl", "-lpthread",
                     "-lm")
    for log in ("0", "1"):      # T3NWR_FMU_LOG=1: the loader's own logger and stderr echo too
        r, stderr = run([host, STEPS, *host_arguments(folders)],
                        sanitizer_env(PYTHONMALLOC="malloc", T3NWR_FMU_LOG=log))
        assert_clean(r, stderr)
        assert_host_ran(r, STEPS)
        if log == "1":
            assert "t3nwr-fmu plant-nan" in stderr, stderr[-3000:]


@pytest.mark.parametrize("kind", ["ordinary", "standalone"])
def test_the_loader_as_shipped_under_valgrind(kind, request, tmp_path):
    """The host has no Python: the ordinary FMUs load the build's libpython, the standalone
    ones their own."""
    fmus = request.getfixturevalue("dist" if kind == "ordinary" else "standalone")
    folders = extract(fmus, tmp_path / "fmus with space")
    host = compile_c(tmp_path / "fmi_host", "-g", HERE / "fmi_host.c", "-ldl", "-lpthread", "-lm")
    r, stderr = run([tool("valgrind"), "-q", "--error-exitcode=99",
                     f"--suppressions={HERE / 'valgrind.supp'}", host, STEPS // 2,
                     *host_arguments(folders)], {**os.environ, "PYTHONMALLOC": "malloc"})
    assert_clean(r, stderr)
    assert_host_ran(r, STEPS // 2)
    assert "not found" not in stderr        # the standalone runtime needs no interpreter
