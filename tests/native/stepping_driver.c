/* The masters' loop in C (harness/core/native/stepping.c) under AddressSanitizer and UBSan.
 *
 * Built and run by tests/native/sanitizer_checks.py.  The loop's own source is included, so
 * the Call it is driven with is the one it defines.  Fake FMI functions stand in for two
 * FMUs, as the paper's loop wires them: the reads of both FMUs' outputs into the master's
 * row, then each FMU's inputs set from the row and its step.  They record every call, fill
 * what they are given to its last element and can fail at a chosen call.  Every buffer is
 * allocated at its exact size (the rows too: exactly last - first of them), so a write or a
 * read one element too far is an AddressSanitizer report.
 *
 * It prints the Call's layout (the test compares it with harness/core/stepping.py's ctypes
 * Call) and exits 0 when every check holds; a check that fails prints it and exits 1.
 */
#include "stepping.c"

#include <stdio.h>
#include <stdlib.h>

#define CHECK(condition)                                                                   \
    do {                                                                                   \
        if (!(condition)) {                                                                \
            fprintf(stderr, "stepping_driver.c:%d: %s: check failed: %s\n", __LINE__,       \
                    scenario, #condition);                                                 \
            exit(1);                                                                       \
        }                                                                                  \
    } while (0)

static const char *scenario = "layout";

/* ---- two fake FMUs ---- */
enum { N_A_OUT = 3, N_B_OUT = 2, ROW = N_A_OUT + N_B_OUT };    /* A: the plant, B: the controller */

typedef struct {
    int id;
    long steps;                 /* fmi2DoStep calls that returned below fmi2Discard */
    size_t n_inputs;
    double *inputs;             /* n_inputs, set by fmi2SetReal */
    double last_t, last_h;
    int last_flag;
} Fake;

typedef struct {                /* one recorded call */
    int fmu, kind;
    double t;
} Record;

static Record *records;         /* capacity records_capacity, exactly */
static size_t n_records, records_capacity;
static long call_number;        /* calls made in this scenario */
static long fail_at = -1;       /* the call_number that fails */
static int fail_status;         /* its status */
static long warn_every;         /* every so many calls return fmi2Warning (0: none) */

static int outcome(Fake *fmu, int kind, double t)
{
    if (n_records < records_capacity) records[n_records] = (Record){fmu->id, kind, t};
    n_records++;
    long number = call_number++;
    if (number == fail_at) return fail_status;
    return warn_every && number % warn_every == 0;        /* 1: fmi2Warning */
}

/* The value an output has: the FMU, which output, how many steps it has made. */
static double output_value(const Fake *fmu, unsigned vr) { return fmu->id * 1000.0 + vr * 100.0 + fmu->steps; }

static int fake_get(void *component, const unsigned *vr, size_t n, double *values)
{
    Fake *fmu = component;
    for (size_t i = 0; i < n; i++) values[i] = output_value(fmu, vr[i]);
    return outcome(fmu, CALL_GET, -1);
}

static int fake_set(void *component, const unsigned *vr, size_t n, const double *values)
{
    Fake *fmu = component;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= fmu->n_inputs) return 3;     /* fmi2Error: the test's wiring is wrong */
        fmu->inputs[vr[i]] = values[i];
    }
    return outcome(fmu, CALL_SET, -1);
}

static int fake_step(void *component, double t, double h, int flag)
{
    Fake *fmu = component;
    fmu->last_t = t, fmu->last_h = h, fmu->last_flag = flag;
    int status = outcome(fmu, CALL_STEP, t);
    if (status < 2) fmu->steps++;
    return status;
}

static void *exact(size_t count, size_t size)
{
    void *p = malloc(count && size ? count * size : 1);
    if (!p) { fprintf(stderr, "out of memory\n"); exit(1); }
    return p;
}

/* ---- one scenario: iterations first .. last - 1 of the paper's loop ---- */
typedef struct {
    int done, failed, status;
    Fake a, b;                  /* their inputs freed: */
    double a_inputs[N_B_OUT], b_inputs[N_A_OUT];       /* the last values set */
} Result;

static Result run(long first, long last, double h)
{
    Result r = {0};
    Fake *a = &r.a, *b = &r.b;
    *a = (Fake){.id = 1, .n_inputs = N_B_OUT, .inputs = exact(N_B_OUT, sizeof(double))};
    *b = (Fake){.id = 2, .n_inputs = N_A_OUT, .inputs = exact(N_A_OUT, sizeof(double))};
    unsigned *a_out = exact(N_A_OUT, sizeof *a_out), *b_out = exact(N_B_OUT, sizeof *b_out);
    unsigned *a_in = exact(N_B_OUT, sizeof *a_in), *b_in = exact(N_A_OUT, sizeof *b_in);
    for (unsigned i = 0; i < N_A_OUT; i++) a_out[i] = i, b_in[i] = i;
    for (unsigned i = 0; i < N_B_OUT; i++) b_out[i] = i, a_in[i] = i;
    double *row = exact(ROW, sizeof *row);
    for (size_t i = 0; i < ROW; i++) row[i] = 0;
    size_t n_rows = (size_t)(last - first);
    double *rows = exact(n_rows * ROW, sizeof *rows);
    for (size_t i = 0; i < n_rows * ROW; i++) rows[i] = -1;

    /* as the master records them: reads of A and B into the row, then B's set and step
     * (Gauss-Seidel: B sees A's new outputs), then A's set from B's outputs and step */
    Call *calls = exact(6, sizeof *calls);
    calls[0] = (Call){CALL_GET, (void *)fake_get, a, a_out, N_A_OUT, row, 0};
    calls[1] = (Call){CALL_GET, (void *)fake_get, b, b_out, N_B_OUT, row + N_A_OUT, 0};
    calls[2] = (Call){CALL_SET, (void *)fake_set, b, b_in, N_A_OUT, row, 0};
    calls[3] = (Call){CALL_STEP, (void *)fake_step, b, NULL, 0, NULL, 0};
    calls[4] = (Call){CALL_SET, (void *)fake_set, a, a_in, N_B_OUT, row + N_A_OUT, 0};
    calls[5] = (Call){CALL_STEP, (void *)fake_step, a, NULL, 0, NULL, 0};
    records_capacity = n_rows * 6;
    records = exact(records_capacity, sizeof *records);
    n_records = 0, call_number = 0;

    r.failed = 1234, r.status = -5;
    r.done = run_iterations(calls, 6, 2, first, last, h, row, ROW, rows, &r.failed, &r.status);

    /* whatever happened: the calls were made in order, each step at t = k h */
    CHECK(n_records <= records_capacity);
    for (size_t i = 0; i < n_records; i++) {
        static const int fmu[] = {1, 2, 2, 2, 1, 1}, kind[] = {CALL_GET, CALL_GET, CALL_SET,
                                                               CALL_STEP, CALL_SET, CALL_STEP};
        CHECK(records[i].fmu == fmu[i % 6] && records[i].kind == kind[i % 6]);
        if (kind[i % 6] == CALL_STEP) CHECK(records[i].t == (double)(first + (long)(i / 6)) * h);
    }
    /* each copied row is what the reads of its iteration left: A and B after j steps */
    for (int j = 0; j < r.done; j++)
        for (unsigned i = 0; i < ROW; i++) {
            const Fake *fmu = i < N_A_OUT ? a : b;
            unsigned vr = i < N_A_OUT ? i : i - N_A_OUT;
            CHECK(rows[(size_t)j * ROW + i] == fmu->id * 1000.0 + vr * 100.0 + j);
        }
    for (size_t j = (size_t)r.done; j < n_rows; j++)        /* and no other row written */
        for (unsigned i = 0; i < ROW; i++) CHECK(rows[j * ROW + i] == -1);
    if (b->steps) CHECK(b->last_h == h && b->last_flag == 1);
    /* the timing: every call's seconds summed, none negative */
    double seconds = 0;
    for (int i = 0; i < 6; i++) {
        CHECK(calls[i].seconds >= 0);
        seconds += calls[i].seconds;
    }
    CHECK(n_records == 0 || seconds > 0);
    memcpy(r.a_inputs, a->inputs, sizeof r.a_inputs);
    memcpy(r.b_inputs, b->inputs, sizeof r.b_inputs);
    free(a->inputs), free(b->inputs);
    a->inputs = b->inputs = NULL;
    free(a_out), free(b_out), free(a_in), free(b_in);
    free(row), free(rows), free(calls), free(records);
    return r;
}

int main(void)
{
    printf("sizeof %zu kind %zu function %zu component %zu vr %zu n %zu values %zu seconds %zu\n",
           sizeof(Call), offsetof(Call, kind), offsetof(Call, function),
           offsetof(Call, component), offsetof(Call, vr), offsetof(Call, n),
           offsetof(Call, values), offsetof(Call, seconds));
    Result r;

    scenario = "no failure";                 /* a chunk of the master's size, from k = 3 */
    r = run(3, 131, 0.5);
    CHECK(r.done == 128 && r.failed == -1 && r.status == -5);
    CHECK(r.a.steps == 128 && r.b.steps == 128 && r.a.last_t == 130 * 0.5);
    CHECK(r.a_inputs[0] == 2000 + 128 - 1 && r.b_inputs[2] == 1200 + 128 - 1);

    scenario = "warnings do not stop it";
    warn_every = 3;
    r = run(0, 50, 1e-3);
    CHECK(r.done == 50 && r.failed == -1 && r.a.steps == 50);
    warn_every = 0;

    scenario = "a read fails";               /* iteration 3's read of B: its row is not copied */
    fail_at = 3 * 6 + 1, fail_status = 3;
    r = run(10, 20, 0.25);
    CHECK(r.done == 3 && r.failed == 1 && r.status == 3 && r.b.steps == 3 && r.a.steps == 3);

    scenario = "a step fails";               /* iteration 4's step of B: its row was copied */
    fail_at = 4 * 6 + 3, fail_status = 4;
    r = run(0, 10, 0.25);
    CHECK(r.done == 5 && r.failed == 3 && r.status == 4 && r.b.steps == 4 && r.a.steps == 4);

    scenario = "the last call fails";        /* iteration 2's step of A */
    fail_at = 2 * 6 + 5, fail_status = 2;
    r = run(7, 9, 0.1);
    CHECK(r.done == 2 && r.failed == -1);    /* only 2 iterations here: it is never reached */
    r = run(7, 10, 0.1);
    CHECK(r.done == 3 && r.failed == 5 && r.status == 2 && r.a.steps == 2 && r.b.steps == 3);

    scenario = "a set after a step fails";
    fail_at = 6 + 4, fail_status = 5;        /* fmi2Pending: above fmi2Warning, it stops too */
    r = run(0, 4, 0.5);
    CHECK(r.done == 2 && r.failed == 4 && r.status == 5 && r.b.steps == 2 && r.a.steps == 1);

    scenario = "the very first call fails";
    fail_at = 0, fail_status = 3;
    r = run(5, 6, 0.5);
    CHECK(r.done == 0 && r.failed == 0 && r.status == 3 && r.a.steps == 0);
    fail_at = -1;

    scenario = "no iterations";
    r = run(4, 4, 0.5);
    CHECK(r.done == 0 && r.failed == -1 && n_records == 0);

    printf("stepping_driver: all checks passed\n");
    return 0;
}
