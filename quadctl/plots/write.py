"""Every figure that applies to a set of flights, written as PNG files."""

from __future__ import annotations

from pathlib import Path

from quadctl.atomic import atomic_path
from quadctl.plots.entries import Results, to_entries
from quadctl.plots.estimators import plot_adaptive, plot_disturbances, plot_saturation
from quadctl.plots.inputs import plot_input_comparison, plot_inputs
from quadctl.plots.style import ADAPTIVE_SIGNALS, DISTURBANCE_SIGNALS, DPI, SATURATION_SIGNALS
from quadctl.plots.tracking import plot_attitude, plot_position, plot_tracking_3d


FORMATS = ("png", "pdf", "svg")


def write_figures(results: Results, out_dir: str | Path, *, prefix: str = "", format: str = "png", dpi: int | None = None) -> list[Path]:
    """Write every figure that applies as ``<out_dir>/<prefix><name>.<format>`` and return the paths.

    ``format``: png (default), pdf or svg (vector); ``dpi``: raster resolution (default 120; pdf and
    svg keep their vector lines and use it only for embedded images). Each file is written to a
    temporary name beside it and renamed into place.

    Always: tracking_3d, position, attitude, inputs (of the proposed method, else the first result).
    With several results: input_comparison. For the first result that has the signals (the proposed
    method first): saturation (delta, delta_hat), adaptive (L_hat), disturbances (d_hat).
    """
    from quadctl.errors import require

    require(format in FORMATS, "figure format", f"one of {', '.join(FORMATS)}", format)
    require(dpi is None or (isinstance(dpi, int) and 10 <= dpi <= 1200), "dpi", "an integer in [10, 1200]", dpi)
    entries = to_entries(results)
    collection = {e.key: e.result for e in sorted(entries, key=lambda e: e.order)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def has(needs: tuple[str, ...]) -> bool:
        return any(r.has_role(n) for r in collection.values() for n in needs)

    jobs = [
        ("tracking_3d", plot_tracking_3d),
        ("position", plot_position),
        ("attitude", plot_attitude),
        ("inputs", plot_inputs),
    ]
    if len(entries) > 1:
        jobs.append(("input_comparison", plot_input_comparison))
    if has(SATURATION_SIGNALS):
        jobs.append(("saturation", plot_saturation))
    if has(ADAPTIVE_SIGNALS):
        jobs.append(("adaptive", plot_adaptive))
    if has(DISTURBANCE_SIGNALS):
        jobs.append(("disturbances", plot_disturbances))

    paths = []
    for name, fn in jobs:
        fig = fn(collection)
        path = out / f"{prefix}{name}.{format}"
        try:
            with atomic_path(path) as tmp:
                fig.savefig(tmp, dpi=dpi or DPI, format=format)
        finally:
            fig.clear()
        paths.append(path)
    return paths
