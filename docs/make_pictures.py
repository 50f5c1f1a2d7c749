"""Make the README's picture: `python docs/make_pictures.py` writes docs/quadrotor_run.png,
the plot `manta run examples/quadrotor.py` writes (the quadrotor's controller climbing to
2 m and hovering), small enough to keep in the repository."""
from __future__ import annotations

from pathlib import Path

from manta import load_model
from manta.view.plot import plot_run

ROOT = Path(__file__).resolve().parents[1]
PNG = ROOT / "docs" / "quadrotor_run.png"


def main() -> None:
    model = load_model(ROOT / "examples" / "quadrotor.py")
    traj = model.run(10.0, dt=0.004, seed=0)
    plot_run(traj, PNG, title="manta run examples/quadrotor.py: 10 s under its controller",
             dpi=60)
    from PIL import Image  # matplotlib's own dependency: a 64-colour palette keeps it small
    Image.open(PNG).convert("RGB").quantize(64).save(PNG, optimize=True)
    print(f"wrote {PNG} ({PNG.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
