/* A native FMI 2.0 co-simulation host (no Python in it) for the FMUs' loader under
 * AddressSanitizer and UBSan: tests/native/sanitizer_checks.py builds it and the loader with
 * -fsanitize=address,undefined and runs it on the extracted NWRPlant and T3Controller.
 *
 *     fmi_host STEPS  PLANT_DIR PLANT_MODEL PLANT_GUID U X  CONTROLLER_DIR MODEL GUID X U_ETC
 *
 * U, X, U_ETC: comma-separated value references: the plant's inputs u and outputs x, the
 * controller's inputs x and its outputs, u first.  The host runs the paper's loop for STEPS
 * steps (Gauss-Seidel, then a part with both FMUs stepped at once on two threads, as ecos
 * does) and on the way every path of the loader it can reach: a refused instantiation (the
 * getters' harmless values without an instance), the value cache (sets of inputs, gets of
 * state outputs) and the calls that go to Python (a get of outputs that depend on inputs, a
 * set before initialisation, an unknown value reference), FMU state, reset, logging, a step
 * that fails.  It checks statuses and values, frees both instances and returns from main: the
 * process exits normally, through the C exit handlers, as ecos does.  It prints
 * "fmi_host: ok" and a summary last; a failed check prints itself and exits 1.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- FMI 2.0 (as the standard defines it) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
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

#define CHECK(condition, ...)                                                                \
    do {                                                                                     \
        if (!(condition)) {                                                                  \
            fprintf(stderr, "fmi_host.c:%d: check failed: %s: ", __LINE__, #condition);      \
            fprintf(stderr, __VA_ARGS__);                                                    \
            fputc('\n', stderr);                                                             \
            exit(1);                                                                         \
        }                                                                                    \
    } while (0)

typedef struct {
    const char *name;
    void *library;
    const char *(*version)(void);
    const char *(*types_platform)(void);
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*free_instance)(fmi2Component);
    fmi2Status (*set_debug_logging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*setup_experiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                   fmi2Real);
    fmi2Status (*enter_initialization)(fmi2Component);
    fmi2Status (*exit_initialization)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*get_integer)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*get_boolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*get_string)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*set_state)(fmi2Component, fmi2FMUstate);
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*state_size)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serialize)(fmi2Component, fmi2FMUstate, char[], size_t);
    fmi2Status (*deserialize)(fmi2Component, const char[], size_t, fmi2FMUstate *);
    fmi2Status (*get_status)(fmi2Component, fmi2StatusKind, fmi2Status *);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    const char *guid;
    char resources[PATH_MAX + 16];      /* file:// URI of the resources folder */
    fmi2ValueReference *inputs, *outputs;
    size_t n_inputs, n_outputs;
} Fmu;

static void *symbol(void *library, const char *name)
{
    void *f = dlsym(library, name);
    CHECK(f, "the FMU's binary has no %s", name);
    return f;
}

/* "11,12,13": the count and the values, allocated at the exact size */
static fmi2ValueReference *value_references(const char *text, size_t *n)
{
    size_t count = 1;
    for (const char *c = text; *c; c++) count += *c == ',';
    fmi2ValueReference *vr = malloc(count * sizeof *vr);
    CHECK(vr, "out of memory");
    char *end;
    for (size_t i = 0; i < count; i++, text = end + 1) {
        vr[i] = (fmi2ValueReference)strtoul(text, &end, 10);
        CHECK(end != text && (*end == ',' || (*end == '\0' && i + 1 == count)),
              "bad value references at '%s'", text);
    }
    *n = count;
    return vr;
}

/* A URI path: spaces as %20 (what the loader reads back) */
static void file_uri(char *out, size_t size, const char *dir, const char *leaf)
{
    size_t n = (size_t)snprintf(out, size, "file://");
    for (const char *c = dir; *c; c++)
        n += (size_t)snprintf(out + n, n < size ? size - n : 0, *c == ' ' ? "%%20" : "%c", *c);
    n += (size_t)snprintf(out + n, n < size ? size - n : 0, "/%s", leaf);
    CHECK(n < size, "path too long: %s", dir);
}

static void load(Fmu *fmu, const char *name, char **arg)
{
    const char *dir = arg[0], *model = arg[1];
    char path[PATH_MAX];
    CHECK((size_t)snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model) < sizeof path,
          "path too long");
    fmu->name = name;
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    CHECK(fmu->library, "dlopen %s: %s", path, dlerror());
    fmu->guid = arg[2];
    file_uri(fmu->resources, sizeof fmu->resources, dir, "resources");
    fmu->inputs = value_references(arg[3], &fmu->n_inputs);
    fmu->outputs = value_references(arg[4], &fmu->n_outputs);
#define RESOLVE(field, name) *(void **)&fmu->field = symbol(fmu->library, #name)
    RESOLVE(version, fmi2GetVersion);
    RESOLVE(types_platform, fmi2GetTypesPlatform);
    RESOLVE(instantiate, fmi2Instantiate);
    RESOLVE(free_instance, fmi2FreeInstance);
    RESOLVE(set_debug_logging, fmi2SetDebugLogging);
    RESOLVE(setup_experiment, fmi2SetupExperiment);
    RESOLVE(enter_initialization, fmi2EnterInitializationMode);
    RESOLVE(exit_initialization, fmi2ExitInitializationMode);
    RESOLVE(terminate, fmi2Terminate);
    RESOLVE(reset, fmi2Reset);
    RESOLVE(get_real, fmi2GetReal);
    RESOLVE(set_real, fmi2SetReal);
    RESOLVE(get_integer, fmi2GetInteger);
    RESOLVE(get_boolean, fmi2GetBoolean);
    RESOLVE(get_string, fmi2GetString);
    RESOLVE(get_state, fmi2GetFMUstate);
    RESOLVE(set_state, fmi2SetFMUstate);
    RESOLVE(free_state, fmi2FreeFMUstate);
    RESOLVE(state_size, fmi2SerializedFMUstateSize);
    RESOLVE(serialize, fmi2SerializeFMUstate);
    RESOLVE(deserialize, fmi2DeSerializeFMUstate);
    RESOLVE(get_status, fmi2GetStatus);
    RESOLVE(do_step, fmi2DoStep);
#undef RESOLVE
    CHECK(strcmp(fmu->version(), "2.0") == 0, "fmi2GetVersion: %s", fmu->version());
    CHECK(strcmp(fmu->types_platform(), "default") == 0, "fmi2GetTypesPlatform");
}

/* ---- the host's callbacks ---- */
typedef struct {                /* the callbacks of some instances, alive until they are freed */
    fmi2CallbackFunctions callbacks;
    long messages;              /* log messages received */
    fmi2Status worst;
    char last[512];
} Log;

static void host_logger(fmi2ComponentEnvironment environment, fmi2String instance,
                        fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Log *log = environment;
    va_list args;
    va_start(args, message);
    vsnprintf(log->last, sizeof log->last, message ? message : "", args);
    va_end(args);
    log->messages++;
    if (status > log->worst) log->worst = status;
    if (status > fmi2Warning)
        fprintf(stderr, "fmi_host log: %s [%s] %s\n", instance ? instance : "?",
                category ? category : "", log->last);
}

static void *allocate(size_t n, size_t size) { return calloc(n, size); }

static fmi2Component instantiate(Fmu *fmu, const char *name, Log *log, int logging)
{
    log->callbacks = (fmi2CallbackFunctions){host_logger, allocate, free, NULL, log};
    fmi2Component c = fmu->instantiate(name, fmi2CoSimulation, fmu->guid, fmu->resources,
                                       &log->callbacks, 0, logging);
    CHECK(c, "fmi2Instantiate %s failed: %s", name, log->last);
    return c;
}

static void initialise(Fmu *fmu, fmi2Component c, double start)
{
    CHECK(fmu->setup_experiment(c, 0, 0.0, start, 0, 0.0) == fmi2OK, "%s setup", fmu->name);
    CHECK(fmu->enter_initialization(c) == fmi2OK, "%s enter initialisation", fmu->name);
    CHECK(fmu->exit_initialization(c) == fmi2OK, "%s exit initialisation", fmu->name);
}

static void get(Fmu *fmu, fmi2Component c, const fmi2ValueReference *vr, size_t n, double *v)
{
    fmi2Status s = fmu->get_real(c, vr, n, v);
    CHECK(s == fmi2OK, "%s fmi2GetReal returned %d", fmu->name, s);
    for (size_t i = 0; i < n; i++) CHECK(isfinite(v[i]), "%s output %u = %g", fmu->name, vr[i], v[i]);
}

static void set(Fmu *fmu, fmi2Component c, const fmi2ValueReference *vr, size_t n, const double *v)
{
    fmi2Status s = fmu->set_real(c, vr, n, v);
    CHECK(s == fmi2OK, "%s fmi2SetReal returned %d", fmu->name, s);
}

/* ---- the loop ---- */
typedef struct {
    Fmu *fmu;
    fmi2Component c;
    double t, h;
    fmi2Status status;
} Step;

static void *step_thread(void *arg)
{
    Step *step = arg;
    step->status = step->fmu->do_step(step->c, step->t, step->h, 1);
    return NULL;
}

/* Steps k .. k + n - 1 of the paper's loop, h each: the plant's x read and set on the
 * controller, the controller's outputs (u first) read and u set on the plant, then both step:
 * one after the other, or at once on two threads.  The controller's outputs are read twice:
 * u alone (a state output: from the value cache) and all of them (most depend on x: Python). */
static long run(Fmu *plant, fmi2Component p, Fmu *controller, fmi2Component c, long k, long n,
                double h, int threads, double *x, double *outputs)
{
    double *u = malloc(plant->n_inputs * sizeof *u);
    CHECK(u, "out of memory");
    for (long end = k + n; k < end; k++) {
        double t = (double)k * h;
        get(plant, p, plant->outputs, plant->n_outputs, x);
        set(controller, c, controller->inputs, controller->n_inputs, x);
        get(controller, c, controller->outputs, plant->n_inputs, u);
        get(controller, c, controller->outputs, controller->n_outputs, outputs);
        for (size_t i = 0; i < plant->n_inputs; i++)
            CHECK(u[i] == outputs[i], "u%zu: %.17g from the cache, %.17g from Python", i + 1, u[i],
                  outputs[i]);
        set(plant, p, plant->inputs, plant->n_inputs, u);
        Step steps[2] = {{controller, c, t, h, fmi2Fatal}, {plant, p, t, h, fmi2Fatal}};
        if (threads) {
            pthread_t thread;
            CHECK(pthread_create(&thread, NULL, step_thread, &steps[0]) == 0, "pthread_create");
            step_thread(&steps[1]);
            CHECK(pthread_join(thread, NULL) == 0, "pthread_join");
        } else {
            step_thread(&steps[0]);
            step_thread(&steps[1]);
        }
        for (int i = 0; i < 2; i++)
            CHECK(steps[i].status == fmi2OK, "%s fmi2DoStep(t = %g) returned %d", steps[i].fmu->name,
                  t, steps[i].status);
    }
    free(u);
    return k;
}

int main(int argc, char **argv)
{
    CHECK(argc == 12, "usage: fmi_host STEPS PLANT_DIR MODEL GUID U X CONTROLLER_DIR MODEL GUID X "
          "U_ETC (%d arguments)", argc - 1);
    long steps = strtol(argv[1], NULL, 10);
    CHECK(steps >= 20, "STEPS: at least 20");
    Fmu plant, controller;
    memset(&plant, 0, sizeof plant);
    memset(&controller, 0, sizeof controller);
    load(&plant, "plant", argv + 2);
    load(&controller, "controller", argv + 7);
    CHECK(plant.n_outputs == controller.n_inputs && controller.n_outputs >= plant.n_inputs,
          "the wiring: the plant's outputs are the controller's inputs, its first outputs the "
          "plant's inputs");
    CHECK(plant.n_inputs <= 16 && plant.n_outputs <= 16, "at most 16 plant inputs and outputs");
    Log log = {.worst = fmi2OK};

    /* A refused instantiation: resource locations that are not the FMU's (one longer than
     * any path), then the harmless values of the getters without an instance. */
    size_t long_size = PATH_MAX + 64;
    char *too_long = malloc(long_size);
    CHECK(too_long, "out of memory");
    memset(too_long, 'a', long_size - 1);
    memcpy(too_long, "file://", 7);
    too_long[long_size - 1] = '\0';
    const char *wrong[] = {"file:///nonexistent%20folder/resources", "", too_long, NULL};
    log.callbacks = (fmi2CallbackFunctions){host_logger, allocate, free, NULL, &log};
    for (int i = 0; i < 4; i++) {
        log.messages = 0;
        fmi2Component none = plant.instantiate("refused", fmi2CoSimulation, plant.guid, wrong[i],
                                               &log.callbacks, 0, 0);
        CHECK(!none && log.messages == 1 && log.worst == fmi2Error, "resource location %d", i);
    }
    CHECK(strstr(log.last, "not this FMU's resources folder"), "message: %s", log.last);
    free(too_long);
    log.worst = fmi2OK;
    double real = 0;
    fmi2Integer integer = 7;
    fmi2Boolean boolean = 7;
    fmi2String string = NULL;
    fmi2ValueReference vr0 = 0;
    CHECK(plant.get_real(NULL, &vr0, 1, &real) == fmi2Error && isnan(real), "get real, no instance");
    CHECK(plant.get_integer(NULL, &vr0, 1, &integer) == fmi2Error && integer == 0, "integer");
    CHECK(plant.get_boolean(NULL, &vr0, 1, &boolean) == fmi2Error && boolean == 0, "boolean");
    CHECK(plant.get_string(NULL, &vr0, 1, &string) == fmi2Error && string && !*string, "string");
    CHECK(plant.do_step(NULL, 0, 1e-3, 1) == fmi2Error && plant.set_real(NULL, &vr0, 1, &real)
          == fmi2Error && plant.terminate(NULL) == fmi2Error, "no instance");
    plant.free_instance(NULL);

    /* The two instances; a set of the plant's inputs before initialisation (no cache yet) */
    fmi2Component p = instantiate(&plant, "plant", &log, 1);
    fmi2Component c = instantiate(&controller, "controller", &log, 0);
    CHECK(controller.set_debug_logging(c, 1, 0, NULL) == fmi2OK, "fmi2SetDebugLogging");
    double u0[] = {3.0};
    CHECK(plant.setup_experiment(p, 0, 0.0, 0.0, 0, 0.0) == fmi2OK, "plant setup");
    CHECK(plant.enter_initialization(p) == fmi2OK, "plant enter initialisation");
    set(&plant, p, plant.inputs, 1, u0);
    CHECK(plant.exit_initialization(p) == fmi2OK, "plant exit initialisation");
    initialise(&controller, c, 0.0);

    double *x = malloc(plant.n_outputs * sizeof *x);
    double *outputs = malloc(controller.n_outputs * sizeof *outputs);
    double *saved = malloc(plant.n_outputs * sizeof *saved);
    CHECK(x && outputs && saved, "out of memory");
    const double h = 1e-3;
    long quarter = steps / 4, k = 0;

    k = run(&plant, p, &controller, c, k, quarter, h, 0, x, outputs);

    /* FMU state: saved, two steps made, restored: the plant's outputs are back (its slots go
     * stale: those gets reach Python), and the same two steps give the same outputs; once
     * more from the state serialised to bytes and read back; then restored again, for the
     * loop to go on */
    fmi2FMUstate state = NULL, copy = NULL;
    CHECK(plant.get_state(p, &state) == fmi2OK && state, "fmi2GetFMUstate");
    size_t size = 0;
    CHECK(plant.state_size(p, state, &size) == fmi2OK && size > 0, "fmi2SerializedFMUstateSize");
    char *bytes = malloc(size);
    CHECK(bytes && plant.serialize(p, state, bytes, size) == fmi2OK, "fmi2SerializeFMUstate");
    CHECK(plant.serialize(p, state, bytes, size - 1) == fmi2Error, "a buffer too small");
    CHECK(plant.deserialize(p, bytes, size, &copy) == fmi2OK && copy, "fmi2DeSerializeFMUstate");
    free(bytes);
    get(&plant, p, plant.outputs, plant.n_outputs, saved);
    double *u = outputs;        /* the controller's u of the last step, unchanged */
    double after[3][16];
    for (int pass = 0; pass < 3; pass++) {
        if (pass) {
            CHECK(plant.set_state(p, pass == 1 ? state : copy) == fmi2OK, "fmi2SetFMUstate");
            get(&plant, p, plant.outputs, plant.n_outputs, x);
            CHECK(memcmp(x, saved, plant.n_outputs * sizeof *x) == 0, "outputs restored");
        }
        for (int i = 0; i < 2; i++) {
            set(&plant, p, plant.inputs, plant.n_inputs, u);
            CHECK(plant.do_step(p, (double)(k + i) * h, h, 1) == fmi2OK, "plant step");
        }
        get(&plant, p, plant.outputs, plant.n_outputs, after[pass]);
        CHECK(memcmp(after[0], after[pass], plant.n_outputs * sizeof(double)) == 0,
              "the same steps");
    }
    CHECK(plant.free_state(p, &copy) == fmi2OK && !copy, "fmi2FreeFMUstate");
    CHECK(plant.set_state(p, state) == fmi2OK, "fmi2SetFMUstate");      /* back at t = k h */
    CHECK(plant.free_state(p, &state) == fmi2OK, "fmi2FreeFMUstate");

    /* An unknown value reference (beyond the value cache's) goes to Python, which logs an
     * error and gives NaN; fmi2GetStatus is not offered: fmi2Discard */
    fmi2ValueReference unknown[] = {plant.outputs[0], 100000};
    saved[1] = 0;
    plant.get_real(p, unknown, 2, saved);
    CHECK(isnan(saved[1]) && log.worst == fmi2Error && strstr(log.last, "100000"),
          "an unknown value reference: %g, %s", saved[1], log.last);
    fmi2Status kind = fmi2OK;
    CHECK(plant.get_status(p, fmi2DoStepStatus, &kind) == fmi2Discard && kind == fmi2OK,
          "fmi2GetStatus");
    log.worst = fmi2OK;

    k = run(&plant, p, &controller, c, k, quarter, h, 1, x, outputs);

    /* The controller reset and initialised again (its value cache off, then its new
     * instance's on): the loop goes on from there */
    CHECK(controller.reset(c) == fmi2OK, "fmi2Reset");
    initialise(&controller, c, (double)k * h);
    k = run(&plant, p, &controller, c, k, steps - k, h, 0, x, outputs);

    /* A third instance, of the plant: a NaN input is stored in C; the step that uses it fails
     * and logs why */
    Log nan_log = {.worst = fmi2OK};
    fmi2Component q = instantiate(&plant, "plant-nan", &nan_log, 1);
    initialise(&plant, q, 0.0);
    double bad[16];
    for (size_t i = 0; i < plant.n_inputs; i++) bad[i] = i ? 0.0 : NAN;
    set(&plant, q, plant.inputs, plant.n_inputs, bad);
    fmi2Status s = plant.do_step(q, 0.0, h, 1);
    CHECK(s > fmi2Warning && nan_log.messages > 0 && nan_log.worst > fmi2Warning,
          "a NaN input: status %d, %ld messages", s, nan_log.messages);
    plant.free_instance(q);

    CHECK(plant.terminate(p) == fmi2OK && controller.terminate(c) == fmi2OK, "fmi2Terminate");
    plant.free_instance(p);
    controller.free_instance(c);
    CHECK(log.worst <= fmi2Warning, "a message above fmi2Warning: %s", log.last);
    printf("fmi_host: ok\n{\"steps\": %ld, \"x\": [", k);
    for (size_t i = 0; i < plant.n_outputs; i++) printf("%s%.17g", i ? ", " : "", x[i]);
    printf("], \"messages\": %ld}\n", log.messages);
    fflush(stdout);
    free(x), free(outputs), free(saved);
    free(plant.inputs), free(plant.outputs), free(controller.inputs), free(controller.outputs);
    return 0;      /* exit handlers and all (the libraries stay loaded, as a host leaves them) */
}
