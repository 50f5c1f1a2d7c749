/* manta_py_inputs.h: a dict of scalar float inputs written into a double buffer, the one rule of
 * the _manta_fastcall Stepper and the _manta_ekf KernelCall (`python_extension` splices this
 * file where a source includes it, after Python.h and math.h). */
#define MANTA_PY_INPUTS_MAX 16   /* more names than this go the Python way */

/* 1 after writing every d[name] into u[offset]: d an exact dict of at most MANTA_PY_INPUTS_MAX
 * names, each a key of `scalars` (name -> offset in [0, size)), each value a finite exact float,
 * all checked before any is written. 0 (nothing written) otherwise: the caller then takes its
 * Python path, with its errors. -1 with an exception set. */
static int manta_py_write_inputs(PyObject *d, PyObject *scalars, double *u, Py_ssize_t size) {
    Py_ssize_t pos = 0, n = 0, idx[MANTA_PY_INPUTS_MAX];
    double val[MANTA_PY_INPUTS_MAX];
    PyObject *key, *value;
    if (!PyDict_CheckExact(d) || PyDict_GET_SIZE(d) > MANTA_PY_INPUTS_MAX) return 0;
    while (PyDict_Next(d, &pos, &key, &value)) {
        PyObject *off = PyDict_GetItemWithError(scalars, key);
        if (off == NULL) return PyErr_Occurred() ? -1 : 0;
        if (!PyFloat_CheckExact(value) || !isfinite(PyFloat_AS_DOUBLE(value))) return 0;
        idx[n] = PyLong_AsSsize_t(off);
        if (idx[n] < 0 || idx[n] >= size) {
            if (!PyErr_Occurred())
                PyErr_SetString(PyExc_ValueError, "manta: an input offset outside its buffer");
            return -1;
        }
        val[n++] = PyFloat_AS_DOUBLE(value);
    }
    while (n-- > 0) u[idx[n]] = val[n];
    return 1;
}
