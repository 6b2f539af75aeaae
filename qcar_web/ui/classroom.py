"""The classroom's views: presentation mode, the controls' drawer, the car in motion and the
buttons that step a parameter through its range.

Presentation mode (the ``present-toggle`` switch, ``view=present`` in the link) is a class on
the page's root: the stylesheet (``assets/style.css``) sets the large type and puts the
controls in a drawer; the figures already use projector-sized type
(:data:`.figures.TICK_PX`, :data:`.figures.TITLE_PX`).  Switching it runs in the browser
(``assets/classroom.js``); the link keeps ``view=present`` through every design change
(:data:`.state.CLASSROOM_KEYS`).
"""
from __future__ import annotations

from dash import ClientsideFunction, Input, Output, State, ctx, dcc, html, no_update

from . import ids, lessons, roomview, state, views

#: The URL value of ``view`` that turns presentation mode on.
PRESENT = "present"


def header_controls() -> list:
    """The header's presentation switch and the drawer's button (shown in presentation mode)."""
    return [
        dcc.Checklist(id=ids.PRESENT_TOGGLE, value=[], className="present-toggle",
                      options=[{"label": "Presentation mode", "value": PRESENT}]),
        html.Button("Controls", id=ids.DRAWER_TOGGLE, type="button", className="drawer-toggle",
                    n_clicks=0, **{"aria-controls": ids.SIDEBAR, "aria-expanded": "false"}),
    ]


def param_play(spec) -> html.Button:
    """The button beside a parameter's slider that steps it through its range (9 steps,
    evenly on the slider's scale), the next step only once the figures of the last one have
    arrived (``assets/animation.js``); at the end, or on a second press, the parameter
    returns to the value it had."""
    what = f"Step {spec.label} through its range and back"
    return html.Button("▶", id=ids.param_play_id(spec.id), type="button", className="param-play",
                       n_clicks=0, title=what,
                       **{"aria-label": what,
                          "aria-pressed": "false", "data-param": spec.id,
                          "data-min": repr(float(spec.min)), "data-max": repr(float(spec.max)),
                          "data-step": repr(float(spec.step or 0.0)),
                          "data-log": "1" if spec.log else "0"})


def animation_panel() -> html.Section:
    """The car in motion: the drawing (``car-animation``, drawn by ``assets/animation.js``)
    and its play/pause, speed (0.05x-1x) and time controls."""
    return html.Section([
        html.H2("The car in motion", className="anim-title"),
        html.Div(id=ids.CAR_ANIMATION, className="car", **{"aria-live": "off"}),
        html.Div([
            html.Button("Play", id=ids.ANIM_PLAY, type="button", n_clicks=0,
                        className="anim-play", **{"aria-pressed": "false"}),
            html.Div([html.Label("speed", htmlFor=ids.ANIM_SPEED, className="anim-label"),
                      dcc.Slider(id=ids.ANIM_SPEED, min=0.05, max=1.0, step=0.05, value=0.25,
                                 marks={0.05: "0.05x", 0.25: "0.25x", 0.5: "0.5x", 1.0: "1x"},
                                 className="slider anim-speed")], className="anim-row"),
            html.Div([html.Label("time (s)", htmlFor=ids.ANIM_TIME, className="anim-label"),
                      dcc.Slider(id=ids.ANIM_TIME, min=0.0, max=10.0, step=0.01, value=0.0,
                                 marks=None, updatemode="drag", className="slider anim-time",
                                 tooltip={"placement": "bottom", "always_visible": False})],
                     className="anim-row"),
        ], className="anim-controls"),
        html.P("Drawn to scale (1.5 px per mm) from the run on screen, 60 samples per second "
               "of simulated time; the arrow is the motor force on the body; the cursor on the "
               "velocity and current graphs marks the same instant.", className="anim-note"),
    ], className="anim cell", id="anim-panel")


def tune_blocks() -> list:
    """The classroom's blocks of the Tune tab, below the run's graphs: the class room's bar
    (in a room only) and the car in motion."""
    return [roomview.bar_block(), animation_panel()]


def lesson_bar() -> html.Section:
    """The guided lesson's bar above the tabs (hidden without ``lesson=N`` in the link)."""
    return html.Section([
        html.Div([html.Strong(id=ids.LESSON_TITLE), html.Span(id=ids.LESSON_STEP,
                                                              className="lesson-step")],
                 className="lesson-head"),
        html.P(id=ids.LESSON_TEXT, className="lesson-text", **{"aria-live": "polite"}),
        html.Div([html.Button("◀ Back", id=ids.LESSON_PREV, n_clicks=0, type="button"),
                  html.Button("Next ▶", id=ids.LESSON_NEXT, n_clicks=0, type="button")],
                 className="lesson-nav"),
    ], id=ids.LESSON_BAR, className="lesson-bar", hidden=True)


def main_blocks() -> list:
    """The classroom's blocks above the tabs: the guided lesson."""
    return [lesson_bar()]


def lesson_state(search, applied, move: int = 0) -> dict:
    """What the lesson bar shows for the link ``search``: ``{"hidden", "title", "step",
    "text", "search" (the link to go to, or None), "applied", "first", "last"}``.

    ``applied``: the ``(lesson, step)`` whose state was last put into the page; a step's
    state is applied once (when the link names a new step, or on back/next), so changing a
    slider during a step keeps the change.  ``move``: -1 back, +1 next.
    """
    keys = dict(state.classroom_query(search))
    hide = {"hidden": True, "title": "", "step": "", "text": "", "search": None,
            "applied": None, "first": True, "last": True}
    if "lesson" not in keys:
        return hide
    try:
        les = lessons.load_lesson(keys["lesson"])
    except lessons.LessonError as exc:
        return {**hide, "hidden": False, "title": "Lesson", "text": str(exc)}
    k = min(max(lessons.step_of(les, keys.get("step")) + move, 1), len(les.steps))
    step = les.steps[k - 1]
    now = [les.number, k]
    go = None
    if move or applied != now or "step" not in keys:
        keep = [(a, b) for a, b in state.classroom_query(search) if a not in ("lesson", "step")]
        go = state.to_query(step.controller, step.params,
                            keep=[*keep, ("lesson", str(les.number)), ("step", str(k))])
    return {"hidden": False, "title": les.title, "step": f"step {k} of {len(les.steps)}: "
            f"{step.title}", "text": step.text, "search": go, "applied": now,
            "first": k == 1, "last": k == len(les.steps)}


def sidebar_blocks() -> list:
    """The classroom's blocks at the top of the controls: the class room's way in."""
    return [roomview.entry_block()]


def stores() -> list:
    """The classroom's stores: the run for the animation, the session's room, its poll."""
    return [dcc.Store(id=ids.ANIM_STORE), dcc.Store(id=ids.LESSON_STORE),
            *roomview.stores()]


def register(app, memo=None) -> None:
    """Attach the classroom's callbacks.

    Presentation mode and playback run in the browser.  The run for the animation comes
    after the figures: the evaluate callback's answer (its ``detail-box`` output) triggers
    one small request that reads the same memoized evaluation (``memo``, a
    :class:`.cache.Memo`: a cache hit, no second simulation) and sends only its
    ``animation`` part, and only while the Tune tab is shown.
    """
    from .cache import Memo

    memo = memo if memo is not None else Memo(None)
    roomview.register(app)

    @app.callback(Output(ids.LESSON_BAR, "hidden"), Output(ids.LESSON_TITLE, "children"),
                  Output(ids.LESSON_STEP, "children"), Output(ids.LESSON_TEXT, "children"),
                  Output(ids.PAGE_SEARCH, "data", allow_duplicate=True),
                  Output(ids.LESSON_STORE, "data"), Output(ids.LESSON_PREV, "disabled"),
                  Output(ids.LESSON_NEXT, "disabled"),
                  Input(ids.PAGE_SEARCH, "data"), Input(ids.LESSON_PREV, "n_clicks"),
                  Input(ids.LESSON_NEXT, "n_clicks"), State(ids.LESSON_STORE, "data"),
                  prevent_initial_call="initial_duplicate")
    def _lesson(search, _p, _n, applied):
        trig = ctx.triggered_id if isinstance(ctx.triggered_id, str) else None
        move = {ids.LESSON_PREV: -1, ids.LESSON_NEXT: 1}.get(trig, 0)
        applied = applied if isinstance(applied, list) else None
        r = lesson_state(search if isinstance(search, str) else "", applied, move)
        return (r["hidden"], r["title"], r["step"], r["text"],
                no_update if r["search"] is None or r["search"] == search else r["search"],
                r["applied"], r["first"], r["last"])
    evaluate_cached = memo.wrap("evaluate", views.evaluate_view)

    # the figures' answer carries the run's animation while the Tune tab is shown; this one
    # brings it when the tab comes back (a design changed elsewhere sent none)
    @app.callback(Output(ids.ANIM_STORE, "data", allow_duplicate=True),
                  Input(ids.TABS, "value"), State(ids.DESIGN_STORE, "data"),
                  State(ids.EXTRA_TRACES, "value"), prevent_initial_call=True)
    def _animation(tab, data, extras):
        if tab not in (None, ids.TAB_TUNE):
            return no_update
        controller, params, _ = views.design_from_store(data)
        extras = extras if isinstance(extras, list) else []
        out = evaluate_cached(views.design_key(controller, params), views.extras_key(extras))
        return out.get("animation")

    app.clientside_callback(
        ClientsideFunction("classroom", "present"),
        Output(ids.PRESENT_TOGGLE, "value"), Output(ids.URL, "search", allow_duplicate=True),
        Output(ids.APP, "className"),
        Input(ids.PRESENT_TOGGLE, "value"), Input(ids.URL, "search"),
        prevent_initial_call="initial_duplicate")
    app.clientside_callback(
        ClientsideFunction("classroom", "animation"),
        Output(ids.ANIM_TIME, "max"),
        Input(ids.ANIM_STORE, "data"), Input(ids.ANIM_SPEED, "value"),
        Input(ids.ANIM_TIME, "drag_value"), Input(ids.ANIM_TIME, "value"))
