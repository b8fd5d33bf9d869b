"""Colours shared by every figure, so that one observer or controller looks the same
in the diagnosis, control, campaign and report figures (matplotlib colour names)."""

from __future__ import annotations

#: One colour per observer (Figs. 3-7, campaign figures).
OBSERVER_COLORS: dict[str, str] = {"VSO": "tab:orange", "HVSO": "tab:purple",
                                   "NHVSO": "tab:green", "ANHVSO": "tab:blue"}
#: One colour per controller (Figs. 8-11), distinct from the observers' and from the
#: normal / faulty runs (grey / red).
CONTROLLER_COLORS: dict[str, str] = {"VSC": "tab:olive", "BVSC": "tab:brown",
                                     "FBVSC": "tab:pink", "MFBVSC": "tab:cyan",
                                     "AMFBVSC": "black"}
