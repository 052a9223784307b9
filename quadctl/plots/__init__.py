"""The paper's figures (Wei & Jiang 2023, Figs. 4-10) drawn from :class:`FlightResult` objects, as PNGs.

Every ``plot_*`` function returns a :class:`matplotlib.figure.Figure` built on the non-interactive Agg
canvas (no pyplot, no global backend switch), so it is safe in scripts, tests and worker processes.
matplotlib is imported by this package only: ``import quadctl`` never loads it.

Multi-result figures (the comparisons of Figs. 4a, 5, 6b, 8a, 9, 10b) take a dict ``label -> result``
or a list of results (labelled by controller name). Single-result figures (Figs. 4b, 6a, 7, 8b, 10a)
take one result, or a collection from which they pick the proposed method (else the first result that
has the signals they need). Signals a controller does not have (a PID has no ``d_hat_*``, ``L_hat_*``,
``delta_*``) are skipped; a figure with nothing to draw says so in its middle instead of raising.
Diverged flights are drawn up to their failure, marked with a cross, and flagged in the legend.

==========================  =================================================  ===============
function                    content                                            paper
==========================  =================================================  ===============
plot_tracking_3d(results)   3-D path and reference                             Fig. 4a / 8a
plot_position(results)      x, y, z against reference, and their errors        Fig. 5a / 9a
plot_attitude(results)      phi, theta, psi against phi_d, theta_d, psi_d      Fig. 5b / 9b
plot_inputs(result)         U1..U4 applied, eq. (76) limits, unsaturated U*    Fig. 6a / 10a
plot_input_comparison(rs)   U2..U4 across methods                              Fig. 6b / 10b
plot_saturation(result)     saturation errors delta and compensation delta^    Fig. 7a, 7b
plot_adaptive(result)       adaptive estimates L^                              Fig. 7c, 7d
plot_disturbances(result)   observed d^ against the true disturbances          Fig. 4b / 8b
write_figures(rs, out_dir)  every figure that applies, as PNG files
plot(rs, kind)              the figure of that name (FIGURES), as result.plot
==========================  =================================================  ===============

The figures read a flight through the :class:`Flight` protocol, never through ``quadctl.result``, so
``FlightResult.plot(kind)`` can draw itself with them without an import circle.
"""

from __future__ import annotations

from quadctl.plots.entries import Flight, Results  # noqa: F401 - the argument types
from quadctl.plots.estimators import plot_adaptive, plot_disturbances, plot_saturation
from quadctl.plots.inputs import plot_input_comparison, plot_inputs
from quadctl.plots.style import DPI, FIGSIZE, PROPOSED
from quadctl.plots.tracking import plot_attitude, plot_position, plot_tracking_3d
from quadctl.plots.write import FIGURES, FigureKind, plot, write_figures

__all__ = [
    "FIGSIZE",
    "DPI",
    "PROPOSED",
    "plot_tracking_3d",
    "plot_position",
    "plot_attitude",
    "plot_inputs",
    "plot_input_comparison",
    "plot_saturation",
    "plot_adaptive",
    "plot_disturbances",
    "write_figures",
    "plot",
    "FIGURES",
    "FigureKind",
    "Flight",
]
