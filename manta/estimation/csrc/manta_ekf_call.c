/* _manta_ekf: one EKF kernel (predict, an update, or the fused step) called from Python in one
 * C call, without casadi's or ctypes' call overhead and without numpy calls around it.
 *
 * A `KernelCall` holds the address of a compiled, committing kernel (manta/estimation/kernels.py:
 * casadi's C wrapped so that it writes the new mean and covariance over its inputs when its
 * check is finite), its work arrays and the numpy buffers bound as its arguments and results
 * (the filter's t, x, u, p, P and each update's z and R). Model-independent: built once per
 * Python and numpy version and cached like every build (manta.runtime.backend.python_extension).
 *
 *   call(t, zs)   zs: one measurement per z argument (a tuple). Writes t into argument 0 and
 *                 each z into its argument, evaluates, and returns
 *                 - None when some z is not a C-contiguous float64 array of its argument's size
 *                   (nothing is touched: the caller converts it and calls again);
 *                 - False when some z is not finite or the kernel's check is not finite (the
 *                   kernel committed nothing, and no z was written);
 *                 - else one (residual, S, nis) per update group: copies as new arrays, the
 *                   residual (m,), S (m, m) (exactly symmetric, so its column-major buffer is
 *                   S itself) and the NIS a float; an empty tuple for predict.
 *   set_inputs(d) True after writing d's values into the user's inputs (`inputs`, given to the
 *                 constructor with the scalar input slots' offsets) when d is a dict whose
 *                 names are all scalar input slots and whose values are all finite floats;
 *                 else False and nothing written (the runtime's Python rule then does it, with
 *                 its errors). The same rule as _manta_fastcall's Stepper.set_inputs: one
 *                 function, runtime/csrc/manta_py_inputs.h.
 *
 * manta/estimation/calls.py holds the Python twin of this contract (the VM, or no extension). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <string.h>

#include "manta_py_inputs.h"

typedef long long int kc_int;   /* casadi_int of the generated code */
typedef int (*kc_fn)(const double **arg, double **res, kc_int *iw, double *w, int mem);

typedef struct {
    PyObject_HEAD
    kc_fn fn;
    PyObject *keep;           /* (args, res): the arrays the pointers below point into */
    const double **arg;
    double **res;
    kc_int *iw;
    double *w;
    Py_ssize_t n_arg, n_res, check;
    Py_ssize_t n_z, *z_arg, *z_size;
    const double **z;              /* call's scratch: the measurements' data */
    Py_ssize_t n_groups, *group;   /* (residual, S, nis) result indices, 3 per group */
    Py_ssize_t *res_size;
    PyObject *inputs;         /* float64 array: the user's inputs (or None) */
    PyObject *scalars;        /* dict: scalar input name -> offset into inputs */
} KernelCall;

static void KernelCall_dealloc(KernelCall *k) {
    Py_XDECREF(k->keep);
    Py_XDECREF(k->inputs);
    Py_XDECREF(k->scalars);
    PyMem_Free(k->arg);
    PyMem_Free(k->res);
    PyMem_Free(k->iw);
    PyMem_Free(k->w);
    PyMem_Free(k->z_arg);
    PyMem_Free(k->z_size);
    PyMem_Free(k->z);
    PyMem_Free(k->group);
    PyMem_Free(k->res_size);
    Py_TYPE(k)->tp_free((PyObject *)k);
}

static int is_f64_buffer(PyObject *a) {
    return PyArray_Check(a) && PyArray_TYPE((PyArrayObject *)a) == NPY_DOUBLE &&
           PyArray_ISCARRAY((PyArrayObject *)a);
}

/* a measurement: native float64, C-contiguous and aligned (read-only is fine) */
static int is_f64_input(PyObject *a) {
    PyArrayObject *v = (PyArrayObject *)a;
    return PyArray_TYPE(v) == NPY_DOUBLE && PyArray_ISNOTSWAPPED(v) &&
           PyArray_IS_C_CONTIGUOUS(v) && PyArray_ISALIGNED(v);
}

/* pointers[i] = the data of arrays[i] (None: NULL); sizes[i] its size */
static int take_buffers(PyObject *arrays, double **pointers, Py_ssize_t *sizes,
                        const char *what) {
    Py_ssize_t i, n = PyTuple_GET_SIZE(arrays);
    for (i = 0; i < n; ++i) {
        PyObject *a = PyTuple_GET_ITEM(arrays, i);
        if (a == Py_None) {
            pointers[i] = NULL;
            if (sizes) sizes[i] = 0;
            continue;
        }
        if (!is_f64_buffer(a)) {
            PyErr_Format(PyExc_TypeError, "KernelCall: %s %zd must be a C-contiguous float64 "
                         "array or None", what, i);
            return -1;
        }
        pointers[i] = (double *)PyArray_DATA((PyArrayObject *)a);
        if (sizes) sizes[i] = PyArray_SIZE((PyArrayObject *)a);
    }
    return 0;
}

static Py_ssize_t *index_list(PyObject *tuple, Py_ssize_t n, Py_ssize_t bound) {
    Py_ssize_t i, *out = PyMem_Calloc((size_t)n + 1, sizeof(Py_ssize_t));
    if (out == NULL) {
        PyErr_NoMemory();
        return NULL;
    }
    for (i = 0; i < n; ++i) {
        out[i] = PyLong_AsSsize_t(PyTuple_GET_ITEM(tuple, i));
        if (out[i] < 0 || out[i] >= bound) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "KernelCall: bad index");
            PyMem_Free(out);
            return NULL;
        }
    }
    return out;
}

/* KernelCall(fn_addr, sz_iw, sz_w, args, res, check, z_args, groups, inputs, scalars); groups
   a flat tuple of (residual, S, nis) result indices; inputs None or the user's inputs */
static int KernelCall_init(KernelCall *k, PyObject *a, PyObject *kw) {
    PyObject *addr, *args, *res, *z_args, *groups, *inputs, *scalars;
    Py_ssize_t sz_iw, sz_w, check, i, *arg_size;
    (void)kw;
    if (!PyArg_ParseTuple(a, "OnnO!O!nO!O!OO!", &addr, &sz_iw, &sz_w, &PyTuple_Type, &args,
                          &PyTuple_Type, &res, &check, &PyTuple_Type, &z_args, &PyTuple_Type,
                          &groups, &inputs, &PyDict_Type, &scalars)) return -1;
    if (inputs != Py_None && !is_f64_buffer(inputs)) {
        PyErr_SetString(PyExc_TypeError, "KernelCall: inputs must be a C-contiguous float64 "
                        "array or None");
        return -1;
    }
    k->fn = (kc_fn)PyLong_AsVoidPtr(addr);
    if (PyErr_Occurred()) return -1;
    if (k->fn == NULL || sz_iw < 0 || sz_w < 0 || PyTuple_GET_SIZE(groups) % 3) {
        PyErr_SetString(PyExc_ValueError, "KernelCall: bad function, work sizes or groups");
        return -1;
    }
    k->n_arg = PyTuple_GET_SIZE(args);
    k->n_res = PyTuple_GET_SIZE(res);
    k->arg = PyMem_Calloc((size_t)k->n_arg + 1, sizeof(double *));
    k->res = PyMem_Calloc((size_t)k->n_res + 1, sizeof(double *));
    k->res_size = PyMem_Calloc((size_t)k->n_res + 1, sizeof(Py_ssize_t));
    arg_size = PyMem_Calloc((size_t)k->n_arg + 1, sizeof(Py_ssize_t));
    k->iw = PyMem_Calloc((size_t)sz_iw + 1, sizeof(kc_int));
    k->w = PyMem_Calloc((size_t)sz_w + 1, sizeof(double));
    if (!k->arg || !k->res || !k->res_size || !arg_size || !k->iw || !k->w) {
        PyMem_Free(arg_size);
        PyErr_NoMemory();
        return -1;
    }
    if (take_buffers(args, (double **)k->arg, arg_size, "argument") < 0 ||
        take_buffers(res, k->res, k->res_size, "result") < 0) {
        PyMem_Free(arg_size);
        return -1;
    }
    k->check = check;
    k->n_z = PyTuple_GET_SIZE(z_args);
    k->n_groups = PyTuple_GET_SIZE(groups) / 3;
    k->z_arg = index_list(z_args, k->n_z, k->n_arg);
    k->group = k->z_arg ? index_list(groups, 3 * k->n_groups, k->n_res) : NULL;
    k->z_size = PyMem_Calloc((size_t)k->n_z + 1, sizeof(Py_ssize_t));
    k->z = PyMem_Calloc((size_t)k->n_z + 1, sizeof(double *));
    if (k->z_arg == NULL || k->group == NULL || k->z_size == NULL || k->z == NULL) {
        PyMem_Free(arg_size);
        if (!PyErr_Occurred()) PyErr_NoMemory();
        return -1;
    }
    for (i = 0; i < k->n_z; ++i) k->z_size[i] = arg_size[k->z_arg[i]];
    PyMem_Free(arg_size);
    if (check < 0 || check >= k->n_res || k->res[check] == NULL || k->n_arg < 1 ||
        k->arg[0] == NULL) {
        PyErr_SetString(PyExc_ValueError, "KernelCall: needs argument 0 (t) and the check");
        return -1;
    }
    for (i = 0; i < 3 * k->n_groups; ++i) {
        if (k->res[k->group[i]] == NULL) {
            PyErr_SetString(PyExc_ValueError, "KernelCall: a group names an unbound result");
            return -1;
        }
    }
    Py_INCREF(inputs);
    Py_INCREF(scalars);
    k->inputs = inputs;
    k->scalars = scalars;
    k->keep = PyTuple_Pack(2, args, res);
    return k->keep == NULL ? -1 : 0;
}

static PyObject *new_copy(const double *src, int nd, npy_intp *dims, size_t count) {
    PyObject *v = PyArray_SimpleNew(nd, dims, NPY_DOUBLE);
    if (v != NULL) memcpy(PyArray_DATA((PyArrayObject *)v), src, sizeof(double) * count);
    return v;
}

static PyObject *group_result(KernelCall *k, Py_ssize_t g) {
    Py_ssize_t r = k->group[3 * g], s = k->group[3 * g + 1], q = k->group[3 * g + 2];
    npy_intp m = k->res_size[r], dims[2] = {m, m};
    PyObject *nu = new_copy(k->res[r], 1, dims, (size_t)m);
    PyObject *S = nu ? new_copy(k->res[s], 2, dims, (size_t)(m * m)) : NULL;
    PyObject *nis = S ? PyFloat_FromDouble(k->res[q][0]) : NULL;
    PyObject *out = nis ? PyTuple_Pack(3, nu, S, nis) : NULL;
    Py_XDECREF(nu);
    Py_XDECREF(S);
    Py_XDECREF(nis);
    return out;
}

static PyObject *KernelCall_call(KernelCall *k, PyObject *const *a, Py_ssize_t na) {
    const double **z = k->z;
    Py_ssize_t i, j;
    double t;
    PyObject *zs, *out;
    if (na != 2 || !PyTuple_Check(a[1])) {
        PyErr_SetString(PyExc_TypeError, "KernelCall.call(t, zs): zs a tuple");
        return NULL;
    }
    t = PyFloat_AsDouble(a[0]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    zs = a[1];
    if (PyTuple_GET_SIZE(zs) != k->n_z) {
        PyErr_Format(PyExc_ValueError, "KernelCall.call: %zd measurements for %zd arguments",
                     PyTuple_GET_SIZE(zs), k->n_z);
        return NULL;
    }
    for (i = 0; i < k->n_z; ++i) {   /* every z checked before anything is written */
        PyObject *zi = PyTuple_GET_ITEM(zs, i);
        if (!PyArray_CheckExact(zi) || !is_f64_input(zi) ||
            PyArray_NDIM((PyArrayObject *)zi) != 1 ||
            PyArray_SIZE((PyArrayObject *)zi) != k->z_size[i]) Py_RETURN_NONE;
        z[i] = (const double *)PyArray_DATA((PyArrayObject *)zi);
        for (j = 0; j < k->z_size[i]; ++j)
            if (!isfinite(z[i][j])) Py_RETURN_FALSE;
    }
    for (i = 0; i < k->n_z; ++i)
        memcpy((double *)k->arg[k->z_arg[i]], z[i], sizeof(double) * (size_t)k->z_size[i]);
    ((double *)k->arg[0])[0] = t;
    if (k->fn(k->arg, k->res, k->iw, k->w, 0) || !isfinite(k->res[k->check][0]))
        Py_RETURN_FALSE;
    out = PyTuple_New(k->n_groups);
    if (out == NULL) return NULL;
    for (i = 0; i < k->n_groups; ++i) {
        PyObject *g = group_result(k, i);
        if (g == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, g);
    }
    return out;
}

static PyObject *KernelCall_set_inputs(KernelCall *k, PyObject *d) {
    PyArrayObject *inputs = (PyArrayObject *)k->inputs;
    int done;
    if (k->inputs == Py_None) Py_RETURN_FALSE;
    done = manta_py_write_inputs(d, k->scalars, (double *)PyArray_DATA(inputs),
                                 PyArray_SIZE(inputs));
    if (done < 0) return NULL;
    return PyBool_FromLong(done);
}

static PyMethodDef KernelCall_methods[] = {
    {"set_inputs", (PyCFunction)KernelCall_set_inputs, METH_O,
     "Write scalar float inputs; False (nothing written) for anything else."},
    {"call", (PyCFunction)(void (*)(void))KernelCall_call, METH_FASTCALL,
     "call(t, zs): evaluate and commit; None / False / the groups (see the module)."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject KernelCallType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "_manta_ekf.KernelCall",
    .tp_basicsize = sizeof(KernelCall),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)KernelCall_init,
    .tp_dealloc = (destructor)KernelCall_dealloc,
    .tp_methods = KernelCall_methods,
    .tp_doc = "One compiled EKF kernel over bound buffers (see the module docstring).",
};

static struct PyModuleDef ekf_module = {PyModuleDef_HEAD_INIT, "_manta_ekf",
                                         "manta's EKF kernel caller", -1, NULL};

PyMODINIT_FUNC PyInit__manta_ekf(void) {
    PyObject *m;
    import_array();
    if (PyType_Ready(&KernelCallType) < 0) return NULL;
    m = PyModule_Create(&ekf_module);
    if (m == NULL) return NULL;
    Py_INCREF(&KernelCallType);
    if (PyModule_AddObject(m, "KernelCall", (PyObject *)&KernelCallType) < 0) {
        Py_DECREF(&KernelCallType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
