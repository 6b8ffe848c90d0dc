/* pyext.c: the fast path of itasc_dsl.runtime.Controller.step, a CPython extension.
 *
 * Generic: it knows no controller. Controller.__init__ gives a Stepper the address of
 * <name>_step and <name>_phase (from the ctypes library), the work buffer, the step's
 * buffers (numpy arrays allocated once) and the sizes; Stepper.step(q, t, p=None) then
 * does what the ctypes path (Controller.step in runtime.py) does, in C:
 *
 *   copy q (and p) into the buffers, one call of <name>_step, copy qdot and y out into
 *   new arrays, read the phase, return a StepResult.
 *
 * Only the common inputs are handled here: q and p as 1-D float64 numpy arrays of the
 * right length in native byte order (any strides), or lists/tuples of Python floats; t as
 * a float (or a float subclass, numpy.float64) or an int. Anything else (other dtypes,
 * shapes, a wrong length, strings, a p for a controller without parameters, wrong
 * argument counts or keywords) goes to the ctypes path with the same arguments, which
 * converts it or raises the error it always raised. Every check of the values (NaN, Inf,
 * readings out of range, time going backwards) is the C step's own, as before.
 *
 * The user's arrays are only read (a read-only buffer is fine); the arrays returned are
 * new, C-contiguous and the caller's, as the ctypes path's copies are. y is copied from
 * a buffer kept between steps because the C step leaves y alone on rejected input (the
 * previous step's y is what the ctypes path returns then). The GIL is released during
 * the C step, as ctypes releases it.
 *
 * Compiled once per Python, numpy and C compiler into the build cache
 * (itasc_dsl/backend/pyext.py); with -DITASC_PYEXT_TIMING (benchmarks only) the Stepper
 * also times each step with clock_gettime (Stepper.last_ns: the ns before the C step,
 * in it and after it). */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <string.h>
#ifdef ITASC_PYEXT_TIMING
#include <time.h>
#endif

typedef int (*step_fn)(void *work, double t, const double *q, const double *p,
                       double *qdot, double *y);
typedef int (*phase_fn)(const void *work);

typedef struct {
    PyObject_HEAD
    step_fn step;
    phase_fn phase;        /* used when phase_field is NULL */
    void *work;
    const int *phase_field; /* the work buffer's phase (runtime.py checks it at load) */
    double *q, *p, *qdot, *y;
    Py_ssize_t nq, np, nv, ny;
    PyTypeObject *result;  /* StepResult: a tuple subclass of four fields */
    PyObject *slow;        /* the ctypes path, bound: slow(q, t, p) */
    PyObject *keep;        /* what owns the work buffer and the step's buffers */
#ifdef ITASC_PYEXT_TIMING
    long long last_ns[3]; /* the last step: before the C step, the C step, after it */
#endif
} Stepper;

/* The data pointer of a float64 array of n entries allocated by runtime.py (contiguous,
 * aligned, writable), or NULL with an exception set. */
static double *buffer_of(PyObject *a, Py_ssize_t n, const char *what) {
    if (!PyArray_Check(a) || PyArray_TYPE((PyArrayObject *)a) != NPY_DOUBLE ||
        !PyArray_ISCARRAY((PyArrayObject *)a) ||
        PyArray_SIZE((PyArrayObject *)a) < (n > 0 ? n : 1)) {
        PyErr_Format(PyExc_ValueError, "Stepper: %s must be a writable contiguous float64 "
                     "array of at least %zd entries", what, n > 0 ? n : (Py_ssize_t)1);
        return NULL;
    }
    return (double *)PyArray_DATA((PyArrayObject *)a);
}

static void *address_of(PyObject *o, const char *what) {
    void *ptr = PyLong_AsVoidPtr(o);
    if (!ptr && !PyErr_Occurred())
        PyErr_Format(PyExc_ValueError, "Stepper: %s is NULL", what);
    return ptr;
}

static int Stepper_init(Stepper *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"step", "phase", "work", "phase_field", "q", "p", "qdot",
                             "y", "nq", "np", "nv", "ny", "result", "slow", "keep", NULL};
    PyObject *step, *phase, *work, *field, *q, *p, *qdot, *y, *result, *slow, *keep;
    Py_ssize_t nq, np_, nv, ny;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOOOOOOnnnnOOO", kwlist, &step, &phase,
                                     &work, &field, &q, &p, &qdot, &y, &nq, &np_, &nv, &ny,
                                     &result, &slow, &keep))
        return -1;
    if (nq < 0 || np_ < 0 || nv < 0 || ny < 0) {
        PyErr_SetString(PyExc_ValueError, "Stepper: negative size");
        return -1;
    }
    if (!PyType_Check(result) || !PyType_IsSubtype((PyTypeObject *)result, &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "Stepper: result must be a tuple subclass");
        return -1;
    }
    if (!PyCallable_Check(slow)) {
        PyErr_SetString(PyExc_TypeError, "Stepper: slow must be callable");
        return -1;
    }
    self->step = (step_fn)address_of(step, "step");
    if (!self->step) return -1;
    self->phase = (phase_fn)address_of(phase, "phase");
    if (!self->phase) return -1;
    self->work = address_of(work, "work");
    if (!self->work) return -1;
    self->phase_field = field == Py_None ? NULL : (const int *)PyLong_AsVoidPtr(field);
    if (PyErr_Occurred()) return -1;
    if (!(self->q = buffer_of(q, nq, "q")) || !(self->p = buffer_of(p, np_, "p")) ||
        !(self->qdot = buffer_of(qdot, nv, "qdot")) || !(self->y = buffer_of(y, ny, "y")))
        return -1;
    self->nq = nq;
    self->np = np_;
    self->nv = nv;
    self->ny = ny;
    /* the buffers are held through keep (and q, p, qdot, y themselves) */
    PyObject *held = PyTuple_Pack(5, keep, q, p, qdot, y);
    if (!held) return -1;
    Py_INCREF(result);
    Py_INCREF(slow);
    Py_XSETREF(self->keep, held);
    Py_XSETREF(self->result, (PyTypeObject *)result);
    Py_XSETREF(self->slow, slow);
    return 0;
}

static int Stepper_traverse(Stepper *self, visitproc visit, void *arg) {
    Py_VISIT(self->result);
    Py_VISIT(self->slow);
    Py_VISIT(self->keep);
    return 0;
}

static int Stepper_clear(Stepper *self) {
    self->step = NULL; /* a cleared Stepper only forwards to nothing: see Stepper_step */
    Py_CLEAR(self->result);
    Py_CLEAR(self->slow);
    Py_CLEAR(self->keep);
    return 0;
}

static void Stepper_dealloc(Stepper *self) {
    PyObject_GC_UnTrack(self);
    Stepper_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Copy a vector argument into dst (n entries). 1: copied; 0: not a common form (the
 * ctypes path takes it). Never raises. */
static int copy_in(PyObject *x, double *dst, Py_ssize_t n) {
    if (PyArray_CheckExact(x)) {
        PyArrayObject *a = (PyArrayObject *)x;
        if (PyArray_TYPE(a) != NPY_DOUBLE || PyArray_NDIM(a) != 1 ||
            PyArray_DIM(a, 0) != n || !PyArray_ISNOTSWAPPED(a))
            return 0;
        const char *src = PyArray_BYTES(a);
        npy_intp stride = PyArray_STRIDE(a, 0);
        if (stride == (npy_intp)sizeof(double)) {
            if (n) memcpy(dst, src, (size_t)n * sizeof(double));
        } else {
            for (Py_ssize_t i = 0; i < n; ++i)
                memcpy(dst + i, src + i * stride, sizeof(double));
        }
        return 1;
    }
    if (PyList_CheckExact(x) || PyTuple_CheckExact(x)) {
        if (PySequence_Fast_GET_SIZE(x) != n) return 0;
        PyObject **items = PySequence_Fast_ITEMS(x);
        for (Py_ssize_t i = 0; i < n; ++i)
            if (!PyFloat_CheckExact(items[i])) return 0;
        for (Py_ssize_t i = 0; i < n; ++i) dst[i] = PyFloat_AS_DOUBLE(items[i]);
        return 1;
    }
    return 0;
}

static PyObject *new_vector(const double *src, Py_ssize_t n) {
    npy_intp dim = n;
    PyObject *a = PyArray_SimpleNew(1, &dim, NPY_DOUBLE);
    if (a && n) memcpy(PyArray_DATA((PyArrayObject *)a), src, (size_t)n * sizeof(double));
    return a;
}

static PyObject *forward(Stepper *self, PyObject *const *args, size_t nargsf,
                         PyObject *kwnames) {
    if (!self->slow) {
        PyErr_SetString(PyExc_RuntimeError, "Stepper: cleared");
        return NULL;
    }
    return PyObject_Vectorcall(self->slow, args, nargsf, kwnames);
}

/* step(q, t, p=None) -> StepResult(qdot, y, status, phase) */
#ifdef ITASC_PYEXT_TIMING
static long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}
#endif

static PyObject *Stepper_step(Stepper *self, PyObject *const *args, Py_ssize_t nargs,
                              PyObject *kwnames) {
#ifdef ITASC_PYEXT_TIMING
    long long t_enter = now_ns(), t0, t1;
#endif
    PyObject *q = NULL, *t = NULL, *p = Py_None;
    size_t nargsf = (size_t)nargs;
    Py_ssize_t nkw = kwnames ? PyTuple_GET_SIZE(kwnames) : 0;
    if (!self->step || nargs > 3) return forward(self, args, nargsf, kwnames);
    if (nargs > 0) q = args[0];
    if (nargs > 1) t = args[1];
    if (nargs > 2) p = args[2];
    for (Py_ssize_t k = 0; k < nkw; ++k) {
        PyObject *name = PyTuple_GET_ITEM(kwnames, k);
        PyObject *value = args[nargs + k];
        /* a keyword given twice or unknown: the ctypes path's TypeError */
        if (q == NULL && PyUnicode_CompareWithASCIIString(name, "q") == 0) q = value;
        else if (t == NULL && PyUnicode_CompareWithASCIIString(name, "t") == 0) t = value;
        else if (nargs < 3 && p == Py_None &&
                 PyUnicode_CompareWithASCIIString(name, "p") == 0) p = value;
        else return forward(self, args, nargsf, kwnames);
    }
    if (q == NULL || t == NULL) return forward(self, args, nargsf, kwnames);
    double tv;
    if (PyFloat_Check(t)) {
        tv = PyFloat_AS_DOUBLE(t);
    } else if (PyLong_CheckExact(t)) {
        tv = PyLong_AsDouble(t);
        if (tv == -1.0 && PyErr_Occurred()) { /* too large: ctypes says so its own way */
            PyErr_Clear();
            return forward(self, args, nargsf, kwnames);
        }
    } else {
        return forward(self, args, nargsf, kwnames);
    }
    if (!copy_in(q, self->q, self->nq)) return forward(self, args, nargsf, kwnames);
    const double *pp = NULL;
    if (p != Py_None) {
        /* the ctypes path copies p into its buffer only when NP > 0 */
        if (!self->np || !copy_in(p, self->p, self->np))
            return forward(self, args, nargsf, kwnames);
        pp = self->p;
    }
    int status;
    Py_BEGIN_ALLOW_THREADS
#ifdef ITASC_PYEXT_TIMING
    t0 = now_ns();
#endif
    status = self->step(self->work, tv, self->q, pp, self->qdot, self->y);
#ifdef ITASC_PYEXT_TIMING
    t1 = now_ns();
#endif
    Py_END_ALLOW_THREADS
    int phase = self->phase_field ? *self->phase_field : self->phase(self->work);
    PyObject *out = self->result->tp_alloc(self->result, 4);
    if (!out) return NULL;
    PyObject *qdot = new_vector(self->qdot, self->nv);
    PyObject *y = qdot ? new_vector(self->y, self->ny) : NULL;
    PyObject *st = y ? PyLong_FromLong(status) : NULL;
    PyObject *ph = st ? PyLong_FromLong(phase) : NULL;
    if (!ph) {
        Py_XDECREF(qdot);
        Py_XDECREF(y);
        Py_XDECREF(st);
        Py_DECREF(out);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, qdot);
    PyTuple_SET_ITEM(out, 1, y);
    PyTuple_SET_ITEM(out, 2, st);
    PyTuple_SET_ITEM(out, 3, ph);
#ifdef ITASC_PYEXT_TIMING
    self->last_ns[0] = t0 - t_enter;
    self->last_ns[1] = t1 - t0;
    self->last_ns[2] = now_ns() - t1;
#endif
    return out;
}

#ifdef ITASC_PYEXT_TIMING
static PyObject *Stepper_last_ns(Stepper *self, void *closure) {
    (void)closure;
    return Py_BuildValue("(LLL)", self->last_ns[0], self->last_ns[1], self->last_ns[2]);
}

static PyGetSetDef Stepper_getset[] = {
    {"last_ns", (getter)Stepper_last_ns, NULL, "(before, C step, after) ns of the last step (timing build)", NULL},
    {NULL, NULL, NULL, NULL, NULL}};
#endif

static PyMethodDef Stepper_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Stepper_step, METH_FASTCALL | METH_KEYWORDS,
     "step($self, q, t, p=None)\n--\n\n"
     "One control step: qdot (NV) from q (NQ) at time t with parameters p (NP; None:\n"
     "the spec's defaults). Returns StepResult(qdot, y, status, phase)."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject StepperType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "_itasc_step.Stepper",
    .tp_doc = "The fast path of Controller.step for one controller (codegen/pyext.c).",
    .tp_basicsize = sizeof(Stepper),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Stepper_init,
    .tp_dealloc = (destructor)Stepper_dealloc,
    .tp_traverse = (traverseproc)Stepper_traverse,
    .tp_clear = (inquiry)Stepper_clear,
    .tp_methods = Stepper_methods,
#ifdef ITASC_PYEXT_TIMING
    .tp_getset = Stepper_getset,
#endif
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_itasc_step",
    "The fast path of itasc_dsl.runtime.Controller.step (codegen/pyext.c).", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__itasc_step(void) {
    import_array();
    if (PyType_Ready(&StepperType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&StepperType);
    if (PyModule_AddObject(m, "Stepper", (PyObject *)&StepperType) < 0) {
        Py_DECREF(&StepperType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
