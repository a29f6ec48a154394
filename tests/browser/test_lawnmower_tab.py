"""The Lawnmower tab in a real browser (Debian's chromium via Playwright; core and the HMI as processes
on loopback, fixtures from this folder's conftest): the pattern is previewed in 3D, rehearsed in the
twin beside the other strategies, and sent — core then flies it in mode ``mission``. A pattern whose
radius does not fit is named by the preview and rejected by core with the same field."""

from __future__ import annotations

import math
import time

import pytest

from .conftest import wait_for

pytestmark = pytest.mark.browser


class _Visible:
    """The open tab's widgets: the Path and Lawnmower tabs share labels, only one tab panel is shown."""

    def __init__(self, page):
        self.page = page.page

    def get_by_label(self, label, exact=True):
        return self.page.get_by_label(label, exact=exact).filter(visible=True)

    def get_by_role(self, role, name, exact=True):
        return self.page.get_by_role(role, name=name, exact=exact).filter(visible=True)

    def get_by_test_id(self, test_id):
        return self.page.get_by_test_id(test_id)

    def get_by_text(self, text, exact=True):
        return self.page.get_by_text(text, exact=exact).filter(visible=True)


def _panel(page):
    return _Visible(page)


def _fill(page, label: str, value) -> None:
    field = _panel(page).get_by_label(label, exact=True)
    field.fill(str(value))
    field.press("Enter")


def _preview(page):
    return _panel(page).get_by_test_id("lawnmower-preview")


def test_lawnmower_preview_rehearse_send(stack, open_browser, record_property):
    client = stack.client
    page = open_browser("surveyor")
    page.page.set_default_timeout(60_000)            # SwiftShader on a busy 2-core machine is slow
    page.ensure_control()
    assert page.command("arm")["ok"]
    page.page.get_by_role("tab", name="Lawnmower", exact=True).click()
    panel = _panel(page)
    panel.get_by_role("button", name="Start at the vehicle", exact=True).click()
    eta = stack.state()["eta"]
    wait_for(lambda: abs(float(panel.get_by_label("Start north [m]", exact=True).input_value()) - eta[0]) < 0.1,
             10.0, interval=0.1, what="the pattern starting at the vehicle")
    # a small survey: two 8 m lines 4 m apart at 2 m depth, arcs of R = 2 m, reduced speed on the arcs
    for label, value in (("Line length [m]", 8), ("Number of lines", 2), ("Line spacing [m]", 4),
                         ("Depth [m]", 2), ("Radius R [m]", 2)):
        _fill(page, label, value)
    panel.get_by_role("button", name="Preview in 3D", exact=True).click()
    wait_for(lambda: "8" in (_preview(page).inner_text() or "") and _preview(page).get_attribute("data-points"),
             20.0, interval=0.1, what="a preview of the pattern")
    text = _preview(page).inner_text()
    points = int(_preview(page).get_attribute("data-points"))
    # 2·8 + 4 − 4·2 + 2·π (two quarter arcs of R = 2) = 18.28 m: line, arc, arc, line
    assert "4 segments" in text and "18.3 m" in text and points > 10, text
    page.close_webgl_warning()
    page.screenshot("lawnmower-preview")

    t0 = time.monotonic()
    panel.get_by_role("button", name="Rehearse (all alternatives)", exact=True).click()
    result = panel.get_by_test_id("lawnmower-rehearsal")
    wait_for(lambda: result.get_attribute("data-done") == "1", 240.0, interval=0.25, what="the rehearsal")
    rehearse_s = time.monotonic() - t0
    rows = result.locator("tr[data-label]")
    labels = [rows.nth(i).get_attribute("data-label") for i in range(rows.count())]
    assert labels[0] == "chosen" and set(labels[1:]) == {"①", "② CS", "② RS", "③", "④ CS", "④ RS"}, labels
    times = {}
    for i, label in enumerate(labels):
        cells = rows.nth(i).locator("td").all_inner_texts()
        assert len(cells) == 6, (label, cells)
        times[label] = float(cells[1])
    assert all(t > 0 for t in times.values())
    assert times["④ RS"] > times["② CS"] and times["①"] > times["② CS"]     # the thesis's order
    page.screenshot("lawnmower-rehearsed")

    # again with an uncertainty (issue 16): current ± 0.05 m/s, 2 runs each → p50/p95 beside every
    # alternative; an energy budget between the alternatives' figures marks the ones above it
    energies = sorted(float(rows.nth(i).locator("td").all_inner_texts()[2]) for i in range(rows.count()))
    budget = round((energies[0] + energies[-1]) / 2, 1)
    panel.get_by_text("Rehearsal uncertainty", exact=True).click()
    for label, value in (("Current ± [m/s]", 0.05), ("Runs per alternative", 2), ("Energy budget [Wh]", budget)):
        _fill(page, label, value)
    t0 = time.monotonic()
    panel.get_by_role("button", name="Rehearse (all alternatives)", exact=True).click()
    wait_for(lambda: result.get_attribute("data-done") != "1", 30.0, interval=0.1, what="the second rehearsal started")
    wait_for(lambda: result.get_attribute("data-done") == "1", 400.0, interval=0.25, what="the uncertain rehearsal")
    record_property("uncertain_rehearsal_s", round(time.monotonic() - t0, 1))
    assert "energy p50 / p95 [Wh]" in result.inner_text()
    over = []
    for i in range(rows.count()):
        row = rows.nth(i)
        e50, e95 = float(row.get_attribute("data-energy-p50")), float(row.get_attribute("data-energy-p95"))
        assert 0 < e50 <= e95 and len(row.locator("td").all_inner_texts()) == 8
        assert row.get_attribute("data-over-budget") == ("1" if e95 > budget else "0")
        over.append(e95 > budget)
    assert any(over) and not all(over), (budget, over)
    page.screenshot("lawnmower-rehearsed-uncertain")

    panel.get_by_role("button", name="Send mission", exact=True).click()
    page.wait_alert("mission accepted")
    wait_for(lambda: stack.state()["mode"] == "mission", 10.0, interval=0.05, what="core in mode mission")
    g = stack.state()["guidance"]
    assert g["strategy"] == "2" and g["state"] in ("approach", "running") and g["leg_count"] == 4
    doc = client._get_one(f"rov/{stack.core.vehicle_id}/mission", 2.0)
    assert doc["total_length_m"] == pytest.approx(16 + 4 - 8 + math.pi * 2, abs=0.01)
    page.screenshot("lawnmower-sent")
    record_property("rehearsal_s", round(rehearse_s, 1))
    print(f"lawnmower tab: preview {points} points; rehearsal of 7 runs in {rehearse_s:.1f} s; "
          f"predicted times {times}")

    # a radius that does not fit between the lines: named in the preview, rejected by core likewise
    _fill(page, "Radius R [m]", 3)
    wait_for(lambda: "does not fit" in _preview(page).inner_text(), 10.0, interval=0.1, what="the preview's error")
    assert _preview(page).inner_text().startswith("radius:")
    panel.get_by_role("button", name="Send mission", exact=True).click()
    alert = page.wait_alert("mission rejected", "radius")
    assert "does not fit" in alert
    assert stack.state()["guidance"]["mission_id"] == g["mission_id"]          # the running mission is untouched
    assert page.command("mission_abort")["ok"]
    wait_for(lambda: stack.state()["mode"] == "dp", 10.0, what="DP hold after the abort")
    page.close()                  # the next test's browser builds its page alone (two at once starve on 2 cores)


def test_path_tab_click_in_3d_adds_a_waypoint_on_the_depth_plane(stack, open_browser):
    page = open_browser("planner")
    page.page.set_default_timeout(60_000)
    page.page.get_by_role("tab", name="Path", exact=True).click(force=True)    # no two-frame stability wait
    view = _Visible(page)
    text = page.page.locator("textarea").filter(visible=True).first      # viser's multiline text: no label link

    def waypoints():
        import json as _json
        try:
            return _json.loads(text.input_value())
        except ValueError:
            return None

    before = len(wait_for(waypoints, 10.0, what="the waypoint list"))  # the tab's example
    view.get_by_label("Click in 3D adds a waypoint").check()
    page.close_webgl_warning()
    canvas = page.page.locator("canvas").first
    box = canvas.bounding_box()
    page.page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.6)
    wps = wait_for(lambda: (lambda w: w if w and len(w) == before + 1 else None)(waypoints()), 20.0, interval=0.2,
                   what="one more waypoint from the click")
    eta = stack.state()["eta"]
    depth = eta[2]
    assert wps[-1]["down"] == pytest.approx(depth, abs=0.05)        # on the plane of the vehicle's depth
    assert math.hypot(wps[-1]["north"] - eta[0], wps[-1]["east"] - eta[1]) < 60.0
    preview = view.get_by_test_id("path-preview")
    wait_for(lambda: (lambda t: "segments" in t or "waypoints[" in t)(preview.inner_text()), 10.0, interval=0.1,
             what="the path preview drawn (or the waypoint it cannot fly)")
    page.screenshot("path-click-waypoint")
