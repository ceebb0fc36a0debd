"""Writing figures: every figure the toolkit makes is saved as PNG and PDF side by side."""

from __future__ import annotations

import os

from . import checks

FORMATS = ("png", "pdf")


def save_figure(fig, folder, stem: str, dpi: int = 150) -> list[str]:
    """Save a matplotlib figure as ``folder/stem.png`` and ``folder/stem.pdf``.

    The folder is created if needed (an unwritable one is a ``ValueError`` naming it);
    the PNG is rasterised at ``dpi``.  Returns the two paths.
    """
    checks.folder("folder", folder)
    paths = []
    for ext in FORMATS:
        path = os.path.join(os.fspath(folder), f"{stem}.{ext}")
        fig.savefig(path, dpi=dpi if ext == "png" else None, bbox_inches="tight")
        paths.append(path)
    return paths
