"""Which law flew: each baseline as its cited paper prints it ("textbook") or as quadctl ships it
("shipped", naming each modification), and the label every table carries (docs/baselines.md).

A law is a set of gain settings, not a second controller: the shipped baselines' modifications are
switches of their gains (``braking_limit``, ``feasible_reference``, ``braking_surface``, ...), so the
textbook law is the same compiled kernel with those switches at their textbook values, and the gains
a vehicle's file tunes (quadctl.vehicles) are kept. :func:`law_settings` gives the settings;
``make_gains(name, law="textbook")`` (and ``--set law=textbook``) applies them before any other
override. :func:`law_of` reads the law back from the gains that flew, so a label never says more than
the flight did: settings between the two read "shipped except ..." or "textbook except ...".

NDOB-AFNTSM has one law, the paper's; what its label names is the reading of eq. (15) at delta = 0
(``compensator_form``, docs/paper-notes.md #8) and the gains it flew (the paper's, or the
paper-matched readings of quadctl.reproduce).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from quadctl.controllers.law_table import EQ15_READINGS, LAW_NAMES, LAWS, PAPER_LAW, SHIPPED, TEXTBOOK, Law, Modification, law_settings
from quadctl.errors import ConfigError


def _value(gains: Any, name: str) -> Any:
    return gains[name] if isinstance(gains, Mapping) else getattr(gains, name)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def _shipped_value(controller: str, field: str) -> Any:
    from quadctl.controllers.base import controller_entry

    return {f.name: f.default for f in dataclasses.fields(controller_entry(controller).gains_type)}[field]


def law_of(controller: str, gains: Any) -> str:
    """The law the gains (a gains dataclass or its ``info["gains"]`` dict) fly: "shipped",
    "textbook", "shipped except <modification>, ..." or "textbook except ..."; "" for a controller
    without a textbook law here."""
    law = LAWS.get(controller)
    if law is None:
        return ""
    shipped = [m for m in law.modifications if _same(_value(gains, m.field), _shipped_value(controller, m.field))]
    textbook = [m for m in law.modifications if _same(_value(gains, m.field), m.textbook)]
    if len(shipped) == len(law.modifications):
        return SHIPPED
    if len(textbook) == len(law.modifications):
        return TEXTBOOK
    if len(shipped) >= len(textbook):
        return SHIPPED + " except " + ", ".join(f"no {m.name}" for m in law.modifications if m not in shipped)
    return TEXTBOOK + " except " + ", ".join(f"with {m.name}" for m in law.modifications if m not in textbook)


@dataclass(frozen=True)
class LawLabel:
    """What produced a flight's numbers: the controller, its law, the reading of eq. (15) where it
    has one, and the citation."""

    controller: str
    law: str  # "shipped", "textbook", ... ; NDOB-AFNTSM: "paper"
    eq15: str  # "" where the law has no eq. (15)
    citation: str
    modifications: tuple[str, ...] = ()  # what the shipped law adds, by name (baselines)

    @property
    def short(self) -> str:
        """A compact column name: ``tsmc (textbook)``, ``ndob-afntsm (proof)``."""
        tag = self.eq15 if self.eq15 else self.law
        return f"{self.controller} ({tag})" if tag else self.controller

    def text(self) -> str:
        """One line: name, law, eq. (15) reading, citation, and what "shipped" adds."""
        parts = [self.controller]
        if self.law:
            parts.append(f"{self.law} law")
        if self.eq15:
            parts.append(f"eq. (15) {EQ15_READINGS.get(self.eq15, self.eq15)}")
        if self.citation:
            parts.append(self.citation)
        text = ", ".join(parts)
        if self.modifications and self.law.startswith(SHIPPED):
            text += " (adds: " + ", ".join(self.modifications) + ")"
        return text

    def to_dict(self) -> dict[str, Any]:
        return {"controller": self.controller, "law": self.law, "eq15": self.eq15, "citation": self.citation, "modifications": list(self.modifications)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LawLabel:
        return cls(d["controller"], d.get("law", ""), d.get("eq15", ""), d.get("citation", ""), tuple(d.get("modifications", ())))


def law_label(controller: str, gains: Any = None) -> LawLabel:
    """The label of ``controller`` flown with ``gains`` (a gains dataclass, its ``info["gains"]``
    dict, or None for its defaults)."""
    from quadctl.controllers.base import CONTROLLERS, controller_entry

    if gains is None:
        if controller not in CONTROLLERS:  # a policy or an instance built outside the registry: its name is all there is
            return LawLabel(controller, "", "", "")
        gains = controller_entry(controller).gains_type()
    if controller in LAWS:
        law = LAWS[controller]
        return LawLabel(controller, law_of(controller, gains), "", law.citation, tuple(m.name for m in law.modifications))
    form = _try_value(gains, "compensator_form")
    if form is not None and controller == "ndob-afntsm":
        attitude = _try_value(gains, "compensator_form_attitude") or form
        return LawLabel(controller, "paper", form if attitude == form else f"{form} / attitude {attitude}", PAPER_LAW.citation)
    return LawLabel(controller, "", "", "")


def _try_value(gains: Any, name: str) -> Any:
    try:
        return _value(gains, name)
    except (KeyError, AttributeError, TypeError):
        return None


def flown_law(controller: str, gains: Any) -> dict[str, Any]:
    """What a flight records as ``info["law"]``: the label of ``controller`` with the gains it flew
    (None: a controller built outside the registry, labelled by its name only)."""
    if gains is None:
        return LawLabel(controller, "", "", "").to_dict()
    try:
        return law_label(controller, gains).to_dict()
    except (ConfigError, KeyError, AttributeError, TypeError):  # a user's controller: its name is all it says
        return LawLabel(controller, "", "", "").to_dict()


def flight_laws(results: Any) -> list[str]:
    """One line per flight of ``results`` (name -> FlightResult): "name: <label>" (under a table)."""
    return [f"{name}: {flight_label(r).text()}" for name, r in results.items()]


def default_laws(controllers: Any, *, vehicle: str = "paper", set_gains: Any = None) -> list[str]:
    """One line per controller: the label of what it flies by name on ``vehicle`` (its gains file, then
    ``set_gains``), e.g. under a Monte Carlo summary."""
    from quadctl.controllers.base import vehicle_gains

    lines = []
    for c in controllers:
        try:
            gains = vehicle_gains(c, vehicle, set_gains=set_gains)
        except ConfigError:
            gains = None
        lines.append(f"{c}: {LawLabel.from_dict(flown_law(c, gains)).text()}")
    return lines


def listing(name: str, summary: str) -> str:
    """``quadctl list``'s line of a controller: its summary and which laws it flies."""
    if name in LAWS:
        law = LAWS[name]
        return f"{summary}; shipped law (adds: {', '.join(m.name for m in law.modifications)}); --set law=textbook: {law.citation} as printed"
    if name == "ndob-afntsm":
        return f"{summary}; eq. (15) at delta = 0: continuous (default), --set compensator_form=proof or printed"
    return summary


def flight_label(result: Any) -> LawLabel:
    """The label of a :class:`quadctl.result.FlightResult`: the one it recorded (``info["law"]``), else
    read from the gains it recorded."""
    recorded = result.info.get("law")
    if isinstance(recorded, dict) and "controller" in recorded:
        return LawLabel.from_dict(recorded)
    return law_label(result.controller, result.info.get("gains") or None)


__all__ = [
    "EQ15_READINGS",
    "LAWS",
    "LAW_NAMES",
    "Law",
    "LawLabel",
    "Modification",
    "PAPER_LAW",
    "SHIPPED",
    "TEXTBOOK",
    "default_laws",
    "flight_label",
    "flight_laws",
    "flown_law",
    "law_label",
    "listing",
    "law_of",
    "law_settings",
]
