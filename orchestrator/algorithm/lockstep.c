/* The lockstep between the processes that share one system's stepping (StepLoop.share,
 * orchestrator/algorithm/process_split.py).
 *
 * The slaves are split among processes forked after initialisation, each stepping its own with the same
 * loop (tickloop.c). After its gets at tick k a process copies its slaves' outputs into a shared buffer
 * (one per parity of k) and publishes k + 1; once every process has published it, each copies the others'
 * outputs in and goes on. All inputs of tick k come from the outputs of tick k - 1, as in one process, so
 * every FMU gets the same calls with the same doubles. A failure is published with the tick: every process
 * stops at that tick, and all report the failure the single-process loop would (the first by phase and
 * slave order). Process 0 (the master's) publishes the stop flag, so all stop after the same tick.
 */
#include "tickloop.h"

#include <errno.h>
#include <sched.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* Busy-wait this long for a partner, then yield the processor between looks: a process waiting on the
 * same core as the one it waits for must not hold the core for long. */
#define SPIN_NANOSECONDS 50000

typedef struct {
    volatile long long value;
    char pad[56]; /* one cache line per process: no false sharing between the counters */
} Counter;

struct Shared {
    Counter published[MAX_PROCESSES]; /* per process: the ticks done, counted from tick 0 (k + 1 after tick k) */
    volatile long long stop_after;    /* written by process 0: every process stops after this tick (-1: none) */
    volatile int aborted;             /* set by process 0 when a process ended: the others stop waiting */
    Failure failure[MAX_PROCESSES];
    double outputs[];                 /* 2 x n_outputs: the packed outputs after even and after odd ticks */
};
typedef struct Shared Shared;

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

/* lockstep_exchange (what it returns: tickloop.h): publish this process's outputs and failure of tick k, wait
 * for every other process to publish it, then take in their outputs. */
int lockstep_exchange(StepLoop *self, long long k, Failure *failure, int *stop) {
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

/* share(address, size, me, n_processes, owners, partner_ids, parent_id): step only this process's slaves
 * (owners[i] is the process of slave i) in lockstep with the others through the shared memory at address
 * (of at least shared_size(n_outputs) bytes, prepared by init_shared). */
PyObject *lockstep_share(StepLoop *self, PyObject *args) {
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

PyMethodDef lockstep_functions[] = {
    {"abort_shared", abort_shared, METH_O, "abort_shared(address): every process sharing it stops waiting"},
    {"shared_size", shared_size, METH_O, "shared_size(n_outputs) -> bytes of shared memory StepLoop.share needs"},
    {"init_shared", init_shared, METH_VARARGS,
     "init_shared(address, first_tick): prepare shared memory for StepLoop.share (before forking)"},
    {NULL, NULL, 0, NULL}};
