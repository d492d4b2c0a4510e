/* The CSV text of a block of results in C: format_rows turns a block of doubles into CSV lines with the text
 * Python's repr() gives each float, so results.csv stays byte-identical to repr: shortest_double.h's Schubfach
 * where the compiler has 128-bit integers, else PyOS_double_to_string with 'r' as float.__repr__ does
 * (format_rows_reference always; docs/PERFORMANCE.md, "CSV text", measures both). Integer and Boolean
 * columns are written as whole numbers. Nothing here knows of the step loop (orchestrator/algorithm/tickloop.c).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "shortest_double.h"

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

static PyMethodDef csv_text_methods[] = {
    {"format_rows", format_rows, METH_VARARGS,
     "format_rows(block, n_rows, width[, whole]) -> bytes: CSV lines of a C-contiguous block of doubles, values as "
     "repr(), or as whole numbers in the columns flagged in whole (one byte per column)"},
    {"format_rows_reference", format_rows_reference, METH_VARARGS,
     "format_rows_reference(block, n_rows, width[, whole]) -> bytes: format_rows by PyOS_double_to_string "
     "(benchmarks)"},
    {"double_text", double_text, METH_O, "double_text(x) -> str: the text format_rows gives x, repr(float(x))"},
    {"shortest_double_tables", shortest_double_tables, METH_NOARGS,
     "shortest_double_tables() -> dict: shortest_double.h's tables, for the tests (None without them)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef csv_text_module = {
    PyModuleDef_HEAD_INIT, "orchestrator.observer.csv_text",
    "The CSV text of a block of results in C, each value as repr() gives it "
    "(see orchestrator/observer/observers.py).", -1, csv_text_methods};

PyMODINIT_FUNC PyInit_csv_text(void) {
#if SHORTEST_DOUBLE_AVAILABLE
    sd_init();
#endif
    return PyModule_Create(&csv_text_module);
}
