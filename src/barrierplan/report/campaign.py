"""Campaign figures: histograms of min h0 (eq. 13) and obstacle clearance over the runs.

Algorithms return data; this module only draws it from the per-run columns of a campaign.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_COLORS = {"random": "#1f77b4", "worst_case": "#d62728"}


def plot_campaign(path, min_h0, clearance, family, *, title: str = "") -> Path:
    """Write a two-panel PNG: histograms of min h0 and of the min clearance to obstacles, per wind family.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    min_h0, clearance : arrays (N,)
        Per run: the smallest logged h0 and the smallest distance to an obstacle region, m.
    family : array (N,) of str
        The wind family of each run ("random", "worst_case").
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    min_h0, clearance, family = np.asarray(min_h0, float), np.asarray(clearance, float), np.asarray(family)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, values, label in ((axes[0], min_h0, r"min$_t\, h_0$ per run"),
                              (axes[1], clearance, "min clearance to obstacles per run [m]")):
        finite = values[np.isfinite(values)]
        bins = np.linspace(finite.min(), finite.max(), 41) if finite.size and np.ptp(finite) > 0 else 20
        for fam in sorted(set(family.tolist())):
            v = values[(family == fam) & np.isfinite(values)]
            if v.size:
                ax.hist(v, bins=bins, alpha=0.6, color=_COLORS.get(fam, "#7f7f7f"),
                        label=f"{fam} ({v.size} runs)")
        ax.axvline(0.0, color="k", lw=1.0, ls="--")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
