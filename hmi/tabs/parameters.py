"""Parameters tab: every tunable number of core, grouped, with unit, limits and doc (from core's registry)."""

from __future__ import annotations

import viser

from hmi.tabs.paramform import ParamForm

TITLE = "Parameters"
ICON = viser.Icon.ADJUSTMENTS


class ParametersTab:
    def __init__(self, session, gui):
        self.session = session
        self.gui = gui
        self.intro = gui.add_markdown("Waiting for core's parameter list …")
        self.box = gui.add_folder(None)      # the form arrives later, outside the tab's `with`: keep it here
        self.form = None

    def on_params(self, params: list[dict]) -> None:
        if self.form is None:
            self.intro.content = (f"**{len(params)} parameters** from core's registry. Edit, then *Apply*: all changes "
                                  "go in one command, applied together at the start of a step or refused whole.")
            with self.box:
                self.form = ParamForm(self.session, self.gui, params, label="Apply changes")
        else:
            self.form.refresh(params)


def build(session, gui) -> ParametersTab:
    return ParametersTab(session, gui)
