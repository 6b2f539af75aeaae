"""Real-browser tests of the views that fit the room: the first screen at 1280x720 (normal
and presentation mode), the phone at 390x844, keyboard and screen-reader access, and an
axe-core 4.x audit of every tab in both modes at both sizes (no serious or critical violation).

axe-core comes from the npm registry: ``bin/setup --dev`` packs it into ``.cache/axe-core/``
(git-ignored); the audit fails with that instruction when it is missing.
"""
from pathlib import Path

import pytest
from dash.testing.wait import until
from selenium.webdriver.common.keys import Keys

from tests.helpers import text_of

pytestmark = pytest.mark.browser
AXE = Path(__file__).resolve().parents[2] / ".cache" / "axe-core" / "axe.min.js"
READOUT = "#attenuation-value"
RUN_GRAPHS = ("#response-graph", "#current-graph")

RECT = "const b = document.querySelector(arguments[0]).getBoundingClientRect();" \
       "return [b.left, b.top, b.right, b.bottom, innerWidth, innerHeight];"


def viewport(duo, width: int, height: int) -> None:
    """Size the window so that the page's viewport (innerWidth x innerHeight) is exactly
    ``width`` x ``height`` (the window's frame, if any, added)."""
    drv = duo.driver
    drv.set_window_size(width, height)
    dw, dh = drv.execute_script("return [arguments[0] - innerWidth, arguments[1] - innerHeight];",
                                width, height)
    if dw or dh:
        drv.set_window_size(width + dw, height + dh)
    until(lambda: drv.execute_script("return [innerWidth, innerHeight];") == [width, height],
          timeout=10)


def _drawn(duo) -> bool:
    return duo.driver.execute_script(
        "return ['response-graph', 'current-graph'].every(g => "
        "document.querySelector('#' + g + ' .main-svg .gtitle'));")


def _start(duo, app, path="/"):
    duo.start_server(app)
    if path != "/":
        duo.driver.get(duo.server_url + path)
    until(lambda: "%" in text_of(duo, READOUT), timeout=30)
    until(lambda: _drawn(duo), timeout=30)


def _on_first_screen(duo, sel) -> bool:
    left, top, right, bottom, w, h = duo.driver.execute_script(RECT, sel)
    return top >= 0 and left >= 0 and bottom <= h and right <= w and bottom > top


def _first_screen(duo) -> None:
    """Readout, velocity and currents all inside the viewport, without scrolling."""
    duo.driver.execute_script("window.scrollTo(0, 0)")
    for sel in (READOUT, *RUN_GRAPHS):
        until(lambda s=sel: _on_first_screen(duo, s), timeout=15,
              msg=f"{sel} is not on the first screen: {duo.driver.execute_script(RECT, sel)}")


def _font_px(duo, sel) -> list[float]:
    return duo.driver.execute_script(
        "return [...document.querySelectorAll(arguments[0])].map(e => "
        "parseFloat(getComputedStyle(e).fontSize));", sel)


def _set_present(duo, on: bool) -> None:
    box = duo.driver.find_element("css selector", "#present-toggle input[type=checkbox]")
    if box.is_selected() != on:
        box.click()
    until(lambda: ("present" in duo.driver.find_element("id", "app").get_attribute("class"))
          == on, timeout=10)
    until(lambda: ("view=present" in duo.driver.current_url) == on, timeout=10)


def test_first_screen_at_1280x720_normal_and_presentation(dash_duo, dash_app):
    viewport(dash_duo, 1280, 720)
    _start(dash_duo, dash_app)
    _first_screen(dash_duo)
    _set_present(dash_duo, True)
    _first_screen(dash_duo)
    # large type: ticks >= 16 px, figure titles >= 22 px, on the graphs on screen
    ticks = _font_px(dash_duo, "#response-graph .xtick text, #current-graph .ytick text")
    titles = _font_px(dash_duo, "#response-graph .gtitle, #current-graph .gtitle")
    assert ticks and min(ticks) >= 16, ticks
    assert titles and min(titles) >= 22, titles
    # the controls are in a drawer: off screen until the drawer's button opens it
    assert not dash_duo.find_element("#sidebar").is_displayed()
    dash_duo.find_element("#drawer-toggle").click()
    until(lambda: dash_duo.find_element("#sidebar").is_displayed(), timeout=5)
    assert dash_duo.find_element("#drawer-toggle").get_attribute("aria-expanded") == "true"
    # the mode survives a design change and a reload: it is part of the link
    dash_duo.driver.get(dash_duo.server_url + "/?controller=smc&view=present")
    until(lambda: "present" in dash_duo.find_element("#app").get_attribute("class"),
          timeout=20)
    until(lambda: _drawn(dash_duo), timeout=30)
    _first_screen(dash_duo)
    assert "controller=smc" in dash_duo.driver.current_url
    assert "view=present" in dash_duo.driver.current_url


def _no_overflow(duo) -> None:
    until(lambda: duo.driver.execute_script(
        "return document.documentElement.scrollWidth <= innerWidth"), timeout=10,
        msg=lambda: "horizontal overflow: " + str(duo.driver.execute_script(
            "return [document.documentElement.scrollWidth, innerWidth]")))


def test_phone_390x844(dash_duo, dash_app):
    viewport(dash_duo, 390, 844)
    _start(dash_duo, dash_app)
    drv = dash_duo.driver
    for k in range(4):                       # every tab: no horizontal scrolling
        drv.execute_script("document.querySelectorAll('#tabs [role=tab]')[arguments[0]]"
                           ".click()", k)
        until(lambda k=k: drv.execute_script(
            "return document.querySelectorAll('#tabs [role=tab]')[arguments[0]]"
            ".getAttribute('aria-selected')", k) == "true", timeout=10)
        _no_overflow(dash_duo)
    drv.execute_script("document.querySelectorAll('#tabs [role=tab]')[0].click()")
    # the results come before the controls; the tabs sit on one row
    main_top = drv.execute_script(RECT, "main")[1]
    side_top = drv.execute_script(RECT, "#sidebar")[1]
    assert main_top < side_top
    tops = drv.execute_script("return [...document.querySelectorAll('#tabs [role=tab]')]"
                              ".map(t => Math.round(t.getBoundingClientRect().top));")
    assert len(tops) == 5 and len(set(tops)) == 1, tops       # Tune ... In the loop
    # a "?" tip opens by tap (click) and shows its text; Escape closes it
    tip = dash_duo.find_element("#ll-gain .tip")
    drv.execute_script("arguments[0].scrollIntoView({block: 'center'})", tip)
    text = dash_duo.find_element("#ll-gain-tip")
    assert not text.is_displayed()
    tip.click()
    until(lambda: text.is_displayed(), timeout=5)
    assert tip.get_attribute("aria-expanded") == "true"
    assert "eq. (6)" in text.text
    tip.send_keys(Keys.ESCAPE)
    until(lambda: tip.get_attribute("aria-expanded") == "false", timeout=5)


def test_keyboard_tabs_tips_sliders_and_toolbars(dash_duo, dash_app):
    viewport(dash_duo, 1280, 720)
    _start(dash_duo, dash_app)
    drv = dash_duo.driver
    tabs = drv.find_elements("css selector", "#tabs [role=tab]")
    assert [t.get_attribute("aria-selected") for t in tabs] == ["true"] + ["false"] * 4
    assert drv.find_element("id", "tabs").get_attribute("role") == "tablist"
    tabs[0].send_keys(Keys.ARROW_RIGHT)      # roving focus: arrows move and select
    until(lambda: tabs[1].get_attribute("aria-selected") == "true", timeout=10)
    assert drv.switch_to.active_element == tabs[1]
    assert tabs[1].get_attribute("tabindex") == "0" and tabs[0].get_attribute("tabindex") == "-1"
    tabs[1].send_keys(Keys.END)
    until(lambda: tabs[-1].get_attribute("aria-selected") == "true", timeout=10)
    tabs[-1].send_keys(Keys.HOME)
    until(lambda: tabs[0].get_attribute("aria-selected") == "true", timeout=10)
    # a tip is a focusable button described by its text, shown on keyboard focus
    tip = dash_duo.find_element("#ll-gain .tip")
    assert tip.tag_name == "button" and tip.get_attribute("aria-describedby") == "ll-gain-tip"
    drv.execute_script("arguments[0].focus()", tip)
    tip.send_keys(Keys.SHIFT)               # a key press: :focus-visible, as by Tab
    until(lambda: dash_duo.find_element("#ll-gain-tip").is_displayed(), timeout=5)
    # every slider handle has an accessible name; log sliders say their value as text
    until(lambda: drv.execute_script(
        "return [...document.querySelectorAll('[role=slider]')].every("
        "s => s.getAttribute('aria-label'))"), timeout=10)
    assert drv.execute_script(
        "const s = document.querySelector('#ll-gain [role=slider]');"
        "return [s.getAttribute('aria-label'), s.getAttribute('aria-valuetext')];") == [
        "Gain K (N s/m)", "12"]
    # the graphs' toolbar buttons are out of the Tab order and cover no text
    until(lambda: drv.execute_script(
        "const b = [...document.querySelectorAll('.modebar-btn')];"
        "return b.length > 0 && b.every(x => x.tabIndex === -1);"), timeout=10)
    overlaps = drv.execute_script("""
        const hit = (a, b) => a.left < b.right && b.left < a.right
                              && a.top < b.bottom && b.top < a.bottom;
        const texts = '.gtitle, .legendtext, .annotation-text, .xtick text, .ytick text, '
                      + '.g-xtitle text, .g-ytitle text';
        const out = [];
        for (const g of document.querySelectorAll('.js-plotly-plot')) {
          const bar = g.querySelector('.modebar');
          if (!bar) continue;
          const r = bar.getBoundingClientRect();
          for (const t of g.querySelectorAll(texts)) {
            if (hit(r, t.getBoundingClientRect())) out.push(g.id + ': ' + t.textContent);
          }
        }
        return out;""")
    assert overlaps == []


def _axe(duo) -> list:
    if not AXE.exists():
        pytest.fail(f"{AXE} is missing: run bin/setup --dev (it packs axe-core from npm)")
    duo.driver.execute_script(AXE.read_text(encoding="utf-8"))
    return duo.driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "axe.run(document, {resultTypes: ['violations']}).then(r => done(r.violations"
        ".filter(v => v.impact === 'serious' || v.impact === 'critical')"
        ".map(v => [v.id, v.impact, v.nodes.slice(0, 3).map(n => n.target.join(' '))])),"
        " e => done([['axe failed', String(e)]]));")


def test_axe_every_tab_normal_and_presentation(dash_duo, dash_app):
    """One page, audited on every tab in both modes at the projector's 1280x720 and again,
    after a resize, at the phone's 390x844 (where the layout is a single column, the drawer
    covers most of the screen and the tips, tabs and slider rows are laid out anew)."""
    viewport(dash_duo, 1280, 720)
    _start(dash_duo, dash_app)
    drv = dash_duo.driver
    found = {}
    for size in ((1280, 720), (390, 844)):
        viewport(dash_duo, *size)
        for present in (False, True):
            _set_present(dash_duo, present)
            for k, name in enumerate(("tune", "compare", "studies", "data")):
                drv.execute_script("document.querySelectorAll('#tabs [role=tab]')[arguments[0]]"
                                   ".click()", k)
                until(lambda k=k: drv.execute_script(
                    "return document.querySelectorAll('#tabs [role=tab]')[arguments[0]]"
                    ".getAttribute('aria-selected')", k) == "true", timeout=10)
                if name == "compare":
                    until(lambda: drv.find_elements("css selector", "#compare-table table"),
                          timeout=30)
                found[(size, present, name)] = _axe(dash_duo)
                if name == "compare" and size[0] < 500:
                    # on the phone the table is wider than the screen: its own box scrolls,
                    # and that box is a named region the keyboard reaches
                    assert drv.execute_script(
                        "const r = document.querySelector('#compare-table .table-scroll');"
                        "return [r.scrollWidth > r.clientWidth, r.tabIndex,"
                        " r.getAttribute('role')];") == [True, 0, "region"]
    bad = {k: v for k, v in found.items() if v}
    assert len(found) == 16 and not bad, bad


def _tab_to(duo, n: int):
    """Press Tab ``n`` times from the top of a freshly loaded page; the focused element."""
    from selenium.webdriver.common.action_chains import ActionChains

    drv = duo.driver
    drv.execute_script("document.activeElement && document.activeElement.blur();"
                       "window.scrollTo(0, 0);")
    chain = ActionChains(drv)
    for _ in range(n):
        chain.send_keys(Keys.TAB)
    chain.perform()
    return drv.switch_to.active_element


def test_skip_links_reach_the_results_and_the_controls(dash_duo, dash_app):
    """Issue 27: it took 69 Tab presses to reach the tabs.  The first Tab stop skips to the
    results (the tabs), the second to the controls."""
    viewport(dash_duo, 1280, 720)
    _start(dash_duo, dash_app)
    drv = dash_duo.driver
    first = _tab_to(dash_duo, 1)
    assert first.text == "Skip to the results" and first.is_displayed()
    first.send_keys(Keys.ENTER)
    until(lambda: drv.execute_script("return location.hash") == "#tabs", timeout=5)
    _ = drv.switch_to.active_element
    from selenium.webdriver.common.action_chains import ActionChains
    ActionChains(drv).send_keys(Keys.TAB).perform()
    until(lambda: drv.execute_script(
        "return !!document.activeElement.closest('#tabs')"), timeout=5)
    drv.get(dash_duo.server_url + "/")
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
    second = _tab_to(dash_duo, 2)
    assert second.text == "Skip to the controls"
    second.send_keys(Keys.ENTER)
    ActionChains(drv).send_keys(Keys.TAB).perform()
    until(lambda: drv.execute_script(
        "return !!document.activeElement.closest('#sidebar')"), timeout=5)


def test_phone_order_puts_the_controller_and_its_gain_within_two_screens(dash_duo, dash_app):
    """Issue 27: on a phone the controller choice sat 3700 px below the readout.  Now: the
    readout and the run's graphs, then the controls, then the secondary panels."""
    viewport(dash_duo, 390, 844)
    _start(dash_duo, dash_app)
    page = ("const b = document.querySelector(arguments[0]).getBoundingClientRect();"
            "return [b.top + scrollY, b.bottom + scrollY];")
    drv = dash_duo.driver
    readout = drv.execute_script(page, READOUT)
    choice = drv.execute_script(page, "#controller")
    gain = drv.execute_script(page, "#ll-gain")
    scorecard = drv.execute_script(page, "#scorecard")
    assert readout[1] < choice[0], (readout, choice)
    assert choice[1] <= 2 * 844 and gain[1] <= 2 * 844, (choice, gain)
    assert scorecard[0] > gain[1], (scorecard, gain)
    _no_overflow(dash_duo)


@pytest.mark.parametrize("size", [(1280, 720), (390, 844)])
def test_axe_the_tune_tab_of_every_controller(dash_duo, dash_app, size):
    """axe-core on the Tune tab of every controller kind (each draws its own panel, views
    and designer), normal and presentation mode: no serious or critical violation."""
    from qcar_web.ui.kinds import UI_KINDS

    viewport(dash_duo, *size)
    _start(dash_duo, dash_app)
    found = {}
    for key in UI_KINDS:
        for present in (False, True):
            dash_duo.driver.get(dash_duo.server_url + f"/?controller={key}"
                                + ("&view=present" if present else ""))
            until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
            until(lambda: _drawn(dash_duo), timeout=60)
            found[(key, present)] = _axe(dash_duo)
    bad = {k: v for k, v in found.items() if v}
    assert not bad, bad
