/* The master's step loop and CSV formatting in C (the Python loop in algorithm.py is the reference).
 *
 * StepLoop makes, tick by tick, the FMI calls of FixedStepAlgorithm's compiled Python function:
 * at base tick k every slave due (k % decimation == 0) gets its connected inputs copied from the
 * output buffers, fmi2SetReal, then fmi2DoStep(t_k, t_{k+n} - t_k); then every due slave's outputs
 * are read with fmi2GetReal and checked for NaN/infinity. One difference: fmi2SetReal is left out
 * when every input of the slave is bit for bit what it was last given (an input holds its value
 * until it is set again, FMI 2.0 section 4.2.1), e.g. a 200 Hz slave fed by a 50 Hz controller. It calls the FMUs' fmi2 functions
 * through the pointers the shared libraries export (the FMI C interface, nothing bypassed) and holds
 * the GIL throughout, as ctypes.PyDLL calls do: pythonfmu FMUs run Python code inside every call.
 *
 * format_rows turns a block of doubles into CSV lines with the text Python's repr() gives each float,
 * so results.csv stays byte-identical: shortest_double.h's Schubfach where the compiler has 128-bit
 * integers, else PyOS_double_to_string with 'r' as float.__repr__ does (format_rows_reference always).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "shortest_double.h"

typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*do_step_fn)(void *, double, double, int);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);

enum { CALL_NONE = 0, CALL_SET = 1, CALL_STEP = 2, CALL_GET = 3, CALL_NONFINITE = 4 };

typedef struct {
    set_real_fn set_real;
    do_step_fn do_step;
    get_real_fn get_real;
    void *component;
    const unsigned int *input_refs;
    double *input_values;
    Py_ssize_t n_inputs;
    const unsigned int *output_refs;
    double *output_values;
    Py_ssize_t n_outputs;
    long decimation;
    Py_ssize_t n_feeds;
    Py_ssize_t *feed_source; /* index into the packed outputs */
    Py_ssize_t *feed_input;  /* index into this slave's inputs */
    double *last_set;        /* the inputs as last passed to fmi2SetReal */
    int has_set;             /* whether last_set holds anything yet */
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
        }
        PyMem_Free(self->slaves);
    }
    Py_XDECREF(self->keep_alive);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* One slave from (set_real, do_step, get_real, component, input_refs, input_values, n_inputs,
 * output_refs, output_values, n_outputs, decimation, feeds); feeds: a sequence of
 * (packed output index, input index) pairs. Pointers are Python ints (ctypes addresses). */
static int read_slave(PyObject *spec, Slave *slave, Py_ssize_t n_outputs) {
    PyObject *set_real, *do_step, *get_real, *component, *input_refs, *input_values, *output_refs,
        *output_values, *feeds;
    Py_ssize_t n_in, n_out;
    long decimation;
    if (!PyArg_ParseTuple(spec, "OOOOOOnOOnlO;a slave is a 12-tuple", &set_real, &do_step, &get_real,
                          &component, &input_refs, &input_values, &n_in, &output_refs, &output_values,
                          &n_out, &decimation, &feeds))
        return -1;
    if (decimation < 1) {
        PyErr_SetString(PyExc_ValueError, "decimation must be at least 1");
        return -1;
    }
    slave->set_real = (set_real_fn)pointer_of(set_real);
    slave->do_step = (do_step_fn)pointer_of(do_step);
    slave->get_real = (get_real_fn)pointer_of(get_real);
    slave->component = pointer_of(component);
    slave->input_refs = pointer_of(input_refs);
    slave->input_values = pointer_of(input_values);
    slave->output_refs = pointer_of(output_refs);
    slave->output_values = pointer_of(output_values);
    if (PyErr_Occurred()) return -1;
    if (!slave->set_real || !slave->do_step || !slave->get_real) {
        PyErr_SetString(PyExc_ValueError, "a slave needs its fmi2SetReal, fmi2DoStep and fmi2GetReal");
        return -1;
    }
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

/* run(first_tick, ticks, times, rows) -> (ticks done, failed slave, failed call, status).
 *
 * times[j] is the time of tick first_tick + j, for j = 0 .. ticks + max_decimation; after tick j,
 * row j of rows (a C-contiguous double buffer of at least ticks rows of 1 + n_outputs values, or
 * None) gets the time times[j + 1] and all outputs. On the first FMI status above fmi2Warning or
 * non-finite output the loop stops: "ticks done" counts the ticks completed before it. It also
 * stops after any tick at whose end the stop flag is set. */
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
    Py_ssize_t done = 0, failed = -1;
    int call = CALL_NONE, status = 0;
    for (; done < ticks; done++) {
        const long long k = first_tick + done;
        const double t = time[done];
        for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
            Slave *s = &self->slaves[i];
            if (k % s->decimation) continue;
            for (Py_ssize_t j = 0; j < s->n_feeds; j++) s->input_values[s->feed_input[j]] = self->outputs[s->feed_source[j]];
            if (s->n_inputs && !(s->has_set && same_bits(s->input_values, s->last_set, s->n_inputs))) {
                if ((status = s->set_real(s->component, s->input_refs, (size_t)s->n_inputs, s->input_values)) > 1) {
                    failed = i, call = CALL_SET;
                    goto stop;
                }
                memcpy(s->last_set, s->input_values, (size_t)s->n_inputs * sizeof(double));
                s->has_set = 1;
            }
            if ((status = s->do_step(s->component, t, time[done + s->decimation] - t, 1)) > 1) {
                failed = i, call = CALL_STEP;
                goto stop;
            }
        }
        for (Py_ssize_t i = 0; i < self->n_slaves; i++) {
            Slave *s = &self->slaves[i];
            if (k % s->decimation || !s->n_outputs) continue;
            if ((status = s->get_real(s->component, s->output_refs, (size_t)s->n_outputs, s->output_values)) > 1) {
                failed = i, call = CALL_GET;
                goto stop;
            }
            if (!finite_values(s->output_values, s->n_outputs)) {
                failed = i, call = CALL_NONFINITE, status = 0;
                goto stop;
            }
        }
        if (row) {
            row[0] = time[done + 1];
            if (self->n_outputs) memcpy(row + 1, self->outputs, (size_t)self->n_outputs * sizeof(double));
            row += width;
        }
        if (*self->stop) {
            done++;
            break;
        }
    }
stop:
    self->ticks_done = done;
    PyBuffer_Release(&times);
    if (rows.buf) PyBuffer_Release(&rows);
    if (PyErr_Occurred()) return NULL; /* an FMU's Python code left an exception set */
    return Py_BuildValue("(nnii)", done, failed, call, status);
}

static PyMethodDef StepLoop_methods[] = {
    {"run", (PyCFunction)StepLoop_run, METH_VARARGS,
     "run(first_tick, ticks, times, rows) -> (ticks done, failed slave or -1, failed call, status)"},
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

/* format_rows(rows, n_rows, width) -> bytes: "v,v,...\n" per row, each v as repr(float), by text_of.
 * A column's text is reused while its bits do not change from one row to the next (held outputs,
 * constants), which is most values of a multi-rate run. */
static PyObject *format_rows_with(PyObject *args, int (*text_of)(double, char *)) {
    Py_buffer block;
    Py_ssize_t n_rows, width;
    if (!PyArg_ParseTuple(args, "y*nn", &block, &n_rows, &width)) return NULL;
    if (n_rows < 0 || width < 1 || block.len < (Py_ssize_t)(n_rows * width * sizeof(double))) {
        PyBuffer_Release(&block);
        PyErr_SetString(PyExc_ValueError, "the block holds fewer than n_rows x width doubles");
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
                int n = text_of(value, cache + c * 32);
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

static PyMethodDef module_methods[] = {
    {"format_rows", format_rows, METH_VARARGS,
     "format_rows(block, n_rows, width) -> bytes: CSV lines of a C-contiguous block of doubles, values as repr()"},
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
    Py_INCREF(&StepLoopType);
    if (PyModule_AddObject(module, "StepLoop", (PyObject *)&StepLoopType) < 0) {
        Py_DECREF(&StepLoopType);
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
