"""What every PNG figure of the rig shares: a figure without pyplot, and a new file for it.

The figures are built on `matplotlib.figure.Figure` without pyplot: no global figure
registry to clean up, and one import fewer at start-up. A PNG is always a new file.
"""

from __future__ import annotations

from pathlib import Path


def free_png_path(run_path: Path) -> Path:
    """`<run>.png` beside the run file, or `<run>-2.png`, ...: never an existing file."""
    run_path = Path(run_path)
    candidate = run_path.with_suffix(".png")
    n = 2
    while candidate.exists() or candidate.is_symlink():
        candidate = run_path.with_name(f"{run_path.stem}-{n}.png")
        n += 1
    return candidate


def new_figure(*, layout: str | None = "constrained", **kwargs):
    """A figure not known to pyplot (Agg canvas), laid out by constrained layout unless
    told otherwise."""
    from matplotlib.figure import Figure

    return Figure(layout=layout, **kwargs)


def save_png(fig, png_path: Path) -> Path:
    """Write the figure to a new file: "x" refuses an existing one (also one made by
    another process since the name was chosen)."""
    png_path = Path(png_path)
    handle = open(png_path, "xb")  # noqa: SIM115 (an existing file: refused, left alone)
    try:
        with handle:  # the close writes too
            fig.savefig(handle, dpi=110, format="png")
    except BaseException:  # a full disk: no empty or half figure left under the name
        png_path.unlink(missing_ok=True)
        raise
    return png_path
