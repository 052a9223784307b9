"""quadctl.progress: one bar on stderr, only on a terminal; `quadctl compare` shows it and prints its tables."""

from __future__ import annotations

import io
import re
import sys

from quadctl.progress import progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def on_terminal(monkeypatch) -> _Terminal:
    """stderr as a terminal, set inside the test (pytest puts its own capture back after fixtures run)."""
    fake = _Terminal()
    monkeypatch.setattr(sys, "stderr", fake)
    return fake


def test_bar_on_a_terminal_counts_its_steps(monkeypatch):
    terminal = on_terminal(monkeypatch)
    with progress_bar(4, "work: things", unit="thing") as bar:
        for _ in range(4):
            bar.update(1)
    out = terminal.getvalue()
    assert "work: things" in out and "0/4 [" in out and bar.n == 4  # drawn at once; redrawn at most every 0.1 s
    assert out.endswith("\r")  # and cleared when closed: the command's own lines follow


def test_no_bar_when_asked_or_when_stderr_is_not_a_terminal(monkeypatch):
    terminal = on_terminal(monkeypatch)
    with progress_bar(3, "work", unit="thing", show=False) as bar:
        bar.update(3)
    assert terminal.getvalue() == ""
    pipe = io.StringIO()  # a log file or a pipe: isatty() is False
    monkeypatch.setattr(sys, "stderr", pipe)
    with progress_bar(3, "work", unit="thing") as bar:
        bar.update(3)
    assert pipe.getvalue() == ""


def test_compare_shows_progress_and_marks_the_smallest(capsys, monkeypatch):
    from quadctl.cli import main
    from quadctl.reproduce import controllers_in_paper_order
    from quadctl.runner import fly

    terminal = on_terminal(monkeypatch)
    assert main(["compare", "--scenario", "1", "--duration", "3", "--processes", "1"]) == 0
    out = capsys.readouterr().out
    names = controllers_in_paper_order()
    assert re.search(rf"compare: flights: +0%\| +\| 0/{len(names)} ", terminal.getvalue())
    lines = out.splitlines()
    assert lines[0] == "Table 2: ESI (eq. 80), scenario 1"
    # the '*' of the x row sits on the controller with the smallest ESI x, computed here independently
    esi_x = {n: fly(n, "1", duration=3.0).metrics().esi["x"] for n in names}
    x_row = next(line for line in lines if line.startswith("x "))
    cells = x_row.split()[3:]  # state, unit (two words: m² s), then one cell per controller in the paper's order
    starred = [n for n, c in zip(names, cells) if c.endswith("*")]
    assert starred == [min(esi_x, key=esi_x.get)]
    assert "* the smallest of its row" in out and "* the smallest of its column" in out

    before = len(terminal.getvalue())
    assert main(["compare", "--scenario", "1", "--duration", "3", "--processes", "1", "--no-progress"]) == 0
    assert "compare: flights" not in terminal.getvalue()[before:]  # no bar this time


def test_a_terminal_of_zero_columns_still_gets_a_bar(monkeypatch):
    import quadctl.progress

    terminal = on_terminal(monkeypatch)
    monkeypatch.setattr(quadctl.progress, "_columns", lambda: 0)  # an unsized pty: tqdm alone would draw nothing
    with progress_bar(2, "narrow", unit="thing") as bar:
        bar.update(2)
    assert "narrow:   0%" in terminal.getvalue()
