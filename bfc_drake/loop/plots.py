"""Figures of a run, after the paper's Figs. 3–5 (matplotlib's Agg canvas, no display needed).

Each figure is a `matplotlib.figure.Figure` on its own Agg canvas, not a pyplot figure (no
figure manager to create and close), with fixed margins instead of `tight_layout` (which
draws the figure once more to measure it): a run's figures cost a third of what they did.
"""

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

_SIZE_IN = (7, 3.5)
_DPI = 120
# Margins (fractions of the figure) that hold the axis labels, the tick labels of values up
# to five characters and a title line at _SIZE_IN.
_MARGINS = {"left": 0.11, "right": 0.98, "bottom": 0.14, "top": 0.91}


def _figure():
    fig = Figure(figsize=_SIZE_IN)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**_MARGINS)
    return fig, fig.add_subplot()


def _save(fig, ax, path) -> Path:
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=_DPI, pil_kwargs={"compress_level": 1})
    return Path(path)


def _pushes(ax, pushes):
    for p in pushes:
        ax.axvspan(p.start, p.start + p.duration, color="0.85", lw=0)


def com_error_plot(runs: dict, path: Path, pushes=(), title="CoM position error (x)") -> Path:
    """CoM x error vs time for one or several runs (Fig. 3 / Fig. 5). `runs`: label -> log."""
    fig, ax = _figure()
    _pushes(ax, pushes)
    for label, log in runs.items():
        ax.plot(log["t"], 1000 * log["com_error"][:, 0], label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("CoM x error (mm)")
    ax.set_title(title)
    return _save(fig, ax, path)


def cop_plot(runs: dict, contact: str, path: Path, half_size=None, pushes=(), axis=0) -> Path:
    """CoP of one contact along x (axis 0) or y (axis 1), in its contact frame (Fig. 4)."""
    fig, ax = _figure()
    _pushes(ax, pushes)
    for label, log in runs.items():
        names = list(log["contact_names"])
        if contact not in names:
            continue
        k = names.index(contact)
        ax.plot(log["t"], 1000 * log["cop"][:, k, axis], label=label)
    if half_size is not None:
        for s in (-1, 1):
            ax.axhline(1000 * s * half_size[axis], color="k", ls="--", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{contact} CoP {'xy'[axis]} (mm)")
    ax.set_title(f"{contact} CoP ({'xy'[axis]}), contact frame; dashed: sole edges")
    return _save(fig, ax, path)


def run_plots(log: dict, out_dir: Path, pushes=(), contact_half_sizes=None) -> list[Path]:
    """The standard figures of one run, into `out_dir/plots/`."""
    out = Path(out_dir) / "plots"
    out.mkdir(parents=True, exist_ok=True)
    paths = [com_error_plot({"run": log}, out / "com_error_x.png", pushes)]
    for name in np.asarray(log["contact_names"]).tolist():
        half = (contact_half_sizes or {}).get(name)
        paths.append(cop_plot({"run": log}, name, out / f"cop_x_{name}.png", half, pushes))
    return paths
