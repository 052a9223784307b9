"""Piecewise signals made of a constant plus sinusoids: the forms of the paper's eqs. (77)-(79).

Each piece holds on [start, next start); its value and its first two derivatives are exact closed
forms, so references have exact velocity and acceleration wherever the trajectory is smooth (inside
a piece). Constant pieces model waypoints (Table 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadctl.errors import ConfigError, require, require_finite


@dataclass(frozen=True)
class Sinusoid:
    """amplitude * sin(frequency * t + phase), t in seconds of flight time (not piece time)."""

    amplitude: float
    frequency: float  # rad/s
    phase: float = 0.0  # rad

    def __post_init__(self) -> None:
        require_finite("sinusoid amplitude", self.amplitude)
        require_finite("sinusoid frequency", self.frequency)
        require_finite("sinusoid phase", self.phase)


def cosine(amplitude: float, frequency: float, phase: float = 0.0) -> Sinusoid:
    """amplitude * cos(frequency t + phase) as a Sinusoid."""
    return Sinusoid(amplitude, frequency, phase + 0.5 * math.pi)


@dataclass(frozen=True)
class Piece:
    start: float  # s
    constant: float = 0.0
    sinusoids: tuple[Sinusoid, ...] = ()

    def __post_init__(self) -> None:
        require_finite("piece start", self.start)
        require_finite("piece constant", self.constant)

    def evaluate(self, t: np.ndarray, derivative: int) -> np.ndarray:
        out = np.full_like(t, self.constant if derivative == 0 else 0.0, dtype=float)
        for s in self.sinusoids:
            arg = s.frequency * t + s.phase
            w = s.frequency
            if derivative == 0:
                out += s.amplitude * np.sin(arg)
            elif derivative == 1:
                out += s.amplitude * w * np.cos(arg)
            else:
                out -= s.amplitude * w * w * np.sin(arg)
        return out


@dataclass(frozen=True)
class PiecewiseSignal:
    pieces: tuple[Piece, ...]

    def __post_init__(self) -> None:
        require(len(self.pieces) > 0, "pieces", "at least one piece", len(self.pieces))
        require(self.pieces[0].start == 0.0, "first piece start", "0 s", self.pieces[0].start)
        starts = [p.start for p in self.pieces]
        if any(b <= a for a, b in zip(starts, starts[1:])):
            raise ConfigError(f"piece starts must increase strictly, got {starts}")

    @classmethod
    def constant(cls, value: float) -> PiecewiseSignal:
        return cls((Piece(0.0, value),))

    @property
    def starts(self) -> tuple[float, ...]:
        return tuple(p.start for p in self.pieces)

    def evaluate(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Value (derivative 0), rate (1) or acceleration (2) at times t (exact inside each piece)."""
        t = np.asarray(t, dtype=float)
        if len(self.pieces) == 1:
            return self.pieces[0].evaluate(t, derivative)
        out = np.empty_like(t)
        starts = np.array(self.starts)
        if t.ndim == 1 and bool(np.all(t[1:] >= t[:-1])):  # times in order (a flight's): each piece is one slice
            bounds = [0, *np.searchsorted(t, starts[1:], side="left").tolist(), t.shape[0]]
            for piece, lo, hi in zip(self.pieces, bounds, bounds[1:]):
                if hi > lo:
                    out[lo:hi] = piece.evaluate(t[lo:hi], derivative)
            return out
        index = np.searchsorted(starts, t, side="right") - 1
        index = np.clip(index, 0, len(self.pieces) - 1)
        for i, piece in enumerate(self.pieces):
            mask = index == i
            if mask.any():
                out[mask] = piece.evaluate(t[mask], derivative)
        return out
