"""The one executor protocol (manta.runtime.kernel.Kernel): every kernel declares its buffers,
`evaluate`, `commit` and `fill_noise` (nothing is probed), and each one's noise is the copies'
streams of manta.runtime.rng, the numbers the reference NoiseDriver draws."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Sim
from manta.runtime import rng
from manta.runtime.backend import checked_step, compiler
from manta.runtime.kernel import Buffers, MapKernel, StepKernel
from manta.stepping.noise import NoiseDriver
from quadrotor import build

_NEEDS_CC = pytest.mark.skipif(compiler() is None, reason="no C compiler: apt-get install gcc")
_MEMBERS = ("t", "x", "u", "w", "p", "x_next", "y", "check", "evaluate", "commit", "fill_noise")


@pytest.fixture(scope="module")
def tick():
    return Sim(build(), 0.004).tick


def _kernels(tick):
    out = [StepKernel(checked_step(tick.step)), MapKernel(tick, 3, "vm")]
    if compiler() is not None:
        from manta.runtime import batch_kernel, c_step
        from manta.stepping.noise import noise_rates
        ctick = c_step.build(tick, sigma=tick.noise.component_sigmas(), w_rate=noise_rates(tick))
        out.append(c_step.CKernel(ctick, tick))
        out.append(batch_kernel.build(tick, 3)[0])
    return out


def test_every_executor_declares_the_whole_protocol(tick):
    for k in _kernels(tick):
        missing = [m for m in _MEMBERS if not hasattr(k, m)]
        assert not missing, (type(k).__name__, missing)


def test_fill_noise_is_each_copys_stream(tick):
    seeds = np.array([5, 6, 7], dtype=np.int64)
    sigma = tick.noise.component_sigmas()
    want = rng.normals_batch(seeds, 11, tick.noise.size) * sigma
    one = StepKernel(checked_step(tick.step))
    one.fill_noise(seeds[:1], 11, sigma)
    assert np.array_equal(one.w, NoiseDriver(tick.noise, seed=5).block(11))
    for k in _kernels(tick)[1:]:
        if k.w.ndim == 2:
            k.fill_noise(seeds, 11, sigma)
            # numpy's draws exactly; the C generator's up to libm's last bit (its tail's log)
            assert np.allclose(k.w, want, rtol=1e-12, atol=0), type(k).__name__


def test_evaluate_is_the_checked_step(tick):
    k = StepKernel(checked_step(tick.step))
    k.x[:] = tick.state.defaults()
    k.u[:] = 0.6
    k.evaluate()
    x_next, y, check = (np.asarray(v).reshape(-1) for v in checked_step(tick.step)(
        0.0, tick.state.defaults(), np.full(tick.inputs.size, 0.6), np.zeros(tick.noise.size),
        tick.params.defaults()))
    assert np.array_equal(k.x_next, x_next) and np.array_equal(k.y, y)
    assert k.check[0] == check[0]
    k.commit(None)
    assert np.array_equal(k.x, x_next)


def test_buffers_refuse_to_be_stepped(tick):
    b = Buffers(tick, who="EKF")
    assert np.array_equal(b.x, tick.state.defaults()) and b.u.shape == (tick.inputs.size,)
    with pytest.raises(TypeError, match="EKF: its buffers have no step of their own"):
        b.evaluate()
