/* The master's step loop and CSV formatting in C (the Python loop in algorithm.py is the reference).
 *
 * StepLoop makes, tick by tick, the FMI calls of FixedStepAlgorithm's compiled Python function:
 * at base tick k every slave due (k % decimation == 0) gets its connected inputs copied from the
 * output buffers, fmi2SetReal, then fmi2DoStep(t_k, t_{k+n} - t_k); then every due slave's outputs
 * are read with fmi2GetReal and checked for NaN/infinity. A slave's values are doubles in one buffer
 * per direction, in groups by FMI type (Real, Integer, Boolean; slave.py's ValueGroup): an Integer or
 * Boolean group is converted to C ints and passed with fmi2SetInteger/fmi2SetBoolean, read back with
 * fmi2GetInteger/fmi2GetBoolean. One difference: a group's fmi2Set* is left out
 * when every value of the group is bit for bit what it was last given (an input holds its value
 * until it is set again, FMI 2.0 section 4.2.1), e.g. a 200 Hz slave fed by a 50 Hz controller. It calls the FMUs' fmi2 functions
 * through the pointers the shared libraries export (the FMI C interface, nothing bypassed) and holds
 * the GIL throughout, as ctypes.PyDLL calls do: pythonfmu FMUs run Python code inside every call.
 *
 * Shared stepping (StepLoop.share, orchestrator/process_split.py): the slaves are split among
 * processes forked after initialisation, each stepping its own with this same loop. After its gets
 * at tick k a process copies its slaves' outputs into a shared buffer (one per parity of k) and
 * publishes k + 1; once every process has published it, each copies the others' outputs in and goes
 * on. All inputs of tick k come from the outputs of tick k - 1, as in one process, so every FMU gets
 * the same calls with the same doubles. A failure is published with the tick: every process stops
 * at that tick, and all report the failure the single-process loop would (the first by phase and
 * slave order). Process 0 (the master's) publishes the stop flag, so all stop after the same tick.
 *
 * format_rows turns a block of doubles into CSV lines with the text Python's repr() gives each float,
 * so results.csv stays byte-identical: shortest_double.h's Schubfach where the compiler has 128-bit
 * integers, else PyOS_double_to_string with 'r' as float.__repr__ does (format_rows_reference always).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <errno.h>
#include <sched.h>
#include <stdint.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "shortest_double.h"

/* fmi2SetReal/Integer/Boolean and fmi2GetReal/Integer/Boolean: the values are doubles for a Real group,
 * fmi2Integer or fmi2Boolean (both C int) for the others. */
typedef int (*values_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*do_step_fn)(void *, double, double, int);

/* The FMI types a slave's buffers hold, in this order (orchestrator/fmi_values.py EXCHANGED_KINDS). */
enum { KIND_REAL = 0, KIND_INTEGER = 1, KIND_BOOLEAN = 2, N_KINDS = 3 };

/* The failed call run() reports (exported to Python with the FMI function names, CALL_NAMES). */
enum {
    CALL_NONE = 0, CALL_SET_REAL = 1, CALL_DO_STEP = 2, CALL_GET_REAL = 3, CALL_NONFINITE = 4, CALL_PARTNER = 5,
    CALL_SET_INTEGER = 6, CALL_SET_BOOLEAN = 7, CALL_GET_INTEGER = 8, CALL_GET_BOOLEAN = 9
};
static const int set_call[N_KINDS] = {CALL_SET_REAL, CALL_SET_INTEGER, CALL_SET_BOOLEAN};
static const int get_call[N_KINDS] = {CALL_GET_REAL, CALL_GET_INTEGER, CALL_GET_BOOLEAN};

/* The values of one FMI type in a slave's input (or output) doubles: one fmi2Set* (fmi2Get*) call. */
typedef struct {
    values_fn function;
    const unsigned int *refs;
    Py_ssize_t start, count; /* where the group lies in the slave's buffer */
    int kind;
    int *scratch; /* Integer and Boolean: the values in the FMU's C type */
} Group;

/* -- shared stepping ---------------------------------------------------------------------------- */
#define MAX_PROCESSES 16
/* Busy-wait this long for a partner, then yield the processor between looks: a process waiting on the
 * same core as the one it waits for must not hold the core for long. */
#define SPIN_NANOSECONDS 50000

typedef struct {
    long long tick; /* the tick the process failed at, or -1 */
    int phase;      /* 0: fmi2SetReal or fmi2DoStep, 1: fmi2GetReal or a non-finite output */
    int slave, call, status;
} Failure;

typedef struct {
    volatile long long value;
    char pad[56]; /* one cache line per process: no false sharing between the counters */
} Counter;

typedef struct {
    Counter published[MAX_PROCESSES]; /* per process: the ticks done, counted from tick 0 (k + 1 after tick k) */
    volatile long long stop_after;    /* written by process 0: every process stops after this tick (-1: none) */
    volatile int aborted;             /* set by process 0 when a process ended: the others stop waiting */
    Failure failure[MAX_PROCESSES];
    double outputs[];                 /* 2 x n_outputs: the packed outputs after even and after odd ticks */
} Shared;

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
    Shared *shared;       /* NULL: this process steps every slave */
    int me, n_processes;
    pid_t partners[MAX_PROCESSES]; /* process 0: the others' ids, to notice one ending */
    pid_t parent;                  /* another process: process 0's id */
    int partner_status;            /* the wait status of a partner found ended */
} StepLoop;

static void *pointer_of(PyObject *object) {
    if (object == Py_None) return NULL;
    return PyLong_AsVoidPtr(object);
}

static void StepLoop_dealloc(StepLoop *self) {
    if (self->slaves) {
        for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
            PyMem_Free(self->slaves[i].feed_source);
            PyMem_Free(self->slaves[i].feed_input);
            PyMem_Free(self->slaves[i].last_set);
            for (int g = 0; g < N_KINDS; g++) {
                PyMem_Free(self->slaves[i].inputs[g].scratch);
                PyMem_Free(self->slaves[i].outputs[g].scratch);
            }
        }
        PyMem_Free(self->slaves);
    }
    Py_XDECREF(self->keep_alive);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* The groups of one direction from a sequence of (function, refs, start, count, kind); they must lie
 * inside the n values of the buffer, one group per kind at most. Returns the number of groups or -1. */
static int read_groups(PyObject *sequence, Group *groups, Py_ssize_t n) {
    PyObject *list = PySequence_Fast(sequence, "groups must be a sequence");
    if (!list) return -1;
    const Py_ssize_t count = PySequence_Fast_GET_SIZE(list);
    if (count > N_KINDS) {
        Py_DECREF(list);
        PyErr_SetString(PyExc_ValueError, "a slave has at most one group per FMI type each way");
        return -1;
    }
    for (Py_ssize_t g = 0; g < count; g++) {
        PyObject *function, *refs;
        Group *group = &groups[g];
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(list, g), "OOnni;a group is (function, refs, start, count, kind)",
                              &function, &refs, &group->start, &group->count, &group->kind)) {
            Py_DECREF(list);
            return -1;
        }
        group->function = (values_fn)pointer_of(function);
        group->refs = pointer_of(refs);
        if (PyErr_Occurred()) {
            Py_DECREF(list);
            return -1;
        }
        if (!group->function || !group->refs || group->kind < 0 || group->kind >= N_KINDS || group->count < 1 ||
            group->start < 0 || group->start + group->count > n) {
            Py_DECREF(list);
            PyErr_SetString(PyExc_ValueError, "a group needs its function and refs, a kind, and to lie in its buffer");
            return -1;
        }
        if (group->kind != KIND_REAL) {
            group->scratch = PyMem_Calloc((size_t)group->count, sizeof(int));
            if (!group->scratch) {
                Py_DECREF(list);
                PyErr_NoMemory();
                return -1;
            }
        }
    }
    Py_DECREF(list);
    return (int)count;
}

/* One slave from (do_step, component, input_values, n_inputs, output_values, n_outputs, decimation, feeds,
 * input_groups, output_groups); feeds: a sequence of (packed output index, input index) pairs; groups: see
 * read_groups. Pointers are Python ints (ctypes addresses). */
static int read_slave(PyObject *spec, Slave *slave, Py_ssize_t n_outputs) {
    PyObject *do_step, *component, *input_values, *output_values, *feeds, *input_groups, *output_groups;
    Py_ssize_t n_in, n_out;
    long decimation;
    if (!PyArg_ParseTuple(spec, "OOOnOnlOOO;a slave is a 10-tuple", &do_step, &component, &input_values, &n_in,
                          &output_values, &n_out, &decimation, &feeds, &input_groups, &output_groups))
        return -1;
    if (decimation < 1) {
        PyErr_SetString(PyExc_ValueError, "decimation must be at least 1");
        return -1;
    }
    slave->do_step = (do_step_fn)pointer_of(do_step);
    slave->component = pointer_of(component);
    slave->input_values = pointer_of(input_values);
    slave->output_values = pointer_of(output_values);
    if (PyErr_Occurred()) return -1;
    if (!slave->do_step) {
        PyErr_SetString(PyExc_ValueError, "a slave needs its fmi2DoStep");
        return -1;
    }
    if (n_in < 0 || n_out < 0 || (n_in && !slave->input_values) || (n_out && !slave->output_values)) {
        PyErr_SetString(PyExc_ValueError, "a slave's buffers are missing");
        return -1;
    }
    if ((slave->n_input_groups = read_groups(input_groups, slave->inputs, n_in)) < 0) return -1;
    if ((slave->n_output_groups = read_groups(output_groups, slave->outputs, n_out)) < 0) return -1;
    slave->n_inputs = n_in;
    slave->n_outputs = n_out;
    slave->decimation = decimation;
    PyObject *pairs = PySequence_Fast(feeds, "feeds must be a sequence of pairs");
    if (!pairs) return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(pairs);
    slave->n_feeds = n;
    slave->feed_source = PyMem_Calloc(n ? n : 1, sizeof(Py_ssize_t));
    slave->feed_input = PyMem_Calloc(n ? n : 1, sizeof(Py_ssize_t));
    slave->last_set = PyMem_Calloc(n_in ? n_in : 1, sizeof(double));
    slave->has_set = 0;
    if (!slave->feed_source || !slave->feed_input || !slave->last_set) {
        Py_DECREF(pairs);
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t j = 0; j < n; j++) {
        Py_ssize_t source, input;
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(pairs, j), "nn;a feed is (output index, input index)",
                              &source, &input)) {
            Py_DECREF(pairs);
            return -1;
        }
        if (source < 0 || source >= n_outputs || input < 0 || input >= n_in) {
            Py_DECREF(pairs);
            PyErr_SetString(PyExc_IndexError, "a feed's index is out of range");
            return -1;
        }
        slave->feed_source[j] = source;
        slave->feed_input[j] = input;
    }
    Py_DECREF(pairs);
    return 0;
}

/* StepLoop(slaves, outputs_address, n_outputs, stop_address, keep_alive) */
static int StepLoop_init(StepLoop *self, PyObject *args, PyObject *kwargs) {
    PyObject *specs, *outputs, *stop, *keep_alive;
    Py_ssize_t n_outputs;
    if (!PyArg_ParseTuple(args, "OOnOO", &specs, &outputs, &n_outputs, &stop, &keep_alive)) return -1;
    PyObject *list = PySequence_Fast(specs, "slaves must be a sequence");
    if (!list) return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(list);
    self->slaves = PyMem_Calloc(n ? n : 1, sizeof(Slave));
    if (!self->slaves) {
        Py_DECREF(list);
        PyErr_NoMemory();
        return -1;
    }
    self->n_slaves = n;
    self->max_decimation = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (read_slave(PySequence_Fast_GET_ITEM(list, i), &self->slaves[i], n_outputs) < 0) {
            Py_DECREF(list);
            return -1;
        }
        if (self->slaves[i].decimation > self->max_decimation) self->max_decimation = self->slaves[i].decimation;
    }
    Py_DECREF(list);
    self->outputs = pointer_of(outputs);
    self->stop = pointer_of(stop);
    if (PyErr_Occurred()) return -1;
    if (!self->stop) {
        PyErr_SetString(PyExc_ValueError, "the stop flag's address is needed");
        return -1;
    }
    self->n_outputs = n_outputs;
    for (Py_ssize_t i = 0; i < n; i++) {
        Slave *s = &self->slaves[i];
        s->output_start = s->n_outputs ? s->output_values - self->outputs : 0;
        if (s->n_outputs && (!self->outputs || s->output_start < 0 || s->output_start + s->n_outputs > n_outputs)) {
            PyErr_SetString(PyExc_ValueError, "a slave's outputs must lie inside the packed outputs");
            return -1;
        }
    }
    Py_INCREF(keep_alive);
    Py_XSETREF(self->keep_alive, keep_alive);
    return 0;
}

/* Whether the inputs are bit for bit those last passed on (then fmi2SetReal would change nothing). */
static int same_bits(const double *values, const double *last, Py_ssize_t n) {
    return memcmp(values, last, (size_t)n * sizeof(double)) == 0;
}

static int finite_values(const double *values, Py_ssize_t n) {
    for (Py_ssize_t i = 0; i < n; i++)
        if (!isfinite(values[i])) return 0;
    return 1;
}

static long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static inline void cpu_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

/* Whether a partner process has ended, or the run was aborted. Process 0 reaps an ended partner, keeps
 * its wait status and tells the others (a partner it cannot wait for any more counts as ended). */
static int partner_ended(StepLoop *self) {
    if (__atomic_load_n(&self->shared->aborted, __ATOMIC_ACQUIRE)) return 1;
    if (self->me != 0) return getppid() != self->parent;
    for (int q = 1; q < self->n_processes; q++) {
        int status = -1;
        const pid_t reaped = waitpid(self->partners[q], &status, WNOHANG);
        if (reaped == self->partners[q] || (reaped < 0 && errno == ECHILD)) {
            self->partner_status = reaped < 0 ? -1 : status;
            __atomic_store_n(&self->shared->aborted, 1, __ATOMIC_RELEASE);
            return 1;
        }
    }
    return 0;
}

/* Publish this process's outputs and failure of tick k, wait for every other process to publish it,
 * then take in their outputs. Returns 0 to go on; 1 when a process failed at tick k (*failure is then the
 * one to report) or the stop flag ends the run after it (*stop set); -1 when a partner ended; -2 when a
 * signal handler raised while process 0 waited (the others are told to stop; the exception is set). */
static int exchange_tick(StepLoop *self, long long k, Failure *failure, int *stop) {
    Shared *sh = self->shared;
    double *published = sh->outputs + (k & 1) * self->n_outputs;
    for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
        Slave *s = &self->slaves[i];
        if (s->owner == self->me && s->n_outputs)
            memcpy(published + s->output_start, self->outputs + s->output_start, (size_t)s->n_outputs * sizeof(double));
    }
    sh->failure[self->me] = *failure;
    if (self->me == 0 && *self->stop) sh->stop_after = k;
    __atomic_store_n(&sh->published[self->me].value, k + 1, __ATOMIC_RELEASE);
    long long spin_until = 0;
    for (int q = 0; q < self->n_processes; q++) {
        unsigned long looks = 0;
        while (q != self->me && __atomic_load_n(&sh->published[q].value, __ATOMIC_ACQUIRE) < k + 1) {
            if (++looks % 64) {
                cpu_relax();
                continue;
            }
            if (!spin_until) spin_until = now_ns() + SPIN_NANOSECONDS;
            if (now_ns() < spin_until) continue;
            sched_yield();
            if (looks % (64 * 1024)) continue;
            /* Process 0 runs the master's signal handlers here: Ctrl-C sets the stop flag, and a second one
             * raises KeyboardInterrupt, which must end a wait for a partner stuck in an FMU. */
            if (self->me == 0 && PyErr_CheckSignals() < 0) {
                __atomic_store_n(&sh->aborted, 1, __ATOMIC_RELEASE);
                return -2;
            }
            if (partner_ended(self)) return -1;
        }
    }
    int any = 0;
    for (int q = 0; q < self->n_processes; q++) {
        const Failure *f = &sh->failure[q];
        if (f->tick == k && (!any || f->phase < failure->phase || (f->phase == failure->phase && f->slave < failure->slave))) {
            *failure = *f;
            any = 1;
        }
    }
    if (any) return 1;
    for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
        Slave *s = &self->slaves[i];
        if (s->owner != self->me && s->n_outputs)
            memcpy(self->outputs + s->output_start, published + s->output_start, (size_t)s->n_outputs * sizeof(double));
    }
    *stop = sh->stop_after == k;
    return *stop;
}

/* One FMI call of slave s, timed when timing is on. */
#define TIMED(self, s, call)                                   \
    ((self)->timing ? timed_call_begin(&(s)->nanoseconds) : 0, \
     status = (call),                                          \
     (self)->timing ? timed_call_end(&(s)->nanoseconds) : 0, status)

static inline int timed_call_begin(long long *total) {
    *total -= now_ns();
    return 0;
}

static inline int timed_call_end(long long *total) {
    *total += now_ns();
    return 0;
}

/* run(first_tick, ticks, times, rows) -> (ticks done, failed slave, failed call, status).
 *
 * times[j] is the time of tick first_tick + j, for j = 0 .. ticks + max_decimation; after tick j,
 * row j of rows (a C-contiguous double buffer of at least ticks rows of 1 + n_outputs values, or
 * None) gets the time times[j + 1] and all outputs. On the first FMI status above fmi2Warning or
 * non-finite output the loop stops: "ticks done" counts the ticks completed before it. It also
 * stops after any tick at whose end the stop flag is set. Shared, it steps only this process's
 * slaves and exchanges outputs after every tick (exchange_tick); failed call CALL_PARTNER (failed
 * slave -1, status the wait status, or -1 if unknown) says that another process ended. */
static PyObject *StepLoop_run(StepLoop *self, PyObject *args) {
    long long first_tick;
    Py_ssize_t ticks;
    Py_buffer times, rows;
    PyObject *rows_object;
    if (!PyArg_ParseTuple(args, "Lny*O", &first_tick, &ticks, &times, &rows_object)) return NULL;
    const Py_ssize_t width = 1 + self->n_outputs;
    double *row = NULL;
    rows.buf = NULL;
    if (ticks < 0 || times.len < (Py_ssize_t)((ticks + self->max_decimation + 1) * sizeof(double))) {
        PyBuffer_Release(&times);
        PyErr_SetString(PyExc_ValueError, "times must hold ticks + max decimation + 1 values");
        return NULL;
    }
    if (rows_object != Py_None) {
        if (PyObject_GetBuffer(rows_object, &rows, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) {
            PyBuffer_Release(&times);
            return NULL;
        }
        if (rows.len < (Py_ssize_t)(ticks * width * sizeof(double))) {
            PyBuffer_Release(&times);
            PyBuffer_Release(&rows);
            PyErr_SetString(PyExc_ValueError, "rows must hold ticks rows of 1 + outputs values");
            return NULL;
        }
        row = rows.buf;
    }
    const double *time = times.buf;
    const int me = self->me;
    Py_ssize_t done = 0;
    int status = 0;
    Failure failure = {-1, 0, -1, CALL_NONE, 0};
    for (; done < ticks; done++) {
        const long long k = first_tick + done;
        const double t = time[done];
        for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
            Slave *s = &self->slaves[i];
            if (k % s->decimation || s->owner != me) continue;
            for (Py_ssize_t j = 0; j < s->n_feeds; j++) s->input_values[s->feed_input[j]] = self->outputs[s->feed_source[j]];
            for (int g = 0; g < s->n_input_groups; g++) {
                Group *group = &s->inputs[g];
                const double *values = s->input_values + group->start;
                if (s->has_set && same_bits(values, s->last_set + group->start, group->count)) continue;
                void *passed = (void *)values;
                if (group->kind != KIND_REAL) {
                    for (Py_ssize_t j = 0; j < group->count; j++)
                        group->scratch[j] = group->kind == KIND_INTEGER ? (int)values[j] : values[j] != 0.0;
                    passed = group->scratch;
                }
                if (TIMED(self, s, group->function(s->component, group->refs, (size_t)group->count, passed)) > 1) {
                    failure = (Failure){k, 0, (int)i, set_call[group->kind], status};
                    s->has_set = 0; /* not all of last_set was given */
                    goto tick_end;
                }
                memcpy(s->last_set + group->start, values, (size_t)group->count * sizeof(double));
            }
            s->has_set = 1;
            if (TIMED(self, s, s->do_step(s->component, t, time[done + s->decimation] - t, 1)) > 1) {
                failure = (Failure){k, 0, (int)i, CALL_DO_STEP, status};
                goto tick_end;
            }
        }
        for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
            Slave *s = &self->slaves[i];
            if (k % s->decimation || !s->n_outputs || s->owner != me) continue;
            for (int g = 0; g < s->n_output_groups; g++) {
                Group *group = &s->outputs[g];
                double *values = s->output_values + group->start;
                void *into = group->kind == KIND_REAL ? (void *)values : (void *)group->scratch;
                if (TIMED(self, s, group->function(s->component, group->refs, (size_t)group->count, into)) > 1) {
                    failure = (Failure){k, 1, (int)i, get_call[group->kind], status};
                    goto tick_end;
                }
                if (group->kind == KIND_INTEGER)
                    for (Py_ssize_t j = 0; j < group->count; j++) values[j] = (double)group->scratch[j];
                else if (group->kind == KIND_BOOLEAN)
                    for (Py_ssize_t j = 0; j < group->count; j++) values[j] = group->scratch[j] ? 1.0 : 0.0;
            }
            if (!finite_values(s->output_values, s->n_outputs)) {
                failure = (Failure){k, 1, (int)i, CALL_NONFINITE, 0};
                goto tick_end;
            }
        }
    tick_end:;
        int stop = 0;
        if (self->shared) {
            const int outcome = exchange_tick(self, k, &failure, &stop);
            if (outcome == -2) break; /* the signal handler's exception is returned below */
            if (outcome < 0) {
                failure = (Failure){k, 0, -1, CALL_PARTNER, self->partner_status};
                break;
            }
        } else {
            stop = *self->stop != 0;
        }
        if (failure.tick == k) break;
        if (row) {
            row[0] = time[done + 1];
            if (self->n_outputs) memcpy(row + 1, self->outputs, (size_t)self->n_outputs * sizeof(double));
            row += width;
        }
        if (stop) {
            done++;
            break;
        }
    }
    self->ticks_done = done;
    PyBuffer_Release(&times);
    if (rows.buf) PyBuffer_Release(&rows);
    if (PyErr_Occurred()) return NULL; /* an FMU's Python code left an exception set */
    return Py_BuildValue("(nnii)", done, failure.tick >= 0 ? (Py_ssize_t)failure.slave : (Py_ssize_t)-1,
                         failure.call, failure.status);
}

/* share(address, size, me, n_processes, owners, partner_ids, parent_id): step only this process's slaves
 * (owners[i] is the process of slave i) in lockstep with the others through the shared memory at address
 * (of at least shared_size(n_outputs) bytes, prepared by init_shared). */
static PyObject *StepLoop_share(StepLoop *self, PyObject *args) {
    PyObject *address, *owners, *partner_ids;
    Py_ssize_t size;
    int me, n_processes;
    long parent;
    if (!PyArg_ParseTuple(args, "OniiOOl", &address, &size, &me, &n_processes, &owners, &partner_ids, &parent))
        return NULL;
    if (n_processes < 2 || n_processes > MAX_PROCESSES || me < 0 || me >= n_processes) {
        PyErr_Format(PyExc_ValueError, "processes must be 2 to %d, and this one among them", MAX_PROCESSES);
        return NULL;
    }
    if (size < (Py_ssize_t)(sizeof(Shared) + 2 * self->n_outputs * sizeof(double))) {
        PyErr_SetString(PyExc_ValueError, "the shared memory is too small");
        return NULL;
    }
    PyObject *owner_list = PySequence_Fast(owners, "owners must be a sequence");
    if (!owner_list) return NULL;
    PyObject *pid_list = PySequence_Fast(partner_ids, "partner ids must be a sequence");
    if (!pid_list) {
        Py_DECREF(owner_list);
        return NULL;
    }
    int ok = PySequence_Fast_GET_SIZE(owner_list) == self->n_slaves &&
             PySequence_Fast_GET_SIZE(pid_list) == (me == 0 ? n_processes - 1 : 0);
    for (Py_ssize_t i = 0; ok && i < self->n_slaves; i++) {
        long owner = PyLong_AsLong(PySequence_Fast_GET_ITEM(owner_list, i));
        ok = owner >= 0 && owner < n_processes;
        self->slaves[i].owner = (int)owner;
    }
    memset(self->partners, 0, sizeof(self->partners));
    for (Py_ssize_t q = 0; ok && q < PySequence_Fast_GET_SIZE(pid_list); q++)
        self->partners[q + 1] = (pid_t)PyLong_AsLong(PySequence_Fast_GET_ITEM(pid_list, q));
    Py_DECREF(owner_list);
    Py_DECREF(pid_list);
    if (PyErr_Occurred()) return NULL;
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "one owner per slave, each a process index, and process 0 needs the other processes' ids");
        return NULL;
    }
    self->shared = pointer_of(address);
    if (PyErr_Occurred()) return NULL;
    self->me = me;
    self->n_processes = n_processes;
    self->parent = (pid_t)parent;
    self->partner_status = -1;
    Py_RETURN_NONE;
}

/* timing(on) -> the seconds each slave spent in its FMI calls since timing was last switched on. */
static PyObject *StepLoop_timing(StepLoop *self, PyObject *args) {
    int on;
    if (!PyArg_ParseTuple(args, "p", &on)) return NULL;
    PyObject *seconds = PyList_New(self->n_slaves);
    if (!seconds) return NULL;
    for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
        PyList_SET_ITEM(seconds, i, PyFloat_FromDouble(self->slaves[i].nanoseconds * 1e-9));
        if (on) self->slaves[i].nanoseconds = 0;
    }
    self->timing = on;
    return seconds;
}

static PyMethodDef StepLoop_methods[] = {
    {"run", (PyCFunction)StepLoop_run, METH_VARARGS,
     "run(first_tick, ticks, times, rows) -> (ticks done, failed slave or -1, failed call, status)"},
    {"share", (PyCFunction)StepLoop_share, METH_VARARGS,
     "share(address, size, me, n_processes, owners, partner_ids, parent_id): step only this process's slaves"},
    {"timing", (PyCFunction)StepLoop_timing, METH_VARARGS,
     "timing(on) -> seconds each slave spent in its FMI calls since timing was last switched on"},
    {NULL, NULL, 0, NULL}};

#include <structmember.h>
static PyMemberDef StepLoop_members[] = {
    {"ticks_done", T_PYSSIZET, offsetof(StepLoop, ticks_done), READONLY,
     "ticks completed by the last run() call, also when it raised"},
    {NULL, 0, 0, 0, NULL}};

static PyTypeObject StepLoopType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "orchestrator.tickloop.StepLoop",
    .tp_basicsize = sizeof(StepLoop),
    .tp_dealloc = (destructor)StepLoop_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The fixed-step multi-rate tick loop over FMI 2.0 co-simulation slaves (see algorithm.py).",
    .tp_methods = StepLoop_methods,
    .tp_members = StepLoop_members,
    .tp_init = (initproc)StepLoop_init,
    .tp_new = PyType_GenericNew,
};

/* The text of one value: repr(float(value)). Returns its length; text holds at least 32 bytes. */
static int repr_into(double value, char *text) {
    char *s = PyOS_double_to_string(value, 'r', 0, Py_DTSF_ADD_DOT_0, NULL);
    if (!s) return -1;
    size_t n = strlen(s);
    if (n > 31) n = 31; /* repr of a double is at most 24 characters */
    memcpy(text, s, n);
    PyMem_Free(s);
    return (int)n;
}

#if SHORTEST_DOUBLE_AVAILABLE
#define text_into sd_text /* the same text as repr_into, about ten times faster */
#else
#define text_into repr_into
#endif

/* A whole number's text (an Integer or Boolean column: "3", "0", "1"). */
static int whole_into(double value, char *text) {
    return snprintf(text, 32, "%lld", (long long)value);
}

/* format_rows(rows, n_rows, width[, whole]) -> bytes: "v,v,...\n" per row, each v as repr(float), by text_of;
 * whole (one byte per column) marks the columns written as whole numbers instead.
 * A column's text is reused while its bits do not change from one row to the next (held outputs,
 * constants), which is most values of a multi-rate run. */
static PyObject *format_rows_with(PyObject *args, int (*text_of)(double, char *)) {
    Py_buffer block;
    Py_ssize_t n_rows, width;
    const char *whole = NULL;
    Py_ssize_t n_whole = 0;
    if (!PyArg_ParseTuple(args, "y*nn|y#", &block, &n_rows, &width, &whole, &n_whole)) return NULL;
    if (n_rows < 0 || width < 1 || block.len < (Py_ssize_t)(n_rows * width * sizeof(double))) {
        PyBuffer_Release(&block);
        PyErr_SetString(PyExc_ValueError, "the block holds fewer than n_rows x width doubles");
        return NULL;
    }
    if (whole && n_whole != width) {
        PyBuffer_Release(&block);
        PyErr_SetString(PyExc_ValueError, "whole must hold one flag per column");
        return NULL;
    }
    const double *values = block.buf;
    char *cache = PyMem_Malloc((size_t)width * 32);
    int *cache_length = PyMem_Malloc((size_t)width * sizeof(int));
    uint64_t *cache_bits = PyMem_Malloc((size_t)width * sizeof(uint64_t));
    Py_ssize_t capacity = n_rows * width * 25 + 1;
    char *out = PyMem_Malloc((size_t)capacity);
    if (!cache || !cache_length || !cache_bits || !out) {
        PyMem_Free(cache), PyMem_Free(cache_length), PyMem_Free(cache_bits), PyMem_Free(out);
        PyBuffer_Release(&block);
        return PyErr_NoMemory();
    }
    for (Py_ssize_t c = 0; c < width; c++) cache_length[c] = -1;
    Py_ssize_t at = 0;
    for (Py_ssize_t r = 0; r < n_rows; r++) {
        for (Py_ssize_t c = 0; c < width; c++) {
            double value = values[r * width + c];
            uint64_t bits;
            memcpy(&bits, &value, sizeof bits);
            if (cache_length[c] < 0 || cache_bits[c] != bits) {
                int n = whole && whole[c] ? whole_into(value, cache + c * 32) : text_of(value, cache + c * 32);
                if (n < 0) goto fail;
                cache_length[c] = n;
                cache_bits[c] = bits;
            }
            memcpy(out + at, cache + c * 32, (size_t)cache_length[c]);
            at += cache_length[c];
            out[at++] = c + 1 < width ? ',' : '\n';
        }
    }
    PyObject *result = PyBytes_FromStringAndSize(out, at);
    PyMem_Free(cache), PyMem_Free(cache_length), PyMem_Free(cache_bits), PyMem_Free(out);
    PyBuffer_Release(&block);
    return result;
fail:
    PyMem_Free(cache), PyMem_Free(cache_length), PyMem_Free(cache_bits), PyMem_Free(out);
    PyBuffer_Release(&block);
    return NULL;
}

static PyObject *format_rows(PyObject *module, PyObject *args) { return format_rows_with(args, text_into); }

static PyObject *format_rows_reference(PyObject *module, PyObject *args) {
    return format_rows_with(args, repr_into);
}

static PyObject *double_text(PyObject *module, PyObject *arg) {
    double value = PyFloat_AsDouble(arg);
    if (value == -1.0 && PyErr_Occurred()) return NULL;
    char text[32];
    int n = text_into(value, text);
    return n < 0 ? NULL : PyUnicode_FromStringAndSize(text, n);
}

/* For the tests: the 126-bit g of 10^e as (g_hi, g_lo), e = e_min ..., and the floor(log) multipliers. */
static PyObject *shortest_double_tables(PyObject *module, PyObject *unused) {
#if SHORTEST_DOUBLE_AVAILABLE
    PyObject *g = PyList_New(SD_E_MAX - SD_E_MIN + 1);
    if (!g) return NULL;
    for (int e = SD_E_MIN; e <= SD_E_MAX; e++) {
        PyObject *pair = Py_BuildValue("(KK)", (unsigned long long)sd_g_hi[e - SD_E_MIN],
                                       (unsigned long long)sd_g_lo[e - SD_E_MIN]);
        if (!pair) return Py_DECREF(g), NULL;
        PyList_SET_ITEM(g, e - SD_E_MIN, pair);
    }
    return Py_BuildValue("{s:i,s:N,s:L,s:L,s:L}", "e_min", SD_E_MIN, "g", g, "log10_2_m",
                         (long long)SD_LOG10_2_M, "log10_3_4_b", (long long)SD_LOG10_3_4_B, "log2_10_m",
                         (long long)SD_LOG2_10_M);
#else
    Py_RETURN_NONE;
#endif
}

/* shared_size(n_outputs) -> bytes of shared memory that StepLoop.share needs. */
static PyObject *shared_size(PyObject *module, PyObject *arg) {
    Py_ssize_t n_outputs = PyLong_AsSsize_t(arg);
    if (n_outputs < 0) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "n_outputs must be >= 0");
        return NULL;
    }
    return PyLong_FromSsize_t((Py_ssize_t)(sizeof(Shared) + 2 * (size_t)n_outputs * sizeof(double)));
}

/* init_shared(address, first_tick): memory for StepLoop.share, every process at first_tick, no failure, no stop. */
static PyObject *init_shared(PyObject *module, PyObject *args) {
    PyObject *address;
    long long first_tick;
    if (!PyArg_ParseTuple(args, "OL", &address, &first_tick)) return NULL;
    Shared *sh = pointer_of(address);
    if (!sh) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "no shared memory");
        return NULL;
    }
    for (int q = 0; q < MAX_PROCESSES; q++) {
        sh->published[q].value = first_tick;
        sh->failure[q] = (Failure){-1, 0, -1, CALL_NONE, 0};
    }
    sh->stop_after = -1;
    sh->aborted = 0;
    Py_RETURN_NONE;
}

/* abort_shared(address): tell every process stepping through this shared memory to stop waiting. */
static PyObject *abort_shared(PyObject *module, PyObject *address) {
    Shared *sh = pointer_of(address);
    if (!sh) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "no shared memory");
        return NULL;
    }
    __atomic_store_n(&sh->aborted, 1, __ATOMIC_RELEASE);
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"abort_shared", abort_shared, METH_O, "abort_shared(address): every process sharing it stops waiting"},
    {"shared_size", shared_size, METH_O, "shared_size(n_outputs) -> bytes of shared memory StepLoop.share needs"},
    {"init_shared", init_shared, METH_VARARGS,
     "init_shared(address, first_tick): prepare shared memory for StepLoop.share (before forking)"},
    {"format_rows", format_rows, METH_VARARGS,
     "format_rows(block, n_rows, width[, whole]) -> bytes: CSV lines of a C-contiguous block of doubles, values as "
     "repr(), or as whole numbers in the columns flagged in whole (one byte per column)"},
    {"format_rows_reference", format_rows_reference, METH_VARARGS,
     "format_rows_reference(block, n_rows, width) -> bytes: format_rows by PyOS_double_to_string (benchmarks)"},
    {"double_text", double_text, METH_O, "double_text(x) -> str: the text format_rows gives x, repr(float(x))"},
    {"shortest_double_tables", shortest_double_tables, METH_NOARGS,
     "shortest_double_tables() -> dict: shortest_double.h's tables, for the tests (None without them)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef tickloop_module = {
    PyModuleDef_HEAD_INIT, "orchestrator.tickloop",
    "The master's tick loop and CSV formatting in C (see orchestrator/algorithm.py and observers.py).", -1,
    module_methods};

PyMODINIT_FUNC PyInit_tickloop(void) {
#if SHORTEST_DOUBLE_AVAILABLE
    sd_init();
#endif
    if (PyType_Ready(&StepLoopType) < 0) return NULL;
    PyObject *module = PyModule_Create(&tickloop_module);
    if (!module) return NULL;
    /* The numbers Python needs, from here only: the process limit, the kinds of a group, the failed calls. */
    static const struct { const char *name; int value; } constants[] = {
        {"MAX_PROCESSES", MAX_PROCESSES}, {"KIND_REAL", KIND_REAL}, {"KIND_INTEGER", KIND_INTEGER},
        {"KIND_BOOLEAN", KIND_BOOLEAN}, {"CALL_SET_REAL", CALL_SET_REAL}, {"CALL_DO_STEP", CALL_DO_STEP},
        {"CALL_GET_REAL", CALL_GET_REAL}, {"CALL_NONFINITE", CALL_NONFINITE}, {"CALL_PARTNER", CALL_PARTNER},
        {"CALL_SET_INTEGER", CALL_SET_INTEGER}, {"CALL_SET_BOOLEAN", CALL_SET_BOOLEAN},
        {"CALL_GET_INTEGER", CALL_GET_INTEGER}, {"CALL_GET_BOOLEAN", CALL_GET_BOOLEAN}};
    for (size_t c = 0; c < sizeof constants / sizeof constants[0]; c++) {
        if (PyModule_AddIntConstant(module, constants[c].name, constants[c].value) < 0) {
            Py_DECREF(module);
            return NULL;
        }
    }
    /* CALL_NAMES: the FMI function of each failed call that is one (a non-finite output and an ended
     * partner are not). */
    PyObject *names = Py_BuildValue("{i:s,i:s,i:s,i:s,i:s,i:s,i:s}", CALL_SET_REAL, "fmi2SetReal", CALL_DO_STEP,
                                    "fmi2DoStep", CALL_GET_REAL, "fmi2GetReal", CALL_SET_INTEGER, "fmi2SetInteger",
                                    CALL_SET_BOOLEAN, "fmi2SetBoolean", CALL_GET_INTEGER, "fmi2GetInteger",
                                    CALL_GET_BOOLEAN, "fmi2GetBoolean");
    if (!names || PyModule_AddObject(module, "CALL_NAMES", names) < 0) {
        Py_XDECREF(names);
        Py_DECREF(module);
        return NULL;
    }
    Py_INCREF(&StepLoopType);
    if (PyModule_AddObject(module, "StepLoop", (PyObject *)&StepLoopType) < 0) {
        Py_DECREF(&StepLoopType);
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
