"""Drawing a certified region of attraction on the sampled region's axes.

The sampled sweep (:func:`drake_vs.analysis.region.plot_region`) plots rotation about the optical
axis (deg) against the depth ratio; the certified set's slice in that plane (tilt and offsets
zero) is the ellipse ``{(roll, ratio) : V(x(roll, ratio)) <= rho}``.
"""

from __future__ import annotations

import numpy as np

from drake_vs.analysis.certificate import RegionCertificate

CONVERGED_COLOR = "#2ca02c"
OTHER_COLOR = "#d62728"


def certified_slice(certificate: RegionCertificate, points: int = 361) -> tuple[np.ndarray, np.ndarray]:
    """``(roll_deg, depth_ratio)`` (each (points,)) around the boundary of the certified set's slice."""
    # x is linear in y = (roll_deg, ratio - 1): x = B y, columns = one degree of roll, one unit of ratio.
    B = np.stack([certificate.slice_coordinates(1.0, 1.0)[0], certificate.slice_coordinates(0.0, 2.0)[0]], axis=1)
    L = np.linalg.cholesky(B.T @ certificate.P @ B)
    phi = np.linspace(0.0, 2.0 * np.pi, points)
    y = np.sqrt(certificate.rho) * np.linalg.solve(L.T, np.stack([np.cos(phi), np.sin(phi)]))
    return y[0], 1.0 + y[1]


def draw_certified_slice(ax, certificate: RegionCertificate, color: str = "k", label: str | None = "certified",
                         **style) -> None:
    """Draw the slice's boundary on matplotlib axes ``ax`` (roll deg on x, depth ratio on y), e.g.
    on a panel of :func:`drake_vs.analysis.region.plot_region`."""
    roll, ratio = certified_slice(certificate)
    style = {"lw": 1.8, **style}
    ax.plot(roll, ratio, color=color, label=label, **style)
    ax.fill(roll, ratio, color=color, alpha=0.08, lw=0)


def plot_certified_region(certificates, path, sweep=None, title: str = "") -> None:
    """One panel per certificate (its depth mode): the certified slice, over the sampled sweep's
    runs of that depth mode if ``sweep`` (a :class:`drake_vs.analysis.region.SweepResult`) is given
    (grid runs as squares, random runs as dots; green converged, red not)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    certificates = list(certificates)
    fig, axes = plt.subplots(1, len(certificates), figsize=(5.2 * len(certificates), 4.6), squeeze=False,
                             sharey=True)
    for ax, cert in zip(axes[0], certificates):
        mode = cert.dynamics.depth_mode
        if sweep is not None:
            rows = [r for r in sweep.records if r.depth_mode == mode]
            for grid, marker, size in ((True, "s", 70), (False, "o", 14)):
                for ok, color, name in ((True, CONVERGED_COLOR, "converged"), (False, OTHER_COLOR, "not converged")):
                    sel = [r for r in rows if r.grid == grid and (r.run_class == "converged") == ok]
                    if sel:
                        ax.scatter([r.perturbation.roll_deg for r in sel], [r.perturbation.depth_ratio for r in sel],
                                   c=color, marker=marker, s=size, edgecolors="none",
                                   label=f"{name} ({'grid' if grid else 'random'})")
        draw_certified_slice(ax, cert)
        lo, hi = cert.depth_ratio_interval
        ax.set_title(f"depth = {mode}: certified roll <= {cert.max_roll_deg:.1f} deg, ratio [{lo:.2f}, {hi:.2f}]",
                     fontsize=9)
        ax.set_xlabel("rotation about the optical axis (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[0][0].set_ylabel("initial depth / desired depth")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
