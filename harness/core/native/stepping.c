/* The stepping loop of harness/core/algorithm.py, in C (harness/core/stepping.py builds and
 * drives it).
 *
 * Once the master has seen that two iterations of its loop make the same FMI calls (fixed
 * wiring makes them the same every iteration), it hands that list of calls to run_iterations,
 * which repeats it without Python in between: the same functions, instances, value-reference
 * arrays and value buffers (the master's row and its wires' buffers), only the time of each
 * fmi2DoStep advancing, t = k h as the master computes it.  Each iteration is the reads of the
 * outputs (the first n_reads calls), the row copied out for the master to pass on, then the
 * step (the other calls).  Every call is timed, as the master times it.
 */
#include <stddef.h>
#include <string.h>
#include <time.h>

enum { CALL_GET = 0, CALL_SET = 1, CALL_STEP = 2 };

typedef int (*get_real_fn)(void *, const unsigned *, size_t, double *);
typedef int (*set_real_fn)(void *, const unsigned *, size_t, const double *);
typedef int (*do_step_fn)(void *, double, double, int);

typedef struct {               /* as harness/core/stepping.py's Call */
    int kind;                  /* CALL_* */
    void *function;            /* fmi2GetReal, fmi2SetReal or fmi2DoStep of the FMU */
    void *component;
    const unsigned *vr;        /* get and set: the value references and their values */
    size_t n;
    double *values;
    double seconds;            /* wall time inside the call, summed */
} Call;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);      /* Python's time.perf_counter on Linux */
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Iterations first .. last - 1, each row copied into rows.  Returns the rows copied; a call
 * that returns more than fmi2Warning stops the loop there, with its index and status in
 * *failed and *status (an iteration whose step failed has its row copied: its reads were
 * done, as in the master's loop). */
int run_iterations(Call *calls, int n_calls, int n_reads, long first, long last, double h,
                   const double *row, size_t row_length, double *rows, int *failed, int *status)
{
    *failed = -1;
    for (long k = first; k < last; k++) {
        double t = (double)k * h;
        double *copy = rows + (size_t)(k - first) * row_length;
        for (int i = 0; i < n_calls; i++) {
            Call *call = &calls[i];
            if (i == n_reads) memcpy(copy, row, row_length * sizeof *row);
            double start = now();
            int s;
            if (call->kind == CALL_GET)
                s = ((get_real_fn)call->function)(call->component, call->vr, call->n, call->values);
            else if (call->kind == CALL_SET)
                s = ((set_real_fn)call->function)(call->component, call->vr, call->n, call->values);
            else
                s = ((do_step_fn)call->function)(call->component, t, h, 1);
            call->seconds += now() - start;
            if (s > 1) {
                *failed = i;
                *status = s;
                return (int)(k - first) + (i >= n_reads);
            }
        }
    }
    return (int)(last - first);
}
