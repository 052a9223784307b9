"""Every figure that applies to a set of flights, written as PNG files."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from quadctl.atomic import atomic_path
from quadctl.plots.entries import Results, to_entries
from quadctl.plots.estimators import plot_adaptive, plot_disturbances, plot_saturation
from quadctl.plots.inputs import plot_input_comparison, plot_inputs
from quadctl.plots.style import ADAPTIVE_SIGNALS, DISTURBANCE_SIGNALS, DPI, SATURATION_SIGNALS
from quadctl.plots.tracking import plot_attitude, plot_position, plot_tracking_3d
from quadctl.registry import Registry

FORMATS = ("png", "pdf", "svg")


@dataclass(frozen=True)
class FigureKind:
    """A figure ``write_figures`` writes and ``FlightResult.plot(name)`` draws: ``draw(results)`` returns
    it; ``needs``: signal roles of which some flight must declare one (else it is not written);
    ``several``: written only for more than one flight (a comparison)."""

    draw: Callable[[Results], Figure]
    needs: tuple[str, ...] = ()
    several: bool = False


#: The figures by name, in the order they are written; register more (or install them under the
#: entry-point group ``quadctl.figures``) and ``write_figures`` and ``plot`` draw them too.
FIGURES: Registry[FigureKind] = Registry("figure")
for _name, _kind in (
    ("tracking_3d", FigureKind(plot_tracking_3d)),
    ("position", FigureKind(plot_position)),
    ("attitude", FigureKind(plot_attitude)),
    ("inputs", FigureKind(plot_inputs)),
    ("input_comparison", FigureKind(plot_input_comparison, several=True)),
    ("saturation", FigureKind(plot_saturation, needs=SATURATION_SIGNALS)),
    ("adaptive", FigureKind(plot_adaptive, needs=ADAPTIVE_SIGNALS)),
    ("disturbances", FigureKind(plot_disturbances, needs=DISTURBANCE_SIGNALS)),
):
    FIGURES.register(_name, _kind)


def plot(results: Results, kind: str = "position") -> Figure:
    """The figure ``kind`` (a name of :data:`FIGURES`) of one flight or several, on its own canvas."""
    return FIGURES.get(kind).draw(results)


def write_figures(results: Results, out_dir: str | Path, *, prefix: str = "", format: str = "png", dpi: int | None = None) -> list[Path]:
    """Write every figure that applies as ``<out_dir>/<prefix><name>.<format>`` and return the paths.

    ``format``: png (default), pdf or svg (vector); ``dpi``: raster resolution (default 120; pdf and
    svg keep their vector lines and use it only for embedded images). Each file is written to a
    temporary name beside it and renamed into place.

    Every figure of :data:`FIGURES` that applies: tracking_3d, position, attitude, inputs (of the
    proposed method, else the first result); with several results input_comparison; for the first
    result that has the signals (the proposed method first): saturation (delta, delta_hat), adaptive
    (L_hat), disturbances (d_hat).
    """
    from quadctl.errors import require

    require(format in FORMATS, "figure format", f"one of {', '.join(FORMATS)}", format)
    require(dpi is None or (isinstance(dpi, int) and 10 <= dpi <= 1200), "dpi", "an integer in [10, 1200]", dpi)
    entries = to_entries(results)
    collection = {e.key: e.result for e in sorted(entries, key=lambda e: e.order)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def applies(kind: FigureKind) -> bool:
        if kind.several and len(entries) < 2:
            return False
        return not kind.needs or any(r.has_role(n) for r in collection.values() for n in kind.needs)

    paths = []
    for name, kind in FIGURES.items():
        if not applies(kind):
            continue
        fig = kind.draw(collection)
        path = out / f"{prefix}{name}.{format}"
        try:
            with atomic_path(path) as tmp:
                fig.savefig(tmp, dpi=dpi or DPI, format=format)
        finally:
            fig.clear()
        paths.append(path)
    return paths
