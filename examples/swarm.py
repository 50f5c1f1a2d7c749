"""A swarm: N of the example quadrotors (PX4's none_iris) on a grid, in one world, one tick.

    python examples/swarm.py --n 9             # all climb 2 m and hover (Sim); out/swarm.png
    MANTA_SWARM_N=4 manta sitl examples/swarm.py          # four PX4s: px4 -i 0 .. px4 -i 3

Craft k is `quad<k>`, at grid row k // cols, column k % cols (`--spacing` metres apart, cols =
ceil(sqrt(N))), standing on its landing legs above one ground plane, as PX4 needs to arm. Each
has the example's rotors, IMU, magnetometer and 10 Hz position sensor, so `manta sitl` infers
every craft's mapping and serves craft k on port 4560 + k (PX4) or 9002 + 10 k (ArduPilot). The
whole swarm is one traced world: one call of its tick steps every craft.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor as q  # noqa: E402

from manta import World  # noqa: E402

DEFAULT_N = 4
SPACING = 3.0       # m between neighbours: well clear of each other's rotors


def grid(n: int, spacing: float = SPACING) -> list[tuple[float, float]]:
    """East, north of craft k: row-major on a square-ish grid centred on the origin."""
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    return [((k % cols - (cols - 1) / 2) * spacing, (k // cols - (rows - 1) / 2) * spacing)
            for k in range(n)]


def build(noise: bool = True, n: int | None = None, ground: bool = True,
          spacing: float = SPACING) -> World:
    """N quadrotors (default $MANTA_SWARM_N or 4) named quad0..quad<N-1> on a grid."""
    n = _count(n)
    world = q.environment(ground=ground)
    for k, (east, north) in enumerate(grid(n, spacing)):
        q.add_quadrotor(world, f"quad{k}", position=(east, north, 0.0), noise=noise, legs=ground)
    return world


def _count(n: int | None) -> int:
    if n is None:
        text = os.environ.get("MANTA_SWARM_N", str(DEFAULT_N))
        try:
            n = int(text)
        except ValueError:
            raise ValueError(f"MANTA_SWARM_N={text!r}: pass a whole number of quadrotors >= 1") \
                from None
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"swarm: n = {n!r} quadrotors; pass a whole number >= 1")
    return n


def climb_and_hover(sim, n: int, duration: float = 6.0):
    """Every craft climbs 2 m after 1 s and hovers, by examples/quadrotor.py's altitude loop."""
    names = [f"quad{k}" for k in range(n)]

    def command(t, outputs):
        out = {}
        for c in names:
            z = sim.state[f"{c}.position"][2]
            vz = sim.state[f"{c}.velocity"][2]
            target = 2.0 if t > 1.0 else 0.0
            thrust = q.MASS * (q.G + 4.0 * (target - z) - 3.0 * vz)
            u = min(max(math.sqrt(max(thrust, 0.0) / (4 * q.MAX_THRUST)), 0.0), 1.0)
            out.update({f"{c}.{r}.throttle": u for r, *_ in q.ROTORS})
        return out

    return sim.run(duration, inputs=command)


def main(argv: list[str] | None = None) -> None:
    from manta import Sim
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=DEFAULT_N, help="how many quadrotors")
    ap.add_argument("--out", default="out", help="folder for the plot")
    args = ap.parse_args(argv)
    sim = Sim(build(n=args.n, ground=False), dt=0.004, seed=1)
    traj = climb_and_hover(sim, args.n)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    png = plot(traj, args.n, out / "swarm.png")
    finals = [traj[f"quad{k}.position"][-1, 2] for k in range(args.n)]
    print(f"{args.n} quadrotors; final altitudes {min(finals):.3f}..{max(finals):.3f} m; "
          f"plot {png}")


def plot(traj, n: int, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    for k in range(n):
        p = traj[f"quad{k}.position"]
        ax[0].plot(traj.t, p[:, 2], lw=1)
        ax[1].plot(p[:, 0], p[:, 1], "o", ms=4)
    ax[0].set_xlabel("t (s)")
    ax[0].set_ylabel("altitude (m)")
    ax[1].set_xlabel("east (m)")
    ax[1].set_ylabel("north (m)")
    ax[1].set_aspect("equal")
    fig.suptitle(f"manta swarm: {n} quadrotors, one world, one tick")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
