/* _manta_fastcall: the Python face of a C runtime (csrc/manta_runtime.c) without ctypes.
 *
 * A ctypes call costs a few tenths of a microsecond, more than the quadrotor's whole tick; a
 * method of this small extension type costs tens of nanoseconds. `Stepper` holds the address
 * of a C runtime's step function and state (manta/runtime/c_step.py builds both) and offers:
 *
 *   step()            one tick: 0, or 1 when refused (the state's err_* fields say why);
 *   outputs()         the published outputs as a new dict {slot name: float64 array, or a
 *                     numpy float64 scalar for a one-component slot}, copies of `held`;
 *   set_inputs(d)     True after writing d's values into the user's inputs when every name is
 *                     a scalar input slot and every value a finite float; else False and
 *                     nothing written (the Python runtime then does it, with its errors);
 *   step_outputs(d)   `Sim.step` in one call: set_inputs(d) (d None or empty: none), step(),
 *                     outputs(); NotImplemented when set_inputs said False (nothing done),
 *                     None when the tick was refused.
 *   run(k, X, Y, U, F)  k ticks (`manta_rt_run`): the number done; X, Y, U each None or a
 *                     writable C-ordered float64 array of k rows of nx, ny, nu, F None or
 *                     a uint8 one of k rows of the output slots' fresh flags (ValueError
 *                     otherwise, before any tick).
 *
 * Model-independent: built once per Python and numpy version, cached like every build. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <numpy/arrayscalars.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "manta_py_inputs.h"

typedef int (*manta_step_fn)(void *);
typedef int64_t (*manta_run_fn)(void *, int64_t, double *, double *, double *,
                                unsigned char *);

typedef struct {
    PyObject_HEAD
    manta_step_fn step;
    void *state;
    PyObject *held;        /* float64 array: the published outputs */
    PyObject *names;       /* tuple of output slot names */
    Py_ssize_t *offset, *size;
    Py_ssize_t n_out;
    PyObject *user;        /* float64 array: the user's inputs */
    PyObject *scalars;     /* dict: scalar input name -> offset (int) */
    manta_run_fn run;
    Py_ssize_t row[3];     /* the row widths of run's X, Y, U: nx, ny, nu (F: n_out) */
} Stepper;

static void Stepper_dealloc(Stepper *s) {
    Py_XDECREF(s->held);
    Py_XDECREF(s->names);
    Py_XDECREF(s->user);
    Py_XDECREF(s->scalars);
    PyMem_Free(s->offset);
    PyMem_Free(s->size);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static int is_f64_vector(PyObject *a) {
    return PyArray_Check(a) && PyArray_TYPE((PyArrayObject *)a) == NPY_DOUBLE &&
           PyArray_ISCARRAY((PyArrayObject *)a);
}

/* Stepper(step_addr, state_addr, held, names, offsets, sizes, user, scalar_inputs, run_addr,
 *         (nx, ny, nu)) */
static int Stepper_init(Stepper *s, PyObject *args, PyObject *kw) {
    PyObject *step, *state, *held, *names, *offsets, *sizes, *user, *scalars, *run;
    Py_ssize_t i;
    (void)kw;
    if (!PyArg_ParseTuple(args, "OOOO!O!O!OO!O(nnn)", &step, &state, &held, &PyTuple_Type,
                          &names, &PyTuple_Type, &offsets, &PyTuple_Type, &sizes, &user,
                          &PyDict_Type, &scalars, &run, &s->row[0], &s->row[1], &s->row[2]))
        return -1;
    if (!is_f64_vector(held) || !is_f64_vector(user)) {
        PyErr_SetString(PyExc_TypeError, "Stepper: held and user must be C-contiguous float64");
        return -1;
    }
    s->n_out = PyTuple_GET_SIZE(names);
    if (PyTuple_GET_SIZE(offsets) != s->n_out || PyTuple_GET_SIZE(sizes) != s->n_out) {
        PyErr_SetString(PyExc_ValueError, "Stepper: names, offsets and sizes differ in length");
        return -1;
    }
    s->step = (manta_step_fn)PyLong_AsVoidPtr(step);
    s->state = PyLong_AsVoidPtr(state);
    s->run = (manta_run_fn)PyLong_AsVoidPtr(run);
    if (PyErr_Occurred()) return -1;
    s->offset = PyMem_Calloc((size_t)s->n_out + 1, sizeof(Py_ssize_t));
    s->size = PyMem_Calloc((size_t)s->n_out + 1, sizeof(Py_ssize_t));
    if (s->offset == NULL || s->size == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    for (i = 0; i < s->n_out; ++i) {
        s->offset[i] = PyLong_AsSsize_t(PyTuple_GET_ITEM(offsets, i));
        s->size[i] = PyLong_AsSsize_t(PyTuple_GET_ITEM(sizes, i));
        if (s->offset[i] < 0 || s->size[i] < 1 ||
            s->offset[i] + s->size[i] > PyArray_SIZE((PyArrayObject *)held)) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "Stepper: bad slot");
            return -1;
        }
    }
    Py_INCREF(held);
    Py_INCREF(names);
    Py_INCREF(user);
    Py_INCREF(scalars);
    s->held = held;
    s->names = names;
    s->user = user;
    s->scalars = scalars;
    return 0;
}

static PyObject *Stepper_step(Stepper *s, PyObject *unused) {
    (void)unused;
    return PyLong_FromLong(s->step(s->state));
}

static PyObject *Stepper_outputs(Stepper *s, PyObject *unused) {
    const double *y = (const double *)PyArray_DATA((PyArrayObject *)s->held);
    PyObject *out = PyDict_New();
    Py_ssize_t i;
    (void)unused;
    if (out == NULL) return NULL;
    for (i = 0; i < s->n_out; ++i) {
        PyObject *v;
        if (s->size[i] == 1) {
            v = PyArrayScalar_New(Double);
            if (v != NULL) PyArrayScalar_ASSIGN(v, Double, y[s->offset[i]]);
        } else {
            npy_intp dim = s->size[i];
            v = PyArray_SimpleNew(1, &dim, NPY_DOUBLE);
            if (v != NULL) {
                memcpy(PyArray_DATA((PyArrayObject *)v), y + s->offset[i],
                       sizeof(double) * (size_t)dim);
            }
        }
        if (v == NULL || PyDict_SetItem(out, PyTuple_GET_ITEM(s->names, i), v) < 0) {
            Py_XDECREF(v);
            Py_DECREF(out);
            return NULL;
        }
        Py_DECREF(v);
    }
    return out;
}

static PyObject *Stepper_set_inputs(Stepper *s, PyObject *d) {
    PyArrayObject *user = (PyArrayObject *)s->user;
    int done = manta_py_write_inputs(d, s->scalars, (double *)PyArray_DATA(user),
                                     PyArray_SIZE(user));
    if (done < 0) return NULL;
    return PyBool_FromLong(done);
}

static PyObject *Stepper_step_outputs(Stepper *s, PyObject *d) {
    if (d != Py_None && (!PyDict_Check(d) || PyDict_GET_SIZE(d) > 0)) {
        PyObject *done = Stepper_set_inputs(s, d);
        int written;
        if (done == NULL) return NULL;
        written = done == Py_True;
        Py_DECREF(done);
        if (!written) Py_RETURN_NOTIMPLEMENTED;
    }
    if (s->step(s->state)) Py_RETURN_NONE;
    return Stepper_outputs(s, NULL);
}

/* The rows of one of run's arrays: NULL for None, else its data when it is a writable
 * C-ordered array of `type` and shape (k, width); NULL with ValueError set otherwise. */
static void *run_rows(PyObject *a, Py_ssize_t k, Py_ssize_t width, int type, const char *what) {
    PyArrayObject *arr = (PyArrayObject *)a;
    if (a == Py_None) return NULL;
    if (!PyArray_Check(a) || PyArray_TYPE(arr) != type || !PyArray_ISCARRAY(arr) ||
        PyArray_NDIM(arr) != 2 || PyArray_DIM(arr, 0) != k || PyArray_DIM(arr, 1) != width) {
        PyErr_Format(PyExc_ValueError, "run_ticks: %s needs a writable C-ordered %s array of "
                     "shape (%zd, %zd)", what, type == NPY_DOUBLE ? "float64" : "uint8", k,
                     width);
        return NULL;
    }
    return PyArray_DATA(arr);
}

static PyObject *Stepper_run(Stepper *s, PyObject *args) {
    Py_ssize_t k;
    PyObject *a[4];
    void *rows[4];
    static const char *what[4] = {"X", "Y", "U", "F"};
    int i;
    int64_t done;
    if (!PyArg_ParseTuple(args, "nOOOO", &k, &a[0], &a[1], &a[2], &a[3])) return NULL;
    if (k < 0) {
        PyErr_SetString(PyExc_ValueError, "run_ticks: k must be >= 0");
        return NULL;
    }
    for (i = 0; i < 4; ++i) {
        rows[i] = run_rows(a[i], k, i < 3 ? s->row[i] : s->n_out, i < 3 ? NPY_DOUBLE : NPY_UINT8,
                           what[i]);
        if (rows[i] == NULL && PyErr_Occurred()) return NULL;
    }
    done = s->run(s->state, (int64_t)k, rows[0], rows[1], rows[2], rows[3]);
    return PyLong_FromLongLong((long long)done);
}

static PyMethodDef Stepper_methods[] = {
    {"step", (PyCFunction)Stepper_step, METH_NOARGS, "One tick: 0, or 1 when refused."},
    {"outputs", (PyCFunction)Stepper_outputs, METH_NOARGS, "The published outputs, a dict."},
    {"set_inputs", (PyCFunction)Stepper_set_inputs, METH_O,
     "Write scalar float inputs; False (nothing written) for anything else."},
    {"step_outputs", (PyCFunction)Stepper_step_outputs, METH_O,
     "set_inputs, step and outputs in one call (NotImplemented / None: see the module)."},
    {"run", (PyCFunction)Stepper_run, METH_VARARGS,
     "k ticks, recording into X, Y, U, F (None: not kept); the number of ticks done."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject StepperType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "_manta_fastcall.Stepper",
    .tp_basicsize = sizeof(Stepper),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Stepper_init,
    .tp_dealloc = (destructor)Stepper_dealloc,
    .tp_methods = Stepper_methods,
    .tp_doc = "The Python face of one C runtime (see the module docstring).",
};

static struct PyModuleDef fastcall_module = {PyModuleDef_HEAD_INIT, "_manta_fastcall",
                                              "manta's C runtime stepper", -1, NULL};

PyMODINIT_FUNC PyInit__manta_fastcall(void) {
    PyObject *m;
    import_array();
    if (PyType_Ready(&StepperType) < 0) return NULL;
    m = PyModule_Create(&fastcall_module);
    if (m == NULL) return NULL;
    Py_INCREF(&StepperType);
    if (PyModule_AddObject(m, "Stepper", (PyObject *)&StepperType) < 0) {
        Py_DECREF(&StepperType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
