/* The master's step loop in C (the plain Python loop of orchestrator/algorithm/reference.py is its reference).
 *
 * StepLoop makes, tick by tick, the FMI calls of ReferenceAlgorithm.step:
 * at base tick k every slave due (k % decimation == 0) gets its connected inputs copied from the
 * output buffers, fmi2SetReal, then fmi2DoStep(t_k, t_{k+n} - t_k); then every due slave's outputs
 * are read with fmi2GetReal and checked for NaN/infinity. A slave's values are doubles in one buffer
 * per direction, in groups by FMI type (Real, Integer, Boolean; orchestrator/fmi/slave.py's ValueGroup):
 * an Integer or Boolean group is converted to C ints and passed with fmi2SetInteger/fmi2SetBoolean, read
 * back with fmi2GetInteger/fmi2GetBoolean. One difference: a group's fmi2Set* is left out when every value
 * of the group is bit for bit what it was last given (an input holds its value until it is set again,
 * FMI 2.0 section 4.2.1), e.g. a 200 Hz slave fed by a 50 Hz controller. It calls the FMUs' fmi2 functions
 * through the pointers the shared libraries export (the FMI C interface, nothing bypassed) and holds
 * the GIL throughout, as ctypes.PyDLL calls do: pythonfmu FMUs run Python code inside every call.
 *
 * Shared among processes (StepLoop.share), each process steps only its own slaves and, after every tick,
 * exchanges outputs with the others: lockstep.c, linked into this extension (it reads and writes this
 * loop's slaves and output buffer inside the tick). The CSV text of the results is another extension,
 * orchestrator/observer/csv_text.c.
 */
#include "tickloop.h"

#include <math.h>
#include <string.h>
#include <structmember.h>

static const int set_call[N_KINDS] = {CALL_SET_REAL, CALL_SET_INTEGER, CALL_SET_BOOLEAN};
static const int get_call[N_KINDS] = {CALL_GET_REAL, CALL_GET_INTEGER, CALL_GET_BOOLEAN};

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
 * slaves and exchanges outputs after every tick (lockstep_exchange); failed call CALL_PARTNER (failed
 * slave -1, status the wait status, or -1 if unknown) says that another process ended. */
static PyObject *StepLoop_run(StepLoop *self, PyObject *args) {
    self->ticks_done = 0; /* also what a call refused below has done */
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
            const int outcome = lockstep_exchange(self, k, &failure, &stop);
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
    {"share", (PyCFunction)lockstep_share, METH_VARARGS,
     "share(address, size, me, n_processes, owners, partner_ids, parent_id): step only this process's slaves"},
    {"timing", (PyCFunction)StepLoop_timing, METH_VARARGS,
     "timing(on) -> seconds each slave spent in its FMI calls since timing was last switched on"},
    {NULL, NULL, 0, NULL}};

static PyMemberDef StepLoop_members[] = {
    {"ticks_done", T_PYSSIZET, offsetof(StepLoop, ticks_done), READONLY,
     "ticks completed by the last run() call, also when it raised"},
    {NULL, 0, 0, 0, NULL}};

static PyTypeObject StepLoopType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "orchestrator.algorithm.tickloop.StepLoop",
    .tp_basicsize = sizeof(StepLoop),
    .tp_dealloc = (destructor)StepLoop_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The fixed-step multi-rate tick loop over FMI 2.0 co-simulation slaves (see algorithm.py).",
    .tp_methods = StepLoop_methods,
    .tp_members = StepLoop_members,
    .tp_init = (initproc)StepLoop_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef tickloop_module = {
    PyModuleDef_HEAD_INIT, "orchestrator.algorithm.tickloop",
    "The master's tick loop in C and the shared memory of its lockstep between processes "
    "(see orchestrator/algorithm/native_loop.py and process_split.py).", -1, lockstep_functions};

PyMODINIT_FUNC PyInit_tickloop(void) {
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
