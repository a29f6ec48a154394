"""The mode tabs of the control panel, one module each (thesis Fig. 4.3: modes in tabs at the top).

A tab module provides ``TITLE``, ``ICON`` and ``build(session, gui) -> TabView``; a TabView may
implement ``update(state)`` (a few times a second), ``on_params(params)`` and ``on_event(event)``.
Later issues add their tab by adding its module here.
"""

TAB_MODULES = (
    "hmi.tabs.dp",
    "hmi.tabs.joystick",
    "hmi.tabs.path",
    "hmi.tabs.lawnmower",
    "hmi.tabs.avoidance",
    "hmi.tabs.parameters",
    "hmi.tabs.events",
)
