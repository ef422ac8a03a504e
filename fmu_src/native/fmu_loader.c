/* The Linux binary of our FMUs: an FMI 2.0 co-simulation layer over pythonfmu's slave classes.
 *
 * It becomes binaries/linux64/<modelIdentifier>.so.  pythonfmu builds the FMU (its model
 * description, its resources, its Fmi2Slave API); this file takes the place of pythonfmu's
 * export library, and calls the slave class's methods (do_step, get_real, ...) through
 * Python's stable C API.  It needs nothing of libpython at link time, so the one binary runs
 * in any Python host from 3.10 on, and in a host without Python.  python_runtime.c finds the
 * Python in the process, or loads and starts one (the build's, or a standalone FMU's own), on
 * the first fmi2Instantiate.  The library is linked -z nodelete: Python objects hold pointers
 * into it (the value cache's functions), so it stays loaded once loaded.
 *
 * fmi_bridge.py (beside this file; in the FMU's resources) is the Python half: it imports the
 * FMU's script and makes the slave (with a clear message when the host's Python lacks a
 * package), and words the log message of an exception that escaped the slave.  Such an exception makes the call return
 * fmi2Error; our slaves let none escape (docs/fmi-behaviour.md).
 *
 * Log messages: the slave appends them to its log queue (pythonfmu's Fmi2Slave.log); after
 * each call the loader passes them to the host's logger when the host asked for logging.  With
 * T3NWR_FMU_LOG=1 in the environment it also writes them to stderr, with the first non-OK
 * statuses of fmi2DoStep and the instance's name: for hosts that ignore statuses or drop log
 * messages (ecos does both).
 *
 * The value cache: fmi2SetReal of inputs and fmi2GetReal of current outputs without Python.
 * A call into Python costs a GIL round trip, a list built, a method looked up, its log queue
 * read: 1.5 to 2.5 us, where a master makes 7 calls per step.  Our FMUs' Python class
 * (t3nwr_fmu/nwr_fmu_base.py) gives the loader, after initialisation, arrays it owns: a slot
 * per Real input and per Real output that depends on no input, the slots' values, and whether
 * each output's value is current.  The loader then stores a set of inputs in their slots
 * (marking the inputs as set, which the class reads on its next call) and answers a get of
 * outputs that all have current slots from them.  Any other call, or a get of an output
 * without a current slot, goes to Python; after each step the class writes the outputs'
 * slots.  Python finds this loader's instance through t3nwr_instance_being_made() while its
 * constructor runs, inside fmi2Instantiate or fmi2Reset.

 */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

#include "python_runtime.h"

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

/* ---- instances ---- */
enum { CACHED_INPUT = 1, CACHED_OUTPUT = 2 };   /* a slot's kind */

typedef struct {              /* the value cache (see the top); the arrays are the class's */
    unsigned n_refs;          /* the value references 0 .. n_refs - 1 have a slot entry; 0: off */
    const int *slot;          /* value reference -> slot, -1: none */
    const unsigned char *kind;          /* per slot: CACHED_* */
    double *value;                      /* per slot */
    unsigned char *current;             /* per output slot: value is the output now */
    int *inputs_set;                    /* 1: an input was stored here since the class read them */
} ValueCache;

/* the slave's methods that the loader calls, looked up once per slave */
enum { DO_STEP, GET_REAL, SET_REAL, N_METHODS };
static const char *const method_names[N_METHODS] = {"do_step", "get_real", "set_real"};

typedef struct {
    PyObject *slave;                    /* the Python slave (a new one after fmi2Reset) */
    PyObject *log_queue;                /* its list of pythonfmu LogMsg */
    PyObject *method[N_METHODS];        /* its bound methods, or NULL until first used */
    PyObject *bridge;                   /* the module fmi_bridge */
    char *resources;                    /* the resources folder, a path */
    int visible;
    ValueCache cache;
    fmi2CallbackFunctions host;         /* what the host gave */
    int host_logging;                   /* the host's loggingOn, or its last fmi2SetDebugLogging */
    int statuses_shown;
    char last_error[4096];              /* the last error-level message, for a refused instance */
    char **strings;                     /* the last fmi2GetString's values, ours until the next */
    size_t n_strings;
    char name[200];
} Instance;

typedef struct {                        /* an FMU state: the slave's _get_fmu_state() */
    unsigned magic;
    PyObject *value;
} State;
#define STATE_MAGIC 0x7433f5a7u

#define STATUSES_SHOWN 5

/* T3NWR_FMU_LOG, read once: getenv may race with a host that changes its environment. */
static pthread_once_t echo_once = PTHREAD_ONCE_INIT;
static int echo;

static void read_echo(void)
{
    const char *flag = getenv("T3NWR_FMU_LOG");
    echo = flag && *flag && strcmp(flag, "0") != 0;
}

static int echo_to_stderr(void)
{
    pthread_once(&echo_once, read_echo);
    return echo;
}

static const char *status_name(fmi2Status status)
{
    static const char *names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal",
                                  "fmi2Pending"};
    return (unsigned)status < 6 ? names[status] : "unknown status";
}

/* One log message: to stderr when T3NWR_FMU_LOG asks, to the host when it logs. */
static void tell(Instance *instance, fmi2Status status, const char *category, const char *text)
{
    if (status >= fmi2Error)
        snprintf(instance->last_error, sizeof instance->last_error, "%s", text);
    if (echo_to_stderr())
        fprintf(stderr, "t3nwr-fmu %s [%s] %s\n", instance->name, status_name(status), text);
    if (instance->host.logger && instance->host_logging)
        instance->host.logger(instance->host.componentEnvironment, instance->name, status,
                              category, "%s", text);
}

/* The text of a Python object (str()), copied into out. */
static void text_of(PyObject *object, char *out, size_t size)
{
    PyObject *text = object ? py.PyObject_Str(object) : NULL;
    const char *utf8 = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    snprintf(out, size, "%s", utf8 ? utf8 : "(no text)");
    if (!utf8) py.PyErr_Clear();
    if (text) py.Py_DecRef(text);
}

/* An attribute of object (a new reference), or NULL with no exception left set. */
static PyObject *attribute(PyObject *object, const char *name)
{
    PyObject *value = object ? py.PyObject_GetAttrString(object, name) : NULL;
    if (!value) py.PyErr_Clear();
    return value;
}

/* Pass the messages in the slave's log queue to tell() and empty it.  With the GIL. */
static void drain_log(Instance *instance)
{
    ssize_t n = instance->log_queue ? py.PySequence_Size(instance->log_queue) : 0;
    if (n < 0) py.PyErr_Clear();
    for (ssize_t i = 0; i < n; i++) {
        PyObject *message = py.PySequence_GetItem(instance->log_queue, i);
        if (!message) py.PyErr_Clear();
        PyObject *status = attribute(message, "status");
        PyObject *category = attribute(message, "category");
        PyObject *msg = attribute(message, "msg");
        long level = status ? py.PyLong_AsLong(status) : fmi2Error;
        if (level == -1) py.PyErr_Clear();
        char text[8192], kind[64];
        text_of(msg, text, sizeof text);
        text_of(category, kind, sizeof kind);
        tell(instance, (level >= fmi2OK && level <= fmi2Pending) ? (fmi2Status)level : fmi2Error,
             kind, text);
        if (message) py.Py_DecRef(message);
        if (status) py.Py_DecRef(status);
        if (category) py.Py_DecRef(category);
        if (msg) py.Py_DecRef(msg);
    }
    if (n > 0 && py.PyList_SetSlice(instance->log_queue, 0, n, NULL) != 0) py.PyErr_Clear();
}

/* The Python exception now raised, as a log message at error level (worded by fmi_bridge);
 * the error is cleared.  With the GIL. */
static void report_exception(Instance *instance, const char *call)
{
    PyObject *kind = NULL, *value = NULL, *trace = NULL;
    py.PyErr_Fetch(&kind, &value, &trace);
    py.PyErr_NormalizeException(&kind, &value, &trace);
    PyObject *none = py.Py_BuildValue("");
    PyObject *description = NULL;
    if (instance->bridge && kind) {
        PyObject *describe = py.PyObject_GetAttrString(instance->bridge, "describe_exception");
        PyObject *args = describe ? py.Py_BuildValue("(OOO)", kind, value ? value : none,
                                                     trace ? trace : none) : NULL;
        description = args ? py.PyObject_CallObject(describe, args) : NULL;
        if (describe) py.Py_DecRef(describe);
        if (args) py.Py_DecRef(args);
    }
    if (!description) py.PyErr_Clear();     /* the bridge failed: its own error goes */
    char text[8192], message[8400];
    text_of(description ? description : value ? value : kind, text, sizeof text);
    py.PyErr_Clear();
    snprintf(message, sizeof message, "%s: %s", call, text);
    tell(instance, fmi2Error, "logStatusError", message);
    if (description) py.Py_DecRef(description);
    if (none) py.Py_DecRef(none);
    if (kind) py.Py_DecRef(kind);
    if (value) py.Py_DecRef(value);
    if (trace) py.Py_DecRef(trace);
}

/* Call a callable with arguments built from format and list (format NULL: none); the result,
 * or NULL with the exception reported as the error of `call`.  The log queue is drained
 * either way.  With the GIL. */
static PyObject *call_with(Instance *instance, const char *call, PyObject *callable,
                           const char *format, va_list list)
{
    PyObject *args = format ? py.Py_VaBuildValue(format, list) : NULL;
    PyObject *result = (callable && (!format || args)) ? py.PyObject_CallObject(callable, args)
                                                       : NULL;
    if (args) py.Py_DecRef(args);
    if (!result) report_exception(instance, call);
    drain_log(instance);
    return result;
}

/* call_with, the arguments given here. */
static PyObject *call_object(Instance *instance, const char *call, PyObject *callable,
                             const char *format, ...)
{
    va_list list;
    va_start(list, format);
    PyObject *result = call_with(instance, call, callable, format, list);
    va_end(list);
    return result;
}

/* A method of the slave (a new reference), or NULL with the exception reported. */
static PyObject *slave_method(Instance *instance, const char *call, const char *name)
{
    if (!instance->slave) {         /* a failed fmi2Reset left none: only reset or free help */
        char text[300];
        snprintf(text, sizeof text, "%s: this instance has no model (its last fmi2Reset "
                 "failed): reset it again or free it", call);
        tell(instance, fmi2Error, "logStatusError", text);
        return NULL;
    }
    PyObject *method = py.PyObject_GetAttrString(instance->slave, name);
    if (!method) report_exception(instance, call);
    return method;
}

/* A hot method of the slave, looked up once (a borrowed reference), or NULL. */
static PyObject *cached_method(Instance *instance, const char *call, int which)
{
    if (!instance->method[which])
        instance->method[which] = slave_method(instance, call, method_names[which]);
    return instance->method[which];
}

/* Call the slave's method `name` (see call_with); a new reference or NULL. */
static PyObject *call_method(Instance *instance, const char *call, const char *name,
                             const char *format, ...)
{
    PyObject *method = slave_method(instance, call, name);
    if (!method) return NULL;
    va_list list;
    va_start(list, format);
    PyObject *result = call_with(instance, call, method, format, list);
    va_end(list);
    py.Py_DecRef(method);
    return result;
}

/* Drop the slave, its queue and its methods.  With the GIL. */
static void drop_slave(Instance *instance)
{
    for (int i = 0; i < N_METHODS; i++) {
        if (instance->method[i]) py.Py_DecRef(instance->method[i]);
        instance->method[i] = NULL;
    }
    if (instance->log_queue) py.Py_DecRef(instance->log_queue);
    if (instance->slave) py.Py_DecRef(instance->slave);
    instance->log_queue = instance->slave = NULL;
}

static __thread void *being_made;      /* the Instance whose Python class is being constructed */

/* Make the slave (fmi2Instantiate, fmi2Reset): fmi_bridge.make_slave.  With the GIL. */
static int make_slave(Instance *instance, const char *call)
{
    instance->cache.n_refs = 0;         /* the old slave's arrays go with it */
    drop_slave(instance);
    PyObject *make = py.PyObject_GetAttrString(instance->bridge, "make_slave");
    if (!make) { report_exception(instance, call); return 0; }
    being_made = instance;
    instance->slave = call_object(instance, call, make, "(ssi)", instance->resources,
                                  instance->name, instance->visible);
    being_made = NULL;
    py.Py_DecRef(make);
    if (!instance->slave) return 0;
    instance->log_queue = py.PyObject_GetAttrString(instance->slave, "log_queue");
    if (!instance->log_queue) { report_exception(instance, call); return 0; }
    drain_log(instance);
    return 1;
}

/* A Python list of the value references (a new reference), or NULL with the error reported. */
static PyObject *reference_list(Instance *instance, const char *call,
                                const fmi2ValueReference vr[], size_t n)
{
    PyObject *list = py.PyList_New((ssize_t)n);
    for (size_t i = 0; list && i < n; i++) {
        PyObject *item = py.PyLong_FromUnsignedLong(vr[i]);
        if (!item || py.PyList_SetItem(list, (ssize_t)i, item) != 0) {
            py.Py_DecRef(list);
            list = NULL;
        }
    }
    if (!list) report_exception(instance, call);
    return list;
}

/* Put folder first on sys.path unless it is there; 1 if done (else an exception is set).
 * With the GIL. */
static int put_first_on_path(Instance *instance, const char *folder)
{
    (void)instance;
    PyObject *sys = py.PyImport_ImportModule("sys");
    PyObject *path = sys ? py.PyObject_GetAttrString(sys, "path") : NULL;
    PyObject *name = path ? py.PyUnicode_FromString(folder) : NULL;
    int there = name ? py.PySequence_Contains(path, name) : -1;
    PyObject *insert = there == 0 ? py.PyObject_GetAttrString(path, "insert") : NULL;
    PyObject *args = insert ? py.Py_BuildValue("(iO)", 0, name) : NULL;
    PyObject *done = args ? py.PyObject_CallObject(insert, args) : NULL;
    int ok = there == 1 || done != NULL;
    PyObject *owned[] = {done, args, insert, name, path, sys};
    for (size_t i = 0; i < sizeof owned / sizeof *owned; i++)
        if (owned[i]) py.Py_DecRef(owned[i]);
    return ok;
}

/* ---- the value cache ---- */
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

/* ---- the resource location ---- */
static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The resources folder of a file URI (file:///p, file:/p, file://localhost/p, each %XX
 * decoded) or of a plain path, holding the FMU's slavemodule.txt; 0 with why if not. */
static int resources_folder(fmi2String location, char *out, size_t size, char *why, size_t why_size)
{
    const char *from = location ? location : "";
    const char *c = from;
    if (strncmp(c, "file://localhost/", 17) == 0) c += 16;
    else if (strncmp(c, "file://", 7) == 0) c += 7;
    else if (strncmp(c, "file:", 5) == 0) c += 5;
    size_t n = 0;
    int nul = 0;                        /* a %00: no path holds one */
    for (; *c && n + 1 < size; c++) {
        int high, low;
        if (c[0] == '%' && (high = hex_digit(c[1])) >= 0 && (low = hex_digit(c[2])) >= 0) {
            nul |= high == 0 && low == 0;
            out[n++] = (char)(high * 16 + low);
            c += 2;
        } else {
            out[n++] = *c;
        }
    }
    out[n] = '\0';
    if (nul) n = 0;
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    char file[4096 + 32];
    snprintf(file, sizeof file, "%s/slavemodule.txt", out);
    if (*c == '\0' && n > 0 && access(file, R_OK) == 0) return 1;
    snprintf(why, why_size, "resource location '%s' is not this FMU's resources folder (no "
             "readable %s): pass the URI of the unzipped FMU's resources folder", from, file);
    return 0;
}

/* ---- the FMI functions ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

static void refuse_instance(const char *name, const fmi2CallbackFunctions *functions,
                            const char *why)
{
    fprintf(stderr, "t3nwr FMU loader: %s: %s\n", name ? name : "?", why);
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, name ? name : "", fmi2Error,
                          "logStatusError", "%s", why);
}

static void free_strings(Instance *instance)
{
    for (size_t i = 0; i < instance->n_strings; i++) free(instance->strings[i]);
    free(instance->strings);
    instance->strings = NULL;
    instance->n_strings = 0;
}

static void free_instance(Instance *instance)
{
    free_strings(instance);
    free(instance->resources);
    free(instance);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    (void)guid;     /* one binary per model: the importer checks the GUID against the XML */
    char why[5000], folder[4096];
    if (fmuType != fmi2CoSimulation) {
        refuse_instance(instanceName, functions, "this FMU is for co-simulation only "
                        "(fmi2CoSimulation); it has no model exchange interface");
        return NULL;
    }
    if (!python_runtime_ready()) {
        refuse_instance(instanceName, functions, python_runtime_error());
        return NULL;
    }
    if (!resources_folder(resourceLocation, folder, sizeof folder, why, sizeof why)) {
        refuse_instance(instanceName, functions, why);
        return NULL;
    }
    Instance *instance = calloc(1, sizeof *instance);
    if (!instance || !(instance->resources = strdup(folder))) {
        free(instance);
        return NULL;
    }
    if (functions) instance->host = *functions;
    snprintf(instance->name, sizeof instance->name, "%s", instanceName ? instanceName : "");
    instance->host_logging = loggingOn;
    instance->visible = visible;

    int gil = py.PyGILState_Ensure();
    int made = put_first_on_path(instance, folder)
               && (instance->bridge = py.PyImport_ImportModule("fmi_bridge")) != NULL;
    if (!made) report_exception(instance, "fmi2Instantiate: importing fmi_bridge");
    made = made && make_slave(instance, "fmi2Instantiate");
    if (!made) {
        drop_slave(instance);
        if (instance->bridge) py.Py_DecRef(instance->bridge);
    }
    py.PyGILState_Release(gil);
    if (!made) {        /* why, on stderr and to the host's logger, whether it logs or not */
        if (!instance->host_logging) refuse_instance(instanceName, functions, instance->last_error);
        else if (!echo_to_stderr()) fprintf(stderr, "t3nwr FMU loader: %s: %s\n",
                                            instance->name, instance->last_error);
        free_instance(instance);
        return NULL;
    }
    return instance;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Instance *instance = c;
    if (!instance || !python_runtime_ready()) return;
    int gil = py.PyGILState_Ensure();
    drop_slave(instance);
    if (instance->bridge) py.Py_DecRef(instance->bridge);
    py.PyGILState_Release(gil);
    free_instance(instance);
}

/* The status of a call that returns nothing of interest; the result is released. */
static fmi2Status status_of(PyObject *result)
{
    if (!result) return fmi2Error;
    py.Py_DecRef(result);
    return fmi2OK;
}

/* A slave method without arguments, as an FMI call. */
static fmi2Status simple_call(fmi2Component c, const char *call, const char *method)
{
    Instance *instance = c;
    if (!instance) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    fmi2Status status = status_of(call_method(instance, call, method, NULL));
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String categories[])
{
    (void)n, (void)categories;      /* the slaves log few messages: all categories or none */
    Instance *instance = c;
    if (!instance) return fmi2Error;
    instance->host_logging = on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *instance = c;
    if (!instance) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *stop = stopTimeDefined ? py.Py_BuildValue("d", stopTime) : py.Py_BuildValue("");
    PyObject *tol = toleranceDefined ? py.Py_BuildValue("d", tolerance) : py.Py_BuildValue("");
    fmi2Status status = (stop && tol) ? status_of(call_method(
        instance, "fmi2SetupExperiment", "setup_experiment", "(dOO)", startTime, stop, tol))
        : fmi2Error;
    if (stop) py.Py_DecRef(stop);
    if (tol) py.Py_DecRef(tol);
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return simple_call(c, "fmi2EnterInitializationMode", "enter_initialization_mode");
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return simple_call(c, "fmi2ExitInitializationMode", "exit_initialization_mode");
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    return simple_call(c, "fmi2Terminate", "terminate");
}

/* A new slave, as pythonfmu does: its constructor gives the defaults and time 0. */
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *instance = c;
    if (!instance) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    fmi2Status status = make_slave(instance, "fmi2Reset") ? fmi2OK : fmi2Error;
    py.PyGILState_Release(gil);
    return status;
}

/* fmi2DoStep: do_step's True is fmi2OK, False fmi2Discard; the first non-OK statuses are told
 * on stderr when asked (see the top). */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *instance = c;
    if (!instance) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *method = cached_method(instance, "fmi2DoStep", DO_STEP);
    PyObject *result = method ? call_object(instance, "fmi2DoStep", method, "(dd)",
                                            currentCommunicationPoint, communicationStepSize)
                              : NULL;
    fmi2Status status = fmi2Error;
    if (result) {
        int accepted = py.PyObject_IsTrue(result);
        status = accepted > 0 ? fmi2OK : accepted == 0 ? fmi2Discard : fmi2Error;
        if (accepted < 0) report_exception(instance, "fmi2DoStep: do_step's result");
        py.Py_DecRef(result);
    }
    py.PyGILState_Release(gil);
    if (status != fmi2OK && echo_to_stderr() && instance->statuses_shown < STATUSES_SHOWN) {
        instance->statuses_shown++;
        fprintf(stderr, "t3nwr-fmu %s fmi2DoStep(t = %.17g, h = %.17g) returned %s%s\n",
                instance->name, currentCommunicationPoint, communicationStepSize,
                status_name(status),
                instance->statuses_shown == STATUSES_SHOWN ? " (further statuses not shown)" : "");
    }
    return status;
}

/* ---- get and set ---- */
typedef enum { REAL, INTEGER, BOOLEAN, STRING } Kind;

/* One value of kind from a Python object into out[i]; 0 (with an exception) on failure. */
static int read_value(Instance *instance, Kind kind, PyObject *item, void *out, size_t i)
{
    switch (kind) {
    case REAL: ((fmi2Real *)out)[i] = py.PyFloat_AsDouble(item); break;
    case INTEGER: ((fmi2Integer *)out)[i] = (fmi2Integer)py.PyLong_AsLong(item); break;
    case BOOLEAN: ((fmi2Boolean *)out)[i] = py.PyObject_IsTrue(item) > 0; break;
    case STRING: {
        const char *text = py.PyUnicode_AsUTF8AndSize(item, NULL);
        char *copy = text ? strdup(text) : NULL;
        if (copy) instance->strings[instance->n_strings++] = copy;
        ((fmi2String *)out)[i] = copy ? copy : "";
        if (text && !copy) return 0;    /* out of memory */
        break;
    }
    }
    return py.PyErr_Occurred() == NULL;
}

/* A Python object for value i of kind (a new reference). */
static PyObject *value_object(Kind kind, const void *values, size_t i)
{
    switch (kind) {
    case REAL: return py.PyFloat_FromDouble(((const fmi2Real *)values)[i]);
    case INTEGER: return py.PyLong_FromLong(((const fmi2Integer *)values)[i]);
    case BOOLEAN: return py.PyBool_FromLong(((const fmi2Boolean *)values)[i]);
    case STRING: {
        const char *text = ((const fmi2String *)values)[i];
        return py.PyUnicode_FromString(text ? text : "");
    }
    }
    return NULL;
}

static const char *const get_methods[] = {"get_real", "get_integer", "get_boolean", "get_string"};
static const char *const set_methods[] = {"set_real", "set_integer", "set_boolean", "set_string"};

/* A harmless value in each of out[0..n) (a failed get, or no instance: ecos reads on). */
static void fill_harmless(Kind kind, void *out, size_t n)
{
    for (size_t i = 0; out && i < n; i++) {
        switch (kind) {
        case REAL: ((fmi2Real *)out)[i] = __builtin_nan(""); break;
        case INTEGER: ((fmi2Integer *)out)[i] = 0; break;
        case BOOLEAN: ((fmi2Boolean *)out)[i] = 0; break;
        case STRING: ((fmi2String *)out)[i] = ""; break;
        }
    }
}

static fmi2Status get_values(fmi2Component c, const char *call, Kind kind,
                             const fmi2ValueReference vr[], size_t n, void *out)
{
    Instance *instance = c;
    if (!instance || (n && (!vr || !out))) {
        fill_harmless(kind, out, n);
        return fmi2Error;
    }
    int gil = py.PyGILState_Ensure();
    if (kind == STRING) {
        free_strings(instance);
        if (!(instance->strings = calloc(n ? n : 1, sizeof *instance->strings))) {
            py.PyGILState_Release(gil);
            tell(instance, fmi2Error, "logStatusError", "fmi2GetString: out of memory");
            fill_harmless(kind, out, n);
            return fmi2Error;
        }
    }
    fmi2Status status = fmi2Error;
    PyObject *list = reference_list(instance, call, vr, n);
    PyObject *method = !list ? NULL : kind == REAL ? cached_method(instance, call, GET_REAL)
                                                   : slave_method(instance, call, get_methods[kind]);
    PyObject *values = method ? call_object(instance, call, method, "(O)", list) : NULL;
    if (values) {
        status = py.PySequence_Size(values) == (ssize_t)n ? fmi2OK : fmi2Error;
        for (size_t i = 0; status == fmi2OK && i < n; i++) {
            PyObject *item = py.PySequence_GetItem(values, (ssize_t)i);
            if (!item || !read_value(instance, kind, item, out, i)) status = fmi2Error;
            if (item) py.Py_DecRef(item);
        }
        if (status != fmi2OK) {
            if (py.PyErr_Occurred()) report_exception(instance, call);
            else tell(instance, fmi2Error, "logStatusError", "the slave's getter returned a "
                      "number of values other than the number of value references");
        }
        py.Py_DecRef(values);
    }
    if (status != fmi2OK) fill_harmless(kind, out, n);
    if (method && kind != REAL) py.Py_DecRef(method);
    if (list) py.Py_DecRef(list);
    py.PyGILState_Release(gil);
    return status;
}

static fmi2Status set_values(fmi2Component c, const char *call, Kind kind,
                             const fmi2ValueReference vr[], size_t n, const void *values)
{
    Instance *instance = c;
    if (!instance || (n && (!vr || !values))) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *list = reference_list(instance, call, vr, n);
    PyObject *items = list ? py.PyList_New((ssize_t)n) : NULL;
    for (size_t i = 0; items && i < n; i++) {
        PyObject *item = value_object(kind, values, i);
        if (!item || py.PyList_SetItem(items, (ssize_t)i, item) != 0) {
            py.Py_DecRef(items);
            items = NULL;
        }
    }
    if (list && !items) report_exception(instance, call);
    PyObject *method = !items ? NULL : kind == REAL ? cached_method(instance, call, SET_REAL)
                                                    : slave_method(instance, call, set_methods[kind]);
    fmi2Status status = method ? status_of(call_object(instance, call, method, "(OO)", list,
                                                       items)) : fmi2Error;
    if (method && kind != REAL) py.Py_DecRef(method);
    if (items) py.Py_DecRef(items);
    if (list) py.Py_DecRef(list);
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    if (c && vr && v && cached_get(&((Instance *)c)->cache, vr, n, v)) return fmi2OK;
    return get_values(c, "fmi2GetReal", REAL, vr, n, v);
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[])
{
    return get_values(c, "fmi2GetInteger", INTEGER, vr, n, v);
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[])
{
    return get_values(c, "fmi2GetBoolean", BOOLEAN, vr, n, v);
}

/* The strings stay valid until the next fmi2GetString of this instance, or its end. */
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[])
{
    return get_values(c, "fmi2GetString", STRING, vr, n, v);
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[])
{
    if (c && vr && v && cached_set(&((Instance *)c)->cache, vr, n, v)) return fmi2OK;
    return set_values(c, "fmi2SetReal", REAL, vr, n, v);
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[])
{
    return set_values(c, "fmi2SetInteger", INTEGER, vr, n, v);
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[])
{
    return set_values(c, "fmi2SetBoolean", BOOLEAN, vr, n, v);
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[])
{
    return set_values(c, "fmi2SetString", STRING, vr, n, v);
}

/* ---- FMU state: the slave's _get_fmu_state() held by a State ---- */
static State *state_of(fmi2FMUstate state)
{
    State *s = state;
    return (s && s->magic == STATE_MAGIC) ? s : NULL;
}

/* Keep value (a new reference) in *state: the State given back to reuse, or a new one. */
static fmi2Status keep_state(Instance *instance, fmi2FMUstate *state, PyObject *value)
{
    State *kept = state_of(*state);
    if (!kept && !(kept = calloc(1, sizeof *kept))) {
        py.Py_DecRef(value);
        tell(instance, fmi2Error, "logStatusError", "out of memory for an FMU state");
        return fmi2Error;
    }
    if (kept->value) py.Py_DecRef(kept->value);
    kept->magic = STATE_MAGIC;
    kept->value = value;
    *state = kept;
    return fmi2OK;
}

static int refuse_state(Instance *instance, const char *call)
{
    char text[200];
    snprintf(text, sizeof text, "%s: not an FMU state of this FMU (NULL, freed, or another's)",
             call);
    tell(instance, fmi2Error, "logStatusError", text);
    return 0;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *instance = c;
    if (!instance || !state) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *value = call_method(instance, "fmi2GetFMUstate", "_get_fmu_state", NULL);
    fmi2Status status = value ? keep_state(instance, state, value) : fmi2Error;
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *instance = c;
    if (!instance) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    State *s = state_of(state);
    fmi2Status status = !s ? (refuse_state(instance, "fmi2SetFMUstate"), fmi2Error)
        : status_of(call_method(instance, "fmi2SetFMUstate", "_set_fmu_state", "(O)", s->value));
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *instance = c;
    if (!instance || !state) return fmi2Error;
    if (!*state) return fmi2OK;         /* FMI: nothing to free */
    int gil = py.PyGILState_Ensure();
    State *s = state_of(*state);
    fmi2Status status = fmi2Error;
    if (!s) {
        refuse_state(instance, "fmi2FreeFMUstate");
    } else {
        py.Py_DecRef(s->value);
        s->magic = 0;
        free(s);
        *state = NULL;
        status = fmi2OK;
    }
    py.PyGILState_Release(gil);
    return status;
}

/* The bytes of a state (a new reference to a bytes object), by the slave's
 * _fmu_state_to_bytes; NULL with the error reported.  With the GIL. */
static PyObject *state_bytes(Instance *instance, const char *call, fmi2FMUstate state)
{
    State *s = state_of(state);
    if (!s) {
        refuse_state(instance, call);
        return NULL;
    }
    return call_method(instance, call, "_fmu_state_to_bytes", "(O)", s->value);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *instance = c;
    if (!instance || !size) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *bytes = state_bytes(instance, "fmi2SerializedFMUstateSize", state);
    char *data;
    ssize_t length = -1;
    if (bytes && py.PyBytes_AsStringAndSize(bytes, &data, &length) != 0) {
        report_exception(instance, "fmi2SerializedFMUstateSize");
        length = -1;
    }
    if (length >= 0) *size = (size_t)length;
    if (bytes) py.Py_DecRef(bytes);
    py.PyGILState_Release(gil);
    return length >= 0 ? fmi2OK : fmi2Error;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                        size_t size)
{
    Instance *instance = c;
    if (!instance || (size && !bytes)) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *serial = state_bytes(instance, "fmi2SerializeFMUstate", state);
    char *data;
    ssize_t length = -1;
    fmi2Status status = fmi2Error;
    if (serial && py.PyBytes_AsStringAndSize(serial, &data, &length) != 0) {
        report_exception(instance, "fmi2SerializeFMUstate");
    } else if (serial && (size_t)length > size) {
        char text[200];
        snprintf(text, sizeof text, "fmi2SerializeFMUstate: the state takes %zd bytes, the "
                 "buffer has %zu (ask fmi2SerializedFMUstateSize)", length, size);
        tell(instance, fmi2Error, "logStatusError", text);
    } else if (serial) {
        memcpy(bytes, data, (size_t)length);
        status = fmi2OK;
    }
    if (serial) py.Py_DecRef(serial);
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state)
{
    Instance *instance = c;
    if (!instance || !state || (size && !bytes)) return fmi2Error;
    int gil = py.PyGILState_Ensure();
    PyObject *serial = py.PyBytes_FromStringAndSize(bytes, (ssize_t)size);
    if (!serial) report_exception(instance, "fmi2DeSerializeFMUstate");
    PyObject *value = serial ? call_method(instance, "fmi2DeSerializeFMUstate",
                                           "_fmu_state_from_bytes", "(O)", serial) : NULL;
    fmi2Status status = value ? keep_state(instance, state, value) : fmi2Error;
    if (serial) py.Py_DecRef(serial);
    py.PyGILState_Release(gil);
    return status;
}

/* ---- what the model description does not offer ---- */
static fmi2Status not_offered(fmi2Component c, const char *call, fmi2Status status)
{
    Instance *instance = c;
    if (!instance) return fmi2Error;
    char text[300];
    snprintf(text, sizeof text, "%s is not offered by this FMU (see its model description)",
             call);
    tell(instance, status, status == fmi2Error ? "logStatusError" : "logStatusDiscard", text);
    return status;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                               size_t nu, const fmi2ValueReference k[], size_t nk,
                                               const fmi2Real dk[], fmi2Real du[])
{
    (void)u, (void)nu, (void)k, (void)nk, (void)dk, (void)du;
    return not_offered(c, "fmi2GetDirectionalDerivative", fmi2Error);
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer order[],
                                              const fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return not_offered(c, "fmi2SetRealInputDerivatives", fmi2Error);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer order[],
                                               fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return not_offered(c, "fmi2GetRealOutputDerivatives", fmi2Error);
}

/* Steps are synchronous: there is never a step to cancel, nor a pending status. */
EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    return not_offered(c, "fmi2CancelStep", fmi2Error);
}

/* The status queries: there is never a pending step to ask about.  *value gets a defined
 * value all the same (no status, not terminated, time 0, ""), for masters that read it. */
#define STATUS_QUERY(name, type, none)                                                \
    EXPORT fmi2Status name(fmi2Component c, const fmi2StatusKind s, type *value)      \
    {                                                                                 \
        (void)s;                                                                      \
        if (value) *value = none;                                                     \
        return not_offered(c, #name, fmi2Discard);                                    \
    }
STATUS_QUERY(fmi2GetStatus, fmi2Status, fmi2OK)
STATUS_QUERY(fmi2GetRealStatus, fmi2Real, 0.0)
STATUS_QUERY(fmi2GetIntegerStatus, fmi2Integer, 0)
STATUS_QUERY(fmi2GetBooleanStatus, fmi2Boolean, 0)
STATUS_QUERY(fmi2GetStringStatus, fmi2String, "")
