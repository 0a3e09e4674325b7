"""One figure style, rendered without pyplot and without touching the process's matplotlib
state: figures are :class:`matplotlib.figure.Figure` objects drawn on a
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg` (PNG) or the vector backends
(SVG, PDF) inside a :func:`matplotlib.rc_context`, so ``matplotlib.use`` and the global
rcParams are never changed.  Bytes are written by :func:`synth.deploy.writer.write_atomic`.

Sizes are publication sizes: :data:`COLUMN` (one column, 3.5 in) and :data:`PAGE` (two
columns, 7.16 in) wide, 8 pt text.  Math is mathtext in one style (``$\\omega$``,
``$\\mathrm{Re}\\,Z_s$``), never ASCII math.
"""
from __future__ import annotations

import io
from pathlib import Path

from ..errors import OutputError, OutputExistsError

#: Figure widths [in]: one column and a full page (two columns) of a paper.
COLUMN = 3.5
PAGE = 7.16
#: The file formats a figure can be written in (by the file name's suffix).
FORMATS = ("png", "svg", "pdf")

#: rcParams applied while a figure is built and rendered (never set globally).
STYLE = {
    "font.size": 8.0,
    "axes.titlesize": 8.0,
    "axes.labelsize": 8.0,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "mathtext.fontset": "dejavusans",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-4, 5),
    "svg.fonttype": "none",
    "svg.hashsalt": "synth",
    "pdf.fonttype": 42,
}


def figure_format(path) -> str:
    """The format of a figure file from its suffix: png, svg or pdf (else an
    :class:`synth.errors.OutputError` naming the file)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise OutputError(f"{Path(path).name}: a figure is written as .png, .svg or .pdf")
    return fmt


def styled(fn):
    """Decorator: build the figure inside ``rc_context(STYLE)`` (rcParams are read when an
    artist is made, so the whole drawing function runs in the context; nothing global changes)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kw):
        import matplotlib

        with matplotlib.rc_context(STYLE):
            return fn(*args, **kw)
    return wrapper


def check_figure_path(path, force: bool = False, field: str = "") -> Path:
    """Refuse a figure path before any work: an unknown suffix, or what
    :func:`synth.deploy.writer.check_output` refuses; the message starts with ``field``."""
    from ..deploy.writer import check_output

    try:
        figure_format(path)
        return check_output(path, force)
    except (OutputError, OutputExistsError) as e:
        if not field:
            raise
        raise type(e)(f"{field}: {e}") from None


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = PAGE, height: float | None = None,
               squeeze: bool = True, **subplot_kw):
    """A styled figure and its axes (``Figure.subplots``), no pyplot.  ``height``
    [in] defaults to 2.4 in per row."""
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(width, height if height is not None else 2.4 * nrows),
                     layout="constrained")
        axs = fig.subplots(nrows, ncols, squeeze=squeeze, **subplot_kw)
    return fig, axs


def figure_bytes(fig, fmt: str = "png", dpi: int = 200) -> bytes:
    """``fig`` rendered in memory as ``fmt`` (png, svg, pdf) bytes; no file is opened.
    SVG and PDF carry no creation date, so equal figures give equal bytes."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}")
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    buf = io.BytesIO()
    meta = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
    with matplotlib.rc_context(STYLE):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
    return buf.getvalue()


def svg_inline(fig) -> str:
    """``fig`` as an SVG element for an HTML page (the XML prolog and DOCTYPE dropped)."""
    text = figure_bytes(fig, "svg").decode("utf-8")
    return text[text.index("<svg"):]


def write_figure(fig, path, force: bool = False, dpi: int = 200) -> Path:
    """Write ``fig`` to ``path`` in the format its suffix names, through
    :func:`synth.deploy.writer.write_atomic` (no link followed, no partial file)."""
    from ..deploy.writer import write_atomic

    fmt = figure_format(path)
    write_atomic(path, figure_bytes(fig, fmt, dpi), force)
    return Path(path)


#: SI prefixes a plotted quantity may take (:func:`si_scale`).
PREFIXES = ((1e-9, "n"), (1e-6, "\N{MICRO SIGN}"), (1e-3, "m"), (1.0, ""), (1e3, "k"),
            (1e6, "M"), (1e9, "G"), (1e12, "T"))


def si_scale(values, unit: str) -> tuple[float, str]:
    """``(factor, unit')``: the SI prefix that puts the largest finite ``|values|`` (in
    ``unit``) in [1, 1000), e.g. 2.5e7 N m -> (1e-6, "MN m"); the prefix goes on the first
    word of ``unit``.  So an axis needs no offset or x 1e7 multiplier.  All zero or none
    finite: ``(1, unit)``."""
    import numpy as np

    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    peak = float(v.max()) if v.size else 0.0
    if peak == 0.0:
        return 1.0, unit
    scale, prefix = PREFIXES[0]
    for s, p in PREFIXES:
        if peak >= s:
            scale, prefix = s, p
    return 1.0 / scale, prefix + unit


def plain_axis(ax, axis: str = "y") -> None:
    """Tick labels as plain numbers: no offset and no ``x 1eN`` text beside the axis
    (a linear axis; values scaled by :func:`si_scale` need none)."""
    from matplotlib.ticker import ScalarFormatter

    f = ScalarFormatter(useOffset=False)
    f.set_scientific(False)
    getattr(ax, f"{axis}axis").set_major_formatter(f)
