/* Find, or load and start, the Python runtime that runs our FMUs' code; look up the C API the
 * loader (fmu_loader.c) calls.  On the first call of python_runtime_ready() it
 *
 *   1. uses the Python that is already in the process (found by dlsym(RTLD_DEFAULT)), or else
 *      dlopens a libpython with RTLD_GLOBAL: $T3NWR_LIBPYTHON, a standalone FMU's own runtime
 *      (BUNDLED_RUNTIME), or the build's;
 *   2. if nobody has initialised that Python yet, initialises it: a standalone runtime with its
 *      home in the FMU, isolated from the host's environment; otherwise as the build-time
 *      interpreter (or $T3NWR_PYTHON), whose program name makes Python find its pyvenv.cfg, so
 *      that a venv's site-packages (numpy, scipy, osqp) are on sys.path.  Without signal
 *      handlers (the host keeps its own) and with unbuffered stdio (we never finalise, so
 *      nothing may stay buffered).  Then it releases the GIL; each call takes it, from
 *      whichever thread calls;
 *   3. looks up the C API functions the loader uses (PYTHON_API, all in the stable ABI), so
 *      that one binary serves every Python from 3.10 on.
 *
 * Python is never finalised here: numpy cannot be re-initialised in one process, and a host may
 * unload and reload the FMU.
 *
 * Build facts come from loader.py as macros: LIBPYTHON, LIBPYTHON_SONAME, PYTHON_EXECUTABLE,
 * PYTHON_VERSION, PYTHON_STDLIB, BUNDLED_RUNTIME.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#include "python_runtime.h"

#ifndef BUNDLED_RUNTIME
#define BUNDLED_RUNTIME ""      /* an ordinary build: no runtime of its own */
#endif

struct PythonApi py;

/* ---- loading ---- */
static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static int python_ready;            /* 1 once Python runs and py is filled */
static char load_error[2048];       /* why loading failed, for the host's log and stderr */

static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(load_error, sizeof load_error, format, args);
    va_end(args);
}

/* The folder this loader was loaded from, with a trailing '/'. */
static int own_folder(char *out, size_t size)
{
    Dl_info info;
    if (!dladdr((void *)&own_folder, &info) || !info.dli_fname) return 0;
    const char *slash = strrchr(info.dli_fname, '/');
    size_t length = slash ? (size_t)(slash - info.dli_fname + 1) : 0;
    if (length + 1 > size) return 0;
    memcpy(out, info.dli_fname, length);
    out[length] = '\0';
    return 1;
}

static char bundled_home[4096];     /* the standalone runtime's folder, once it is loaded */

/* A standalone FMU's own runtime: dlopen its libpython, remember its home; 0 if it has none
 * or it does not load (the reason is in load_error). */
static int load_bundled_python(void)
{
    char home[4096], library[4096 + 64 + sizeof LIBPYTHON_SONAME];
    if (!*BUNDLED_RUNTIME || !own_folder(home, sizeof home - sizeof BUNDLED_RUNTIME)) return 0;
    strcat(home, BUNDLED_RUNTIME);
    if (!realpath(home, bundled_home)) {
        fail("this standalone FMU's Python runtime %s is missing", home);
        return 0;
    }
    snprintf(library, sizeof library, "%s/lib/%s", bundled_home, LIBPYTHON_SONAME);
    if (dlopen(library, RTLD_NOW | RTLD_GLOBAL)) return 1;
    fail("cannot load this standalone FMU's Python runtime %s: %s", library, dlerror());
    bundled_home[0] = '\0';
    return 0;
}

/* Make libpython's symbols global: the process's own if it has them, else a dlopened one. */
static int find_python(void)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) return 1;     /* a Python host, or done before */
    const char *override = getenv("T3NWR_LIBPYTHON");
    if (override && *override) {
        if (dlopen(override, RTLD_NOW | RTLD_GLOBAL)) return 1;
        fail("cannot load the Python runtime named by T3NWR_LIBPYTHON (%s): %s", override, dlerror());
        return 0;
    }
    if (*BUNDLED_RUNTIME) return load_bundled_python();
    if (!*LIBPYTHON) {
        fail("this FMU was built by a Python %s without a shared libpython (static build, "
             "Py_ENABLE_SHARED=0), and the host process has no Python: set T3NWR_LIBPYTHON to "
             "the path of a libpython%s shared library", PYTHON_VERSION, PYTHON_VERSION);
        return 0;
    }
    if (dlopen(LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) return 1;
    char first[512];
    snprintf(first, sizeof first, "%s", dlerror());
    if (dlopen(LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL)) return 1;     /* the system's search path */
    fail("cannot load the Python %s runtime: %s; nor %s from the library search path: %s. "
         "Install Python %s with its shared library, or take the standalone FMU "
         "(build_fmu.py --standalone), or set T3NWR_LIBPYTHON to its path",
         PYTHON_VERSION, first, LIBPYTHON_SONAME, dlerror(), PYTHON_VERSION);
    return 0;
}

/* Py_InitializeEx ends the process (Py_FatalError) when it finds no standard library: look
 * for it first where it is known to be; 0 with why if it is not there. */
static int stdlib_found(const char *folder)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/encodings/__init__.py", folder);
    if (access(path, R_OK) == 0) return 1;
    fail("Python's standard library is not at %s (no encodings package), so Python cannot "
         "start: reinstall the Python that built this FMU, set T3NWR_PYTHON to a Python %s, "
         "or take the standalone FMU (build_fmu.py --standalone)", folder, PYTHON_VERSION);
    return 0;
}

/* Initialise the Python now in the process if nobody has (see the top). */
static int start_python(void)
{
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!is_initialized) { fail("the Python runtime has no Py_IsInitialized"); return 0; }
    if (is_initialized()) return 1;     /* the host's interpreter (or another FMU's): use it */

    void (*initialize)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    wchar_t *(*decode)(const char *, size_t *) =
        (wchar_t *(*)(const char *, size_t *))dlsym(RTLD_DEFAULT, "Py_DecodeLocale");
    void (*set_program_name)(const wchar_t *) =
        (void (*)(const wchar_t *))dlsym(RTLD_DEFAULT, "Py_SetProgramName");
    int *unbuffered = (int *)dlsym(RTLD_DEFAULT, "Py_UnbufferedStdioFlag");
    if (!initialize || !save_thread || !decode) {
        fail("the Python runtime lacks Py_InitializeEx, PyEval_SaveThread or Py_DecodeLocale");
        return 0;
    }
    const char *executable = getenv("T3NWR_PYTHON");
    const char *chosen_library = getenv("T3NWR_LIBPYTHON");
    /* a Python the user chose: its standard library is where it is, not where we know */
    int overridden = (executable && *executable) || (chosen_library && *chosen_library);
    if (!executable || !*executable) executable = PYTHON_EXECUTABLE;
    void (*set_home)(const wchar_t *) =
        (void (*)(const wchar_t *))dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    int *ignore_environment = (int *)dlsym(RTLD_DEFAULT, "Py_IgnoreEnvironmentFlag");
    int *no_user_site = (int *)dlsym(RTLD_DEFAULT, "Py_NoUserSiteDirectory");
    if (*bundled_home) {
        /* the standalone runtime: its home is its prefix, and nothing of the host's
         * environment reaches it.  Kept for the life of the process. */
        char stdlib[4200];
        snprintf(stdlib, sizeof stdlib, "%s/lib/python%s", bundled_home, PYTHON_VERSION);
        if (!stdlib_found(stdlib)) return 0;
        wchar_t *home = decode(bundled_home, NULL);
        if (!set_home || !home) { fail("cannot set the standalone runtime's home"); return 0; }
        set_home(home);
        if (ignore_environment) *ignore_environment = 1;
        if (no_user_site) *no_user_site = 1;
    } else if (!overridden && *PYTHON_STDLIB && !stdlib_found(PYTHON_STDLIB)) {
        return 0;
    } else if (set_program_name && access(executable, X_OK) == 0) {
        /* The program name decides sys.executable, sys.prefix and so site-packages: the
         * interpreter's pyvenv.cfg is found beside it.  Kept for the life of the process. */
        wchar_t *name = decode(executable, NULL);
        if (name) set_program_name(name);
    } else {
        fprintf(stderr, "t3nwr FMU loader warning: Python interpreter %s not found; the embedded Python "
                "uses its default paths (set T3NWR_PYTHON)\n", executable);
    }
    if (unbuffered) *unbuffered = 1;
    initialize(0);          /* 0: no signal handlers, the host keeps its own */
    save_thread();          /* release the GIL: each call takes it, from any thread */
    return 1;
}

static int find_python_api(void)
{
#define LOOK_UP(type, name, params)                                                      \
    if (!(py.name = (type (*) params)dlsym(RTLD_DEFAULT, #name))) {                     \
        fail("the Python runtime in this process lacks %s (this FMU needs Python 3.10 or "  \
             "newer)", #name);                                                          \
        return 0;                                                                       \
    }
    PYTHON_API(LOOK_UP)
#undef LOOK_UP
    return 1;
}

/* The Python in the process is 3.10 or newer (the stable ABI functions the loader calls, and
 * pythonfmu's Python code, need it): 0 with why if not. */
static int version_supported(void)
{
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    int major = 0, minor = 0;
    if (get_version && sscanf(get_version(), "%d.%d", &major, &minor) == 2
        && (major > 3 || (major == 3 && minor >= 10)))
        return 1;
    fail("the Python in this process is %d.%d; this FMU needs Python 3.10 or newer",
         major, minor);
    return 0;
}

static void load(void)
{
    python_ready = find_python() && version_supported() && start_python() && find_python_api();
}

int python_runtime_ready(void)
{
    pthread_once(&load_once, load);
    return python_ready;
}

const char *python_runtime_error(void) { return load_error; }
