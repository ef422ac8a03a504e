/* A native FMI 2.0 host with no Python in it, as a toolchain is: it loads the controller FMU
 * T3Controller from its unzipped folder and runs the paper's loop against a plant written
 * here in C (eq. 53, RK4 with the input held), controller-first Gauss-Seidel at 1 ms.  Like
 * Simulink on each run, it loads, runs, frees and unloads (dlclose) the FMU `cycles` times in
 * one process.  Each cycle prints one JSON line with the RMSE of x - xd, the late max |e|
 * (after 10 s), the last state, and the wall times of fmi2Instantiate and of the rest of the
 * run [s]; a failed call prints itself and exits 1.
 *
 *     paper_host FMU_DIR MODEL GUID CYCLES STOP  X1,X2,X3 U1,U2 X1D,X2D,X3D
 *
 * the last three: value references of the controller's inputs x, outputs u, outputs xd.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...)
{
    (void)env; (void)category;
    if (status > 1) fprintf(stderr, "log %s (%d): %s\n", name, status, message);
}

static void die(const char *what) { printf("paper_host: %s failed\n", what); exit(1); }

static void parse(const char *text, fmi2ValueReference *out, int n)
{
    for (int i = 0; i < n; i++) {
        out[i] = (fmi2ValueReference)strtoul(text, (char **)&text, 10);
        if (*text == ',') text++;
    }
}

/* eq. 53: x3' = -x1 + 3 x2 (1 - x1^2) + x2 u1 + cos(0.2 pi t) + 2 cos(0.4 sqrt(t + 1)) */
static double x3_rate(double t, double x1, double x2, double u1)
{
    return -x1 + 3.0 * x2 * (1.0 - x1 * x1) + x2 * u1 + cos(0.2 * M_PI * t)
           + 2.0 * cos(0.4 * sqrt(t + 1.0));
}

static void plant_step(double t, double *x, double u1, double u2, double h, int substeps)
{
    double dt = h / substeps;
    for (int i = 0; i < substeps; i++) {
        double ti = t + i * dt, x1 = x[0], x2 = x[1], x3 = x[2];
        double m1 = x1 + 0.5 * dt * u1, m2 = x2 + 0.5 * dt * u2;
        double k1 = x3_rate(ti, x1, x2, u1);
        double k2 = x3_rate(ti + 0.5 * dt, m1, m2, u1);
        double k3 = x3_rate(ti + 0.5 * dt, m1, m2, u1);
        double k4 = x3_rate(ti + dt, x1 + dt * u1, x2 + dt * u2, u1);
        /* x3' does not depend on x3: RK4's stages differ by their time and x1, x2 (held u:
         * x1, x2 are linear in time, which RK4 integrates exactly) */
        x[2] = x3 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        x[0] = x1 + dt * u1;
        x[1] = x2 + dt * u2;
    }
}

int main(int argc, char **argv)
{
    if (argc != 9) { fprintf(stderr, "usage: see the file's comment\n"); return 2; }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    int cycles = atoi(argv[4]);
    double stop = atof(argv[5]), h = 1e-3;
    fmi2ValueReference x_in[3], u_out[2], xd_out[3];
    parse(argv[6], x_in, 3);
    parse(argv[7], u_out, 2);
    parse(argv[8], xd_out, 3);
    char library[4096], uri[4200];
    snprintf(library, sizeof library, "%s/binaries/linux64/%s.so", dir, model);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (int cycle = 0; cycle < cycles; cycle++) {
        void *fmu = dlopen(library, RTLD_NOW | RTLD_LOCAL);
        if (!fmu) { printf("paper_host: dlopen: %s\n", dlerror()); return 1; }
        fmi2Component (*instantiate)(const char *, int, const char *, const char *,
                                     const fmi2CallbackFunctions *, int, int) =
            dlsym(fmu, "fmi2Instantiate");
        fmi2Status (*setup)(fmi2Component, int, double, double, int, double) =
            dlsym(fmu, "fmi2SetupExperiment");
        fmi2Status (*enter)(fmi2Component) = dlsym(fmu, "fmi2EnterInitializationMode");
        fmi2Status (*leave)(fmi2Component) = dlsym(fmu, "fmi2ExitInitializationMode");
        fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t,
                               const double *) = dlsym(fmu, "fmi2SetReal");
        fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *) =
            dlsym(fmu, "fmi2GetReal");
        fmi2Status (*do_step)(fmi2Component, double, double, int) = dlsym(fmu, "fmi2DoStep");
        fmi2Status (*terminate)(fmi2Component) = dlsym(fmu, "fmi2Terminate");
        void (*free_instance)(fmi2Component) = dlsym(fmu, "fmi2FreeInstance");
        if (!instantiate || !setup || !enter || !leave || !set_real || !get_real || !do_step
            || !terminate || !free_instance) die("dlsym");
        struct timespec t0, t1, t2;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        fmi2Component c = instantiate("controller", 1, guid, uri, &callbacks, 0, 0);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if (!c) die("fmi2Instantiate");
        double x[3] = {2.5, 0.5, 0.5}, u[2], xd[3], sq[3] = {0, 0, 0}, late = 0.0;
        if (setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1) die("initialisation");
        if (set_real(c, x_in, 3, x) > 1 || leave(c) > 1) die("fmi2ExitInitializationMode");
        long n = lround(stop / h), rows = 0;
        for (long k = 0; k <= n; k++) {
            double t = k * h;
            if (get_real(c, xd_out, 3, xd) > 1) die("fmi2GetReal xd");
            for (int i = 0; i < 3; i++) {
                double e = x[i] - xd[i];
                sq[i] += e * e;
                if (t >= 10.0 && fabs(e) > late) late = fabs(e);
            }
            rows++;
            if (k == n) break;
            if (set_real(c, x_in, 3, x) > 1) die("fmi2SetReal x");
            if (do_step(c, t, h, 1) > 1) die("fmi2DoStep");
            if (get_real(c, u_out, 2, u) > 1) die("fmi2GetReal u");
            plant_step(t, x, u[0], u[1], h, 4);
        }
        clock_gettime(CLOCK_MONOTONIC, &t2);
        if (terminate(c) > 1) die("fmi2Terminate");
        free_instance(c);
        if (dlclose(fmu) != 0) die("dlclose");
        printf("{\"cycle\": %d, \"rmse\": [%.17g, %.17g, %.17g], \"late_max\": %.17g, "
               "\"x\": [%.17g, %.17g, %.17g], \"instantiate_s\": %.6f, \"loop_s\": %.6f}\n",
               cycle, sqrt(sq[0] / rows), sqrt(sq[1] / rows), sqrt(sq[2] / rows), late, x[0],
               x[1], x[2], (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec),
               (t2.tv_sec - t1.tv_sec) + 1e-9 * (t2.tv_nsec - t1.tv_nsec));
        fflush(stdout);
    }
    printf("paper_host: ok\n");
    return 0;
}
