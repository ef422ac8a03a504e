/* The Linux binary of our FMUs: a small loader in front of pythonfmu's library.
 *
 * pythonfmu 0.7's export library leaves every libpython symbol undefined, so a host that is not
 * itself a Python program cannot load it (dlopen: "undefined symbol: _Py_NoneStruct").  This
 * loader becomes binaries/linux64/<modelIdentifier>.so; pythonfmu's library sits beside it as
 * <modelIdentifier>_pythonfmu.so (REAL_LIBRARY).  On the first FMI call it
 *
 *   1. uses the Python that is already in the process (found by dlsym(RTLD_DEFAULT)), or else
 *      dlopens the libpython recorded at build time (or $T3NWR_LIBPYTHON) with RTLD_GLOBAL, so
 *      that pythonfmu's undefined symbols resolve against it;
 *   2. if nobody has initialised that Python yet, initialises it as the build-time interpreter
 *      (or $T3NWR_PYTHON): its program name makes Python find that interpreter's pyvenv.cfg, so
 *      a venv's site-packages (numpy, scipy, osqp) are on sys.path; without signal handlers (the
 *      host keeps its own), unbuffered stdio (we never finalise, so nothing may stay buffered);
 *      then it releases the GIL, so that pythonfmu can take it from whichever thread calls;
 *   3. dlopens pythonfmu's library and forwards every fmi2 function to it.
 *
 * Python is never finalised here: numpy cannot be re-initialised in one process, and a host may
 * unload and reload the FMU.  pythonfmu sees an initialised interpreter and leaves it alone.
 *
 * One containment of a pythonfmu 0.7 bug (docs/fmi-notes.md): at exit its library releases its
 * shared interpreter state twice (the static destructor of a global std::shared_ptr, then its
 * finaliser), writing into freed heap memory.  After the first instantiation the loader adds one
 * reference to that shared_ptr's control block (its address comes from the library's symbol table,
 * read at build time by loader.py: PYSTATE_OFFSET), so the two releases together drop exactly the
 * one reference the global holds.
 *
 * Diagnostics for hosts that ignore statuses or drop log messages (ecos does both): with
 * T3NWR_FMU_LOG=1 in the environment the loader also writes to stderr every message the FMU logs
 * and the first non-OK statuses of fmi2DoStep, each with the instance name.  To do that it
 * instantiates pythonfmu's FMU with logging on and hands it its own logger, which formats each
 * message and passes it on to the host's logger when the host asked for logging.
 *
 * The value cache: fmi2SetReal of inputs and fmi2GetReal of current outputs without Python.
 * pythonfmu enters Python for every call (a GIL round trip, lists built, a method looked up by
 * name, its log queue read), 1.5 to 2.5 us each, where a master makes 7 calls per step.  Our
 * FMUs' Python class (fmu_src/nwr_fmu_base.py) gives the loader, after initialisation, arrays
 * it owns: a slot per Real input and per Real output that depends on no input, the slots'
 * values, and whether each output's value is current.  The loader then stores a set of inputs
 * in their slots (marking the inputs as set, which the class reads on its next call) and
 * answers a get of outputs that all have current slots from them.  Any other call, or a get
 * of an output without a current slot, goes to pythonfmu as before; after each step the class
 * writes the outputs' slots.
 * Python finds this loader's instance through t3nwr_instance_being_made() while its constructor
 * runs, inside fmi2Instantiate or fmi2Reset.
 *
 * A standalone FMU (build_fmu.py --standalone) carries a Python runtime of its own in
 * resources/python/ (BUNDLED_RUNTIME, relative to this loader's folder): its libpython, the
 * standard library and the packages the FMU's code imports.  In a host with no Python the
 * loader takes that runtime instead of the build machine's (step 1), and starts it with its
 * home there, isolated from the host's environment (PYTHONPATH, PYTHONHOME, the user's site).
 *
 * Build facts come from loader.py (called by build_fmu.py) as macros: REAL_LIBRARY, LIBPYTHON, LIBPYTHON_SONAME,
 * PYTHON_EXECUTABLE, PYTHON_VERSION, PYSTATE_OFFSET, BUNDLED_RUNTIME.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <link.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#ifndef PYSTATE_OFFSET
#define PYSTATE_OFFSET 0
#endif
#ifndef BUNDLED_RUNTIME
#define BUNDLED_RUNTIME ""      /* an ordinary build: no runtime of its own */
#endif

#define EXPORT __attribute__((visibility("default")))

/* ---- the FMI 2.0 types this file needs (as the standard defines them) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- loading ---- */
static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static void *real_library;          /* pythonfmu's library, NULL until loaded */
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
         "Install Python %s with its shared library, or set T3NWR_LIBPYTHON to its path",
         PYTHON_VERSION, first, LIBPYTHON_SONAME, dlerror(), PYTHON_VERSION);
    return 0;
}

/* Initialise the Python now in the process if nobody has, as the build-time interpreter. */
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
    if (!executable || !*executable) executable = PYTHON_EXECUTABLE;
    void (*set_home)(const wchar_t *) =
        (void (*)(const wchar_t *))dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    int *ignore_environment = (int *)dlsym(RTLD_DEFAULT, "Py_IgnoreEnvironmentFlag");
    int *no_user_site = (int *)dlsym(RTLD_DEFAULT, "Py_NoUserSiteDirectory");
    if (*bundled_home) {
        /* the standalone runtime: its home is its prefix, and nothing of the host's
         * environment reaches it.  Kept for the life of the process. */
        wchar_t *home = decode(bundled_home, NULL);
        if (!set_home || !home) { fail("cannot set the standalone runtime's home"); return 0; }
        set_home(home);
        if (ignore_environment) *ignore_environment = 1;
        if (no_user_site) *no_user_site = 1;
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
    save_thread();          /* release the GIL: pythonfmu takes it per call, from any thread */
    return 1;
}

static void load(void)
{
    char path[4096];
    if (!find_python() || !start_python()) return;
    if (!own_folder(path, sizeof path - sizeof REAL_LIBRARY)) {
        fail("cannot tell the folder of the FMU's binary");
        return;
    }
    strcat(path, REAL_LIBRARY);
    /* RTLD_NODELETE: pythonfmu's library is never unloaded (its unload path has the bug above) */
    real_library = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!real_library) fail("cannot load pythonfmu's library %s: %s", path, dlerror());
}

static int loaded(void)
{
    pthread_once(&load_once, load);
    return real_library != NULL;
}

static void *real_function(const char *name)
{
    return loaded() ? dlsym(real_library, name) : NULL;
}

/* See the header comment: one extra reference on pythonfmu's global interpreter state, once. */
static void hold_interpreter_state(void)
{
    static int done;
    struct link_map *map;
    if (done || PYSTATE_OFFSET == 0 || dlinfo(real_library, RTLD_DI_LINKMAP, &map) != 0) return;
    void **shared_ptr = (void **)(map->l_addr + PYSTATE_OFFSET);     /* {object, control block} */
    char *control_block = shared_ptr[1];
    if (!shared_ptr[0] || !control_block) return;
    int *use_count = (int *)(control_block + sizeof(void *));       /* after the vtable pointer */
    if (*use_count < 1 || *use_count > 1000000) return;             /* not what we expect: leave */
    __atomic_add_fetch(use_count, 1, __ATOMIC_ACQ_REL);
    done = 1;
}

/* ---- instances: pythonfmu's, with the host's callbacks and a name for diagnostics ---- */
enum { CACHED_INPUT = 1, CACHED_OUTPUT = 2 };   /* a slot's kind */

typedef struct {              /* the value cache (see the top); the arrays are the class's */
    unsigned n_refs;          /* the value references 0 .. n_refs - 1 have a slot entry; 0: off */
    const int *slot;          /* value reference -> slot, -1: none */
    const unsigned char *kind;          /* per slot: CACHED_* */
    double *value;                      /* per slot */
    unsigned char *current;             /* per output slot: value is the output now */
    int *inputs_set;                    /* 1: an input was stored here since the class read them */
} ValueCache;

typedef struct {
    fmi2Component real;                 /* pythonfmu's instance */
    ValueCache cache;
    fmi2CallbackFunctions host;         /* what the host gave */
    fmi2CallbackFunctions ours;         /* what pythonfmu gets: our logger, the host's memory */
    int host_logging;                   /* the host's loggingOn, or its last fmi2SetDebugLogging */
    int statuses_shown;
    char name[200];
} Instance;

#define STATUSES_SHOWN 5

static int echo_to_stderr(void)
{
    const char *flag = getenv("T3NWR_FMU_LOG");
    return flag && *flag && strcmp(flag, "0") != 0;
}

static const char *status_name(fmi2Status status)
{
    static const char *names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal",
                                  "fmi2Pending"};
    return (unsigned)status < 6 ? names[status] : "unknown status";
}

static void logger(fmi2ComponentEnvironment environment, fmi2String instanceName, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    Instance *instance = environment;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    if (echo_to_stderr())
        fprintf(stderr, "t3nwr-fmu %s [%s] %s\n", instanceName ? instanceName : "?",
                status_name(status), text);
    if (instance->host.logger && instance->host_logging)
        instance->host.logger(instance->host.componentEnvironment, instanceName, status, category,
                              "%s", text);
}

static void step_finished(fmi2ComponentEnvironment environment, fmi2Status status)
{
    Instance *instance = environment;
    if (instance->host.stepFinished)
        instance->host.stepFinished(instance->host.componentEnvironment, status);
}

/* ---- the value cache ---- */
static __thread void *being_made;      /* the Instance whose Python class is being constructed */

EXPORT void *t3nwr_instance_being_made(void) { return being_made; }

/* Called by the class (ctypes) with its arrays, or with n_refs 0 to switch the cache off. */
EXPORT void t3nwr_attach_value_cache(void *handle, unsigned n_refs,
                                     const int *slot, const unsigned char *kind, double *value,
                                     unsigned char *current, int *inputs_set)
{
    Instance *instance = handle;
    ValueCache cache = {n_refs, slot, kind, value, current, inputs_set};
    if (!slot || !kind || !value || !current || !inputs_set) cache.n_refs = 0;
    instance->cache = cache;
}

/* The slot of vr if it has one of kind, else -1. */
static int slot_of(const ValueCache *cache, fmi2ValueReference vr, int kind)
{
    if (vr >= cache->n_refs) return -1;
    int s = cache->slot[vr];
    return (s >= 0 && cache->kind[s] == kind) ? s : -1;
}

/* Store the inputs if every vr is a cached input; 1 if done. */
static int cached_set(ValueCache *cache, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    if (!cache->n_refs) return 0;
    for (size_t i = 0; i < n; i++)
        if (slot_of(cache, vr[i], CACHED_INPUT) < 0) return 0;
    for (size_t i = 0; i < n; i++) cache->value[cache->slot[vr[i]]] = v[i];
    *cache->inputs_set = 1;
    return 1;
}

/* Read the outputs if every vr is a current cached output; 1 if done. */
static int cached_get(const ValueCache *cache, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    if (!cache->n_refs) return 0;
    for (size_t i = 0; i < n; i++) {
        int s = slot_of(cache, vr[i], CACHED_OUTPUT);
        if (s < 0 || !cache->current[s]) return 0;
    }
    for (size_t i = 0; i < n; i++) v[i] = cache->value[cache->slot[vr[i]]];
    return 1;
}

/* Whether the resource location holds the FMU's slavemodule.txt, read the way pythonfmu reads it
 * (each "%20" a space, the first "file://" dropped): without it pythonfmu's instantiation
 * crashes the host (a segmentation fault, pythonfmu 0.7).  If not, why says so. */
static int resources_found(fmi2String location, char *why, size_t size)
{
    char path[4096];
    size_t n = 0;
    const char *from = location ? location : "";
    const char *scheme = strstr(from, "file://");
    for (const char *c = from; *c && n + 1 < sizeof path; c++) {
        if (c == scheme) { c += 6; continue; }
        if (c[0] == '%' && c[1] == '2' && c[2] == '0') { path[n++] = ' '; c += 2; continue; }
        path[n++] = *c;
    }
    path[n] = '\0';
    if (n + sizeof "/slavemodule.txt" <= sizeof path) {
        strcat(path, "/slavemodule.txt");
        if (access(path, R_OK) == 0) return 1;
    }
    snprintf(why, size, "resource location '%s' is not this FMU's resources folder (no readable "
             "%s): pass the URI of the unzipped FMU's resources folder", from, path);
    return 0;
}

/* ---- the FMI functions ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    typedef fmi2Component (*instantiate_fn)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                            const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    instantiate_fn real = (instantiate_fn)real_function("fmi2Instantiate");
    if (!real && !*load_error) fail("pythonfmu's library has no fmi2Instantiate");
    char why[5000];
    snprintf(why, sizeof why, "%s", load_error);
    if (!real || !resources_found(resourceLocation, why, sizeof why)) {
        fprintf(stderr, "t3nwr FMU loader: %s: %s\n", instanceName ? instanceName : "?", why);
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s", why);
        return NULL;
    }
    Instance *instance = calloc(1, sizeof *instance);
    if (!instance) return NULL;
    if (functions) instance->host = *functions;
    instance->ours = instance->host;
    instance->ours.logger = logger;
    instance->ours.stepFinished = step_finished;
    instance->ours.componentEnvironment = instance;
    snprintf(instance->name, sizeof instance->name, "%s", instanceName ? instanceName : "");
    instance->host_logging = loggingOn;
    being_made = instance;
    instance->real = real(instanceName, fmuType, guid, resourceLocation, &instance->ours, visible,
                          loggingOn || echo_to_stderr());
    being_made = NULL;
    if (!instance->real) {
        free(instance);
        return NULL;
    }
    hold_interpreter_state();
    return instance;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    void (*real)(fmi2Component) = (void (*)(fmi2Component))real_function("fmi2FreeInstance");
    if (!c) return;
    if (real) real(((Instance *)c)->real);
    free(c);
}

/* fmi2DoStep, with the first non-OK statuses told on stderr when asked (see the top) */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    static fmi2Status (*real)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    if (!real) real = (fmi2Status (*)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean))
                          real_function("fmi2DoStep");
    if (!c || !real) return fmi2Error;
    Instance *instance = c;
    fmi2Status status = real(instance->real, currentCommunicationPoint, communicationStepSize,
                             noSetFMUStatePriorToCurrentPoint);
    if (status != fmi2OK && echo_to_stderr() && instance->statuses_shown < STATUSES_SHOWN) {
        instance->statuses_shown++;
        fprintf(stderr, "t3nwr-fmu %s fmi2DoStep(t = %.17g, h = %.17g) returned %s%s\n",
                instance->name, currentCommunicationPoint, communicationStepSize,
                status_name(status),
                instance->statuses_shown == STATUSES_SHOWN ? " (further statuses not shown)" : "");
    }
    return status;
}

/* Every other function takes the instance first and returns a status: forward it. */
#define FORWARD_AS(scope, name, real_name, params, args)                       \
    scope fmi2Status name params                                              \
    {                                                                         \
        static fmi2Status (*real) params;                                     \
        if (!real) real = (fmi2Status (*) params)real_function(#real_name);   \
        if (!c || !real) return fmi2Error;                                    \
        c = ((Instance *)c)->real;                                            \
        return real args;                                                     \
    }
#define FORWARD(name, params, args) FORWARD_AS(EXPORT, name, name, params, args)

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String categories[])
{
    static fmi2Status (*real)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    if (!real) real = (fmi2Status (*)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]))
                          real_function("fmi2SetDebugLogging");
    if (!c || !real) return fmi2Error;
    Instance *instance = c;
    instance->host_logging = on;
    return real(instance->real, on || echo_to_stderr(), n, categories);
}

FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
        fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))

/* pythonfmu's reset makes a new Python instance: the old one's arrays go with it */
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    static fmi2Status (*real)(fmi2Component);
    if (!real) real = (fmi2Status (*)(fmi2Component))real_function("fmi2Reset");
    if (!c || !real) return fmi2Error;
    Instance *instance = c;
    instance->cache.n_refs = 0;
    being_made = instance;
    fmi2Status status = real(instance->real);
    being_made = NULL;
    return status;
}
/* The getters also fill their output with a harmless value when there is no instance: a host
 * that ignores a failed fmi2Instantiate (ecos does) then reads NaN or "" instead of crashing on
 * uninitialised memory. */
#define FORWARD_GET_AS(scope, name, real_name, type, empty)                                 \
    scope fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[])  \
    {                                                                                      \
        static fmi2Status (*real)(fmi2Component, const fmi2ValueReference[], size_t, type[]); \
        if (c && !real)                                                                    \
            real = (fmi2Status (*)(fmi2Component, const fmi2ValueReference[], size_t, type[])) \
                real_function(#real_name);                                                 \
        if (c && real) return real(((Instance *)c)->real, vr, n, v);                       \
        for (size_t i = 0; v && i < n; i++) v[i] = empty;                                  \
        return fmi2Error;                                                                  \
    }
#define FORWARD_GET(name, type, empty) FORWARD_GET_AS(EXPORT, name, name, type, empty)

FORWARD_GET_AS(static, forward_get_real, fmi2GetReal, fmi2Real, __builtin_nan(""))

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    if (c && cached_get(&((Instance *)c)->cache, vr, n, v)) return fmi2OK;
    return forward_get_real(c, vr, n, v);
}
FORWARD_GET(fmi2GetInteger, fmi2Integer, 0)
FORWARD_GET(fmi2GetBoolean, fmi2Boolean, 0)
FORWARD_GET(fmi2GetString, fmi2String, "")
FORWARD_AS(static, forward_set_real, fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[],
           size_t n, const fmi2Real v[]), (c, vr, n, v))

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[])
{
    if (c && cached_set(&((Instance *)c)->cache, vr, n, v)) return fmi2OK;
    return forward_set_real(c, vr, n, v);
}
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size),
        (c, state, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (c, state, bytes, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size,
        fmi2FMUstate *state), (c, bytes, size, state))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference unknowns[],
        size_t nUnknown, const fmi2ValueReference knowns[], size_t nKnown, const fmi2Real dvKnown[],
        fmi2Real dvUnknown[]), (c, unknowns, nUnknown, knowns, nKnown, dvKnown, dvUnknown))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer order[], const fmi2Real value[]), (c, vr, n, order, value))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer order[], fmi2Real value[]), (c, vr, n, order, value))
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (c, s, value))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), (c, s, value))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value),
        (c, s, value))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value),
        (c, s, value))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value),
        (c, s, value))
