"""Shared helpers of the camera tests: a two-craft world, output evaluation, and an independent
numpy pinhole (scipy rotations) and brute-force ellipsoid projection to check against."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation as SciRot

from manta import Craft, World
from manta.parts import Mass, OpticalSource

MOI = (0.1, 0.1, 0.1)


def world_with(camera, *, semi_axes=(0.6, 0.4, 0.25), target_position=(10.0, 0.0, 0.0),
               mount=None):
    """A world: craft 'rig' carrying `camera` (on `mount` if given, else on the root) and a
    craft 'drone' carrying OpticalSource 'body' of `semi_axes` at its origin."""
    w = World()
    rig = w.add(Craft("rig"))
    rig.add(Mass("m", mass=1.0, moi=MOI))
    (mount or rig.root).add(camera)
    if mount is not None:
        rig.add(mount)
    drone = w.add(Craft("drone", position=target_position))
    drone.add(Mass("m", mass=1.0, moi=MOI))
    drone.add(OpticalSource("body", semi_axes=semi_axes, label=3))
    return w


def outputs_at(tick, state: dict) -> dict:
    """The tick's outputs (noise at zero) at the default state updated by `state`."""
    x = tick.state.pack(state, base=tick.state.defaults())
    y = tick.outputs(0.0, x, tick.inputs.defaults(), np.zeros(tick.noise.size),
                     tick.params.defaults())
    return {k: float(np.ravel(v)[0]) for k, v in tick.output.unpack(np.array(y).ravel()).items()}


def random_quat(rng) -> np.ndarray:
    """A uniformly random attitude as manta's (w, x, y, z)."""
    x, y, z, w = SciRot.random(random_state=rng).as_quat()
    return np.array([w, x, y, z])


def matrix(q_wxyz) -> np.ndarray:
    w, x, y, z = q_wxyz
    return SciRot.from_quat([x, y, z, w]).as_matrix()


def pixel(p_cam, fx, fy, cx, cy) -> np.ndarray:
    """(u, v) of camera-frame points (..., 3): x forward, u right = -y, v down = -z."""
    p = np.asarray(p_cam, dtype=float)
    return np.stack([cx - fx * p[..., 1] / p[..., 0], cy - fy * p[..., 2] / p[..., 0]], -1)


def _surface(theta, phi):
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta) + 0 * phi], -1)


def brute_force_box(centre, R_body, semi_axes, cam_pos, R_cam, intr, *, zooms=14):
    """(umin, vmin, umax, vmax) of the projected ellipsoid surface by brute force: project a
    dense (theta, phi) grid of surface points, then zoom a fine grid in on each extreme."""
    D = np.diag(semi_axes)

    def uv(theta, phi):
        X = centre + _surface(theta, phi) @ (R_body @ D).T
        return pixel((X - cam_pos) @ R_cam, *intr)

    th, ph = np.meshgrid(np.linspace(0, np.pi, 401), np.linspace(0, 2 * np.pi, 801),
                         indexing="ij")
    coarse = uv(th, ph)
    out = []
    for comp, sign in ((0, -1), (1, -1), (0, 1), (1, 1)):
        vals = sign * coarse[..., comp]
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        t0, p0, half = th[i, j], ph[i, j], np.pi / 200
        best = vals[i, j]
        for _ in range(zooms):
            g_t, g_p = np.meshgrid(np.linspace(t0 - half, t0 + half, 41),
                                   np.linspace(p0 - half, p0 + half, 41), indexing="ij")
            v = sign * uv(g_t, g_p)[..., comp]
            k = np.unravel_index(np.argmax(v), v.shape)
            t0, p0, best = g_t[k], g_p[k], v[k]
            half /= 6
        out.append(sign * best)
    umin, vmin, umax, vmax = out
    return umin, vmin, umax, vmax
