"""The one progress bar of quadctl's long work: flights, figures, recordings, video frames.

A tqdm bar on stderr (stdout stays the command's result), drawn only when ``show`` is true and stderr
is a terminal: logs, pipes and tests see nothing. Bars left behind are cleared when they close
(``leave=False``); the command then lists what it wrote. Nested bars (a video's frames inside
``reproduce``'s outputs) stack below the open ones, which tqdm does by itself.
"""

from __future__ import annotations

import sys


def progress_bar(total: int, what: str, *, unit: str, show: bool = True):
    """A bar of ``total`` steps counted in ``unit`` (e.g. "flight"), labelled ``what`` (e.g. "reproduce:
    flights"); a disabled bar (every call a no-op) unless ``show`` and stderr is a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, desc=what, unit=unit, file=sys.stderr, disable=not (show and sys.stderr.isatty()), leave=False, dynamic_ncols=True)


__all__ = ["progress_bar"]
