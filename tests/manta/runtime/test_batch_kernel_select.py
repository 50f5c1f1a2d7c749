"""The batch kernel's branch-free selects (`manta.runtime.batch_kernel`: `manta_select`, and
casadi_fmax / casadi_fmin written with it so a loop holding them is vectorised) give what the
libm that the one-copy C runtime and the VM call gives, on every special value: +0 and -0 in
both orders, NaN on either side, infinities; and the selects of a vectorised loop over copies
equal them element by element."""
from __future__ import annotations

import ctypes
import ctypes.util
import itertools
import math

import numpy as np
import pytest

from manta.runtime.backend import compile_shared, compiler
from manta.runtime.batch_kernel import _FLAGS, _helpers

pytestmark = pytest.mark.skipif(compiler() is None, reason="needs a C compiler")

VALUES = [0.0, -0.0, 1.0, -1.0, 2.5, -2.5, math.inf, -math.inf, math.nan, 5e-324, -5e-324]

_SRC = """
#include <math.h>
#include <stdint.h>
typedef double casadi_real;
casadi_real casadi_fmax(casadi_real x, casadi_real y) {
  return fmax(x, y);
}
casadi_real casadi_fmin(casadi_real x, casadi_real y) {
  return fmin(x, y);
}
"""


def _bits(v: float) -> int:
    return int(np.float64(v).view(np.uint64))


@pytest.fixture(scope="module")
def lib():
    helpers = "\n".join(_helpers(_SRC))
    src = ("#include <math.h>\n#include <stdint.h>\ntypedef double casadi_real;\n" + helpers + """
double t_fmax(double x, double y) { return casadi_fmax(x, y); }
double t_fmin(double x, double y) { return casadi_fmin(x, y); }
double t_select(double c, double x, double y) { return manta_select(c, x, y); }
void t_loop(const double *c, const double *x, const double *y, double *a, double *b, double *s,
            long n) {
  long i;
  #pragma omp simd
  for (i = 0; i < n; ++i) {
    a[i] = casadi_fmax(x[i], y[i]); b[i] = casadi_fmin(x[i], y[i]);
    s[i] = manta_select(c[i], x[i], y[i]);
  }
}
""")
    so = compile_shared(src, "manta_test_select", flags=_FLAGS)
    assert so is not None
    out = ctypes.CDLL(str(so))
    for name in ("t_fmax", "t_fmin", "t_select"):
        getattr(out, name).restype = ctypes.c_double
        getattr(out, name).argtypes = [ctypes.c_double] * 3 if name == "t_select" else \
            [ctypes.c_double] * 2
    return out


def test_fmax_and_fmin_are_libms_on_every_special_value(lib):
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    for f in (libm.fmax, libm.fmin):
        f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double] * 2
    for x, y in itertools.product(VALUES, repeat=2):
        for ours, theirs in ((lib.t_fmax, libm.fmax), (lib.t_fmin, libm.fmin)):
            a, b = ours(x, y), theirs(x, y)
            assert (math.isnan(a) and math.isnan(b)) or _bits(a) == _bits(b), (x, y, a, b)


def test_select_is_cs_ternary(lib):
    for c, x, y in itertools.product([0.0, -0.0, 1.0, -3.0, math.nan, math.inf], VALUES[:4],
                                     VALUES[4:8]):
        assert _bits(lib.t_select(c, x, y)) == _bits(x if c else y), (c, x, y)


def test_the_vectorised_loop_selects_alike(lib):
    gen = np.random.default_rng(1)
    pairs = np.array(list(itertools.product(VALUES, repeat=2)))
    x = np.concatenate([pairs[:, 0], gen.normal(size=203)])
    y = np.concatenate([pairs[:, 1], gen.normal(size=203)])
    c = np.where(gen.random(x.size) < 0.5, 0.0, gen.normal(size=x.size))
    a, b, s = (np.empty_like(x) for _ in range(3))
    ptr = lambda v: v.ctypes.data_as(ctypes.c_void_p)  # noqa: E731
    lib.t_loop(*map(ptr, (c, x, y, a, b, s)), ctypes.c_long(x.size))
    for i in range(x.size):
        assert _bits(a[i]) == _bits(lib.t_fmax(x[i], y[i])) or math.isnan(a[i])
        assert _bits(b[i]) == _bits(lib.t_fmin(x[i], y[i])) or math.isnan(b[i])
        assert _bits(s[i]) == _bits(x[i] if c[i] else y[i])
