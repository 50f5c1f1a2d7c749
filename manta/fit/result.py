"""FitResult: estimates and standard errors by parameter name, residuals, and their plots."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class FitResult:
    """`estimates` and `stderr` are dicts by parameter name (floats for scalars, arrays for
    vectors); `covariance` is the parameters' joint covariance (the tick's parameter order,
    `names`). `residuals[output]` is a list (one per record) of (t, residual) arrays, in the
    output's units, at the samples used. `chi2_dof` is the whitened cost per degree of freedom
    (about 1 when the model and the noise declarations fit the data)."""

    estimates: dict[str, Any]
    stderr: dict[str, Any]
    covariance: np.ndarray
    names: tuple[str, ...]
    chi2_dof: float
    nfev: int
    success: bool
    message: str
    residuals: dict[str, list[tuple[np.ndarray, np.ndarray]]] = field(repr=False,
                                                                       default_factory=dict)
    sigma: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    def summary(self) -> str:
        lines = [f"fit: {'converged' if self.success else 'NOT converged'} after {self.nfev} "
                 f"evaluations ({self.message}); chi2/dof = {self.chi2_dof:.3f}"]
        for k in self.names:
            est, se = np.atleast_1d(self.estimates[k]), np.atleast_1d(self.stderr[k])
            vals = ", ".join(f"{e:.6g} +- {s:.2g}" for e, s in zip(est, se))
            lines.append(f"  {k} = {vals}")
        return "\n".join(lines)

    def plot(self, path: str | Path) -> Path:
        """Residual plots (time series and whitened histogram per output) written to `path`."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        names = list(self.residuals)
        fig, axes = plt.subplots(max(len(names), 1), 2, figsize=(11, 2.6 * max(len(names), 1)),
                                 squeeze=False)
        for row, name in enumerate(names):
            ax_t, ax_h = axes[row]
            white = []
            for t, r in self.residuals[name]:
                ax_t.plot(t, r, ".", ms=1.5)
                white.append((r / self.sigma[name]).reshape(-1))
            ax_t.set_ylabel(f"{name}\nresidual")
            w = np.concatenate(white) if white else np.zeros(0)
            ax_h.hist(w, bins=60, density=True, alpha=0.7, label="whitened residuals")
            g = np.linspace(-4, 4, 200)
            ax_h.plot(g, np.exp(-g * g / 2) / np.sqrt(2 * np.pi), "k", label="N(0, 1)")
            ax_h.legend(fontsize=7)
        axes[-1][0].set_xlabel("t (s)")
        fig.suptitle(self.summary().splitlines()[0], fontsize=9)
        fig.tight_layout()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return path
