"""The look shared by warpcat's figures (:mod:`warpcat.plotting`, :mod:`warpcat.static_heights`)."""
from __future__ import annotations

#: figure size [in] and resolution [dots per inch]: every PNG is 1200 x 540 pixels
FIGSIZE_IN = (10.0, 4.5)
DPI = 120
#: a colour per pantograph
PANTOGRAPH_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:cyan")
#: the contact wires' own forces (contact_force.png) and heights (static_heights.png): a colour per wire,
#: a line style per pantograph
WIRE_COLOURS = ("tab:green", "tab:purple", "tab:brown", "tab:olive", "tab:pink", "tab:cyan")
PANTOGRAPH_STYLES = ("-", (0, (4, 1.5)), (0, (1, 1)), (0, (6, 2, 1, 2)))


def new_figure(**subplots):
    """A matplotlib Figure on an Agg canvas (no display) of warpcat's size, and its axes
    (``fig.subplots(**subplots)``: one axes by default)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(**subplots)
