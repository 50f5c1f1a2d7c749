"""Camera noise channels: sigma 0 adds nothing (byte-identical graph), sigma > 0 adds one white
channel per component with R = sigma^2, and the noise enters the components additively."""
from __future__ import annotations

import numpy as np
import pytest

from camera_probe import outputs_at, world_with
from manta.estimation import measurement
from manta.parts import BBoxCamera, CentroidCamera

BOX = ("xmin", "ymin", "xmax", "ymax")


class _NoNoiseBBox(BBoxCamera):
    """A camera with no noise machinery at all: never declares a channel."""

    def noise_declarations(self) -> dict:
        return {}


def _build(cam, **kw):
    w = world_with(cam, target_position=(9.0, 0.7, -0.4), **kw)
    return w, w.compile(0.01)


def test_camera_sigma_zero_graph_is_byte_identical():
    _, zero = _build(BBoxCamera("cam", bbox_sigma=0.0))
    _, none = _build(_NoNoiseBBox("cam"))
    _, again = _build(BBoxCamera("cam"))
    assert zero.noise.size == 0
    assert zero.step.serialize() == none.step.serialize()
    assert zero.outputs.serialize() == none.outputs.serialize()
    assert zero.step.serialize() == again.step.serialize()


def test_camera_sigma_zero_has_no_channels_and_no_R():
    cam = CentroidCamera("cc")
    w, tick = _build(cam)
    assert cam.noise_declarations() == {}
    assert not any(k.endswith("_noise_sigma") for k in vars(cam))
    with pytest.raises(ValueError, match="noise"):
        measurement.noise_R(w, tick, "rig.cc.drone_body_u")


def test_camera_noise_channel_per_component_with_R():
    cam = BBoxCamera("cam", bbox_sigma=2.5)
    w, tick = _build(cam)
    names = [f"rig.cam.drone_body_{c}_noise" for c in BOX]
    assert list(tick.noise.names) == names
    for n in names:
        assert tick.noise[n].sigma == pytest.approx([2.5])
    for c in BOX:
        assert getattr(cam, f"drone_body_{c}_noise_sigma") == 2.5
        assert cam.noise_R(f"drone_body_{c}_noise") == pytest.approx(6.25)
        R = measurement.noise_R(w, tick, f"rig.cam.drone_body_{c}")
        assert R == pytest.approx(np.array([[6.25]]))
    assert "rig.cam.drone_body_vis" in tick.output  # vis has no noise channel
    assert "drone_body_vis_noise" not in cam.noise_declarations()


def test_camera_noise_adds_to_the_components_only_when_visible():
    _, quiet = _build(CentroidCamera("cc"))
    _, noisy = _build(CentroidCamera("cc", pixel_sigma=1.0))
    x, u, p = noisy.state.defaults(), noisy.inputs.defaults(), noisy.params.defaults()

    def out(tick, w, state=None):
        xx = tick.state.pack(state or {}, base=x)
        y = np.array(tick.outputs(0.0, xx, u, w, p)).ravel()
        return tick.output.unpack(y)

    w = np.array([0.3, -1.2])
    clean, shifted = out(quiet, np.zeros(0)), out(noisy, w)
    assert shifted["rig.cc.drone_body_u"] == pytest.approx(clean["rig.cc.drone_body_u"] + 0.3)
    assert shifted["rig.cc.drone_body_v"] == pytest.approx(clean["rig.cc.drone_body_v"] - 1.2)
    assert shifted["rig.cc.drone_body_vis"] == 1.0
    behind = out(noisy, w, {"drone.position": (-9.0, 0.0, 0.0)})
    assert (behind["rig.cc.drone_body_u"], behind["rig.cc.drone_body_vis"]) == (0.0, 0.0)
    assert outputs_at(noisy, {})["rig.cc.drone_body_u"] == clean["rig.cc.drone_body_u"]


def test_camera_rate_is_output_metadata():
    _, tick = _build(CentroidCamera("cc", rate=15.0, pixel_sigma=1.0))
    for c in ("u", "v", "vis"):
        assert tick.output[f"rig.cc.drone_body_{c}"].rate == 15.0
    _, every = _build(CentroidCamera("cc"))
    assert every.output["rig.cc.drone_body_u"].rate is None


def test_camera_box_is_an_ekf_measurement_with_automatic_R():
    from manta.estimation import EKF
    w, tick = _build(BBoxCamera("cam", bbox_sigma=2.0))
    ekf = EKF(w, 0.01, backend="vm", P0=0.0)  # a known state: S is R alone
    truth = outputs_at(tick, {})
    for c in BOX:
        inn = ekf.update(f"rig.cam.drone_body_{c}", truth[f"rig.cam.drone_body_{c}"] + 1.0)
        assert inn.S == pytest.approx(np.array([[4.0]]))
        assert inn.residual == pytest.approx([1.0])
        assert inn.nis == pytest.approx(0.25)
