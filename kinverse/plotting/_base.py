"""What every figure module of :mod:`kinverse.plotting` shares (internal).

matplotlib is imported inside each function: ``import kinverse.plotting`` works without it.
"""

from __future__ import annotations

import os
import pathlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._io import write_atomic
from kinverse._validate import positive_int, real_array
from kinverse.exceptions import InputError, require

__all__ = ["matplotlib", "new_axes", "positions", "require_fields", "save_figure", "series", "shade_outside"]


def matplotlib() -> Any:
    """matplotlib with its Figure class (no pyplot), or MissingDependencyError with the fix."""
    require("matplotlib.figure", "plot")
    import matplotlib as mpl

    return mpl


def new_axes(ax: Any, projection: str | None = None, figsize: tuple[float, float] = (7.0, 4.0)) -> Any:
    mpl = matplotlib()
    if ax is not None:
        return ax
    fig = mpl.figure.Figure(figsize=figsize, layout="constrained")
    return fig.add_subplot(projection=projection)


def series(t: ArrayLike, values: ArrayLike, what: str) -> tuple[np.ndarray, np.ndarray]:
    t_arr = real_array(t, "t (times [s])", finite=False)
    v = real_array(values, what, finite=False)
    if t_arr.ndim != 1 or t_arr.size == 0:
        raise InputError(f"t must be a non-empty 1-D array of times [s], got shape {t_arr.shape}")
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != t_arr.size:
        raise InputError(f"{what} must have shape ({t_arr.size},) or ({t_arr.size}, k) to match t, "
                         f"got {v.shape}")
    return t_arr, v


def positions(x: ArrayLike, what: str = "path") -> np.ndarray:
    """Positions (N, 3) [m] from poses (N, 4, 4) or positions (N, 3)."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        return arr[:, :3, 3]
    if arr.ndim == 2 and arr.shape[1] == 3:
        return arr
    raise InputError(f"{what} must be poses (N, 4, 4) or positions (N, 3), got shape {arr.shape}")


def shade_outside(ax: Any, lower: float, upper: float, values: np.ndarray, color: str = "tab:red") -> None:
    """Shade the band beyond each finite limit, so a reader sees where the joint may not go."""
    finite = values[np.isfinite(values)]
    lo_data = float(finite.min()) if finite.size else 0.0
    hi_data = float(finite.max()) if finite.size else 1.0
    span_lo = min(lo_data, lower if np.isfinite(lower) else lo_data)
    span_hi = max(hi_data, upper if np.isfinite(upper) else hi_data)
    margin = 0.1 * max(span_hi - span_lo, 1e-3)
    if np.isfinite(lower):
        ax.axhspan(span_lo - margin, lower, color=color, alpha=0.15, linewidth=0)
        ax.axhline(lower, color=color, linewidth=0.8)
    if np.isfinite(upper):
        ax.axhspan(upper, span_hi + margin, color=color, alpha=0.15, linewidth=0)
        ax.axhline(upper, color=color, linewidth=0.8)
    ax.set_ylim(span_lo - margin, span_hi + margin)



def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 100) -> pathlib.Path:
    """Write a figure to ``path`` (format from its extension) through a temporary file.

    Returns:
        The final path.

    Raises:
        InputError: if ``fig`` is not a matplotlib figure, the extension names no format
            matplotlib writes, or the folder of ``path`` is missing or not writable.
    """
    if not callable(getattr(fig, "savefig", None)):
        raise InputError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    final = pathlib.Path(path)
    fmt = final.suffix.lstrip(".").lower() or "png"
    formats = fig.canvas.get_supported_filetypes()
    if fmt not in formats:
        raise InputError(f"cannot save a figure as {final.name!r}: matplotlib writes {sorted(formats)}, "
                         f"not {fmt!r}")
    dots = positive_int(dpi, "dpi")
    try:
        return write_atomic(final, lambda temporary: fig.savefig(temporary, format=fmt, dpi=dots))
    except OSError as exc:
        raise InputError(f"cannot write figure {str(final)!r}: {exc.strerror or exc}") from None


def require_fields(result: object, fields: tuple[str, ...], what: str) -> None:
    """InputError unless ``result`` has every attribute in ``fields`` (``what`` names the expected kind)."""
    missing = [name for name in fields if not hasattr(result, name)]
    if missing:
        raise InputError(f"result must be {what}, got {type(result).__name__} (it has no {', '.join(missing)})")

