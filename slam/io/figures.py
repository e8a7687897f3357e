"""A matplotlib figure written as a PNG atomically, then closed: every picture the tools write."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from slam.io.atomic import atomic_path  # noqa: E402


def save_figure(fig: plt.Figure, path: Path, dpi: int = 130, tight: bool = True) -> None:
    """`tight` crops the figure to what is drawn (labels, a colour bar outside the axes)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight" if tight else None, format="png")
    plt.close(fig)
