"""The C generator the FMU ships (manta/runtime/csrc/manta_rng.h) draws manta/runtime/rng.py's numbers."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from manta.runtime import rng

_PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include "manta_rng.h"
int main(int argc, char **argv) {
    long long seed = atoll(argv[1]);
    unsigned long long block = strtoull(argv[2], NULL, 10);
    int n = atoi(argv[3]), j;
    double sigma[64], out[64];
    for (j = 0; j < n; ++j) sigma[j] = 1.0;
    manta_rng_block(manta_rng_key(seed), block, n, sigma, out);
    for (j = 0; j < n; ++j) printf("%a\n", out[j]);
    return 0;
}
"""

CASES = [(0, 0, 7), (1, 1, 18), (-5, 3, 18), (2**31 - 1, 10**6, 5), (-2**31, 2**40, 3),
         (12345, 999, 64)]


@pytest.fixture(scope="module")
def program(tmp_path_factory):
    from fmu.build import compiler
    folder = tmp_path_factory.mktemp("rng")
    from fmu.codegen import rng_header
    (folder / "manta_rng.h").write_text(rng_header())
    (folder / "main.c").write_text(_PROGRAM)
    subprocess.run([compiler(), "-O2", "-ffp-contract=off", "-I.", "main.c", "-o", "rng",
                    "-lm"], cwd=folder, check=True)
    return folder / "rng"


@pytest.mark.parametrize("seed,block,n", CASES)
def test_c_generator_matches_python(program, seed, block, n):
    out = subprocess.run([str(program), str(seed), str(block), str(n)], capture_output=True,
                         text=True, check=True).stdout.split()
    got = np.array([float.fromhex(v) for v in out])
    want = rng.normals(seed, block, n)
    np.testing.assert_allclose(got, want, rtol=4e-16, atol=0)  # libm rounding at most
    assert np.mean(got == want) > 0.9, np.mean(got == want)
