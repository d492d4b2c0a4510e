/* The step loop's types, shared by its two jobs: stepping (tickloop.c) and the lockstep between
 * processes (lockstep.c, StepLoop.share). Nothing outside these two files includes it. */
#ifndef TICKLOOP_H
#define TICKLOOP_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <sys/types.h>
#include <time.h>

/* fmi2SetReal/Integer/Boolean and fmi2GetReal/Integer/Boolean: the values are doubles for a Real group,
 * fmi2Integer or fmi2Boolean (both C int) for the others. */
typedef int (*values_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*do_step_fn)(void *, double, double, int);

/* The FMI types a slave's buffers hold, in this order (orchestrator/fmi/values.py EXCHANGED_KINDS). */
enum { KIND_REAL = 0, KIND_INTEGER = 1, KIND_BOOLEAN = 2, N_KINDS = 3 };

/* The failed call run() reports (exported to Python with the FMI function names, CALL_NAMES). */
enum {
    CALL_NONE = 0, CALL_SET_REAL = 1, CALL_DO_STEP = 2, CALL_GET_REAL = 3, CALL_NONFINITE = 4, CALL_PARTNER = 5,
    CALL_SET_INTEGER = 6, CALL_SET_BOOLEAN = 7, CALL_GET_INTEGER = 8, CALL_GET_BOOLEAN = 9
};

/* The most processes that can step one system (exported as MAX_PROCESSES). */
#define MAX_PROCESSES 16

/* The values of one FMI type in a slave's input (or output) doubles: one fmi2Set* (fmi2Get*) call. */
typedef struct {
    values_fn function;
    const unsigned int *refs;
    Py_ssize_t start, count; /* where the group lies in the slave's buffer */
    int kind;
    int *scratch; /* Integer and Boolean: the values in the FMU's C type */
} Group;

/* The first failure of a tick: what the loop reports, and what a process publishes to the others. */
typedef struct {
    long long tick; /* the tick the process failed at, or -1 */
    int phase;      /* 0: fmi2SetReal or fmi2DoStep, 1: fmi2GetReal or a non-finite output */
    int slave, call, status;
} Failure;

typedef struct {
    do_step_fn do_step;
    void *component;
    Group inputs[N_KINDS], outputs[N_KINDS];
    int n_input_groups, n_output_groups;
    double *input_values;
    Py_ssize_t n_inputs;
    double *output_values;
    Py_ssize_t n_outputs;
    long decimation;
    Py_ssize_t n_feeds;
    Py_ssize_t *feed_source; /* index into the packed outputs */
    Py_ssize_t *feed_input;  /* index into this slave's inputs */
    double *last_set;        /* the inputs as last passed to fmi2SetReal */
    int has_set;             /* whether last_set holds anything yet */
    Py_ssize_t output_start; /* index of its first output in the packed outputs */
    int owner;               /* the process that steps it (0 unless shared) */
    long long nanoseconds;   /* spent in its FMI calls while timing is on */
} Slave;

struct Shared; /* the memory the processes share: its layout is lockstep.c's */

typedef struct {
    PyObject_HEAD
    Slave *slaves;
    Py_ssize_t n_slaves;
    double *outputs; /* all slaves' outputs side by side (FixedStepAlgorithm.outputs) */
    Py_ssize_t n_outputs;
    long max_decimation;
    Py_ssize_t ticks_done; /* of the last run() call, also when it raised */
    const volatile char *stop; /* set (by a signal handler) to end run() after the current tick */
    PyObject *keep_alive; /* the Python objects that own the memory and libraries pointed to */
    int timing;           /* whether run() adds up each slave's time in its FMI calls */
    struct Shared *shared; /* NULL: this process steps every slave */
    int me, n_processes;
    pid_t partners[MAX_PROCESSES]; /* process 0: the others' ids, to notice one ending */
    pid_t parent;                  /* another process: process 0's id */
    int partner_status;            /* the wait status of a partner found ended */
} StepLoop;

/* A ctypes address (a Python int) as a pointer; None is NULL. */
static inline void *pointer_of(PyObject *object) {
    if (object == Py_None) return NULL;
    return PyLong_AsVoidPtr(object);
}

static inline long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* lockstep.c: the exchange after every tick of a shared loop, and what sets it up. */

/* Publish this process's outputs and failure of tick k, wait for the others, take in their outputs.
 * Returns 0 to go on; 1 when a process failed at tick k (*failure is then the one to report) or the stop
 * flag ends the run after it (*stop set); -1 when a partner ended; -2 when a signal handler raised while
 * process 0 waited (the exception is set). */
int lockstep_exchange(StepLoop *self, long long k, Failure *failure, int *stop);

/* StepLoop.share(address, size, me, n_processes, owners, partner_ids, parent_id). */
PyObject *lockstep_share(StepLoop *self, PyObject *args);

/* The module functions for the shared memory: shared_size, init_shared, abort_shared. */
extern PyMethodDef lockstep_functions[];

#endif
