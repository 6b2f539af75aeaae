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

from ...goals import goal_values
from .. import ids
from ..viewmodels import lessons, state, views
from . import roomview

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
        goal_block(),
        html.Div([html.Button("◀ Back", id=ids.LESSON_PREV, n_clicks=0, type="button"),
                  html.Button("Next ▶", id=ids.LESSON_NEXT, n_clicks=0, type="button")],
                 className="lesson-nav"),
    ], id=ids.LESSON_BAR, className="lesson-bar", hidden=True)


def goal_block() -> html.Div:
    """A step's goal: what to reach, a live mark when it holds, hints one at a time (hidden
    for a step without a goal)."""
    return html.Div([
        html.Div([html.Strong("Goal: "), html.Span(id=ids.LESSON_GOAL),
                  html.Span(id=ids.LESSON_GOAL_STATUS, className="goal-status",
                            role="status", **{"data-met": "false"})],
                 className="goal-head"),
        html.P(id=ids.LESSON_GOAL_PARTS, className="goal-parts"),
        html.Div([html.Button("Hint", id=ids.LESSON_HINT_BUTTON, n_clicks=0, type="button",
                              className="goal-hint-button"),
                  html.Ol(id=ids.LESSON_HINT, className="goal-hints")], className="goal-hint-row"),
        dcc.Store(id=ids.LESSON_GOAL_TRIGGER),
    ], id=ids.LESSON_GOAL_BOX, className="lesson-goal", hidden=True)


def goal_state(applied, controller: str, params: dict, measures, hints_asked: int,
               lock=None, load=lessons.load_lesson) -> dict:
    """What the goal box shows for the step ``applied`` (``[lesson, step]``) and the design
    on screen (its cleaned ``params`` and the evaluation's ``measures``): ``{"hidden",
    "text", "met", "status", "parts", "hints" (those revealed), "hint_label",
    "hint_disabled", "next_disabled"}``.  ``hints_asked``: clicks of the hint button since
    the step began; ``lock`` and ``load``: as :func:`lesson_state`'s."""
    hide = {"hidden": True, "text": "", "met": False, "status": "", "parts": "",
            "hints": [], "hint_label": "Hint", "hint_disabled": True, "next_disabled": None}
    step, last = lessons.applied_step(applied, load)
    if step is None or step.goal is None:
        return hide
    goal = step.goal
    check = goal.check.check(goal_values(measures, controller, params))
    shown = min(max(int(hints_asked or 0), 0), len(goal.hints))
    more = len(goal.hints) - shown
    return {"hidden": False, "text": goal.text, "met": check.met,
            "status": "✓ met" if check.met else "not yet",
            "parts": "; ".join(check.parts) + ".",
            "hints": list(goal.hints[:shown]),
            "hint_label": f"Hint ({more} left)" if more else "No more hints",
            "hint_disabled": more == 0,
            "next_disabled": last or (goal.required and not check.met)
            or held(lock, applied[1])}


def narrow_bar() -> html.Div:
    """The narrowed view's bar (``show=`` in the link, :func:`.state.shown_controls`): what
    the page keeps, and the way out (hidden on a full page)."""
    return html.Div([html.Span(id=ids.NARROW_TEXT),
                     html.A("Show every control", id=ids.NARROW_ALL, href="/",
                            className="permalink")],
                    id=ids.NARROW_BAR, className="narrow-bar", hidden=True)


def main_blocks() -> list:
    """The classroom's blocks above the tabs: the narrowed view's bar, the guided lesson."""
    return [narrow_bar(), lesson_bar()]


def held(lock, k: int) -> bool:
    """Whether a page at lesson step ``k`` is held there by the room's ``lock`` (the step
    the teacher holds the class at: Next is shut from it on)."""
    return isinstance(lock, int) and not isinstance(lock, bool) and k >= lock


def lesson_state(search, applied, move: int = 0, lock=None, load=lessons.load_lesson) -> dict:
    """What the lesson bar shows for the link ``search``: ``{"hidden", "title", "step",
    "text", "search" (the link to go to, or None), "applied", "first", "last"}``.

    ``applied``: the ``(lesson, step)`` whose state was last put into the page; a step's
    state is applied once (when the link names a new step, or on back/next), so changing a
    slider during a step keeps the change.  ``move``: -1 back, +1 next.  ``lock``: the step
    a room's teacher holds the class at (a later step in the link is brought back to it).
    ``load``: how the link's lesson is read (:func:`.roomview.lesson_loader`: a room's
    members also open the room's own, ``lesson=room``).
    """
    keys = dict(state.classroom_query(search))
    hide = {"hidden": True, "title": "", "step": "", "text": "", "search": None,
            "applied": None, "first": True, "last": True}
    if "lesson" not in keys:
        return hide
    try:
        les = load(keys["lesson"])
    except lessons.LessonError as exc:
        return {**hide, "hidden": False, "title": "Lesson", "text": str(exc)}
    k = min(max(lessons.step_of(les, keys.get("step")) + move, 1), len(les.steps))
    if held(lock, k):
        k = min(k, lock)
    step = les.steps[k - 1]
    now = [les.number, k]
    go = None
    if move or applied != now or "step" not in keys:
        keep = [(a, b) for a, b in state.classroom_query(search) if a not in ("lesson", "step")]
        go = state.to_query(step.controller, step.params,
                            keep=[*keep, ("lesson", str(les.number)), ("step", str(k))])
    goal_shut = step.goal is not None and step.goal.required    # until the goal callback says
    hold = " (the teacher holds the class here)" if held(lock, k) else ""
    return {"hidden": False, "title": les.title, "step": f"step {k} of {len(les.steps)}: "
            f"{step.title}{hold}", "text": step.text, "search": go, "applied": now,
            "first": k == 1, "last": k == len(les.steps) or goal_shut or bool(hold)}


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
    from ..server.cache import Memo

    memo = memo if memo is not None else Memo(None)
    rooms = roomview.register(app, memo=memo)

    @app.callback(Output(ids.LESSON_BAR, "hidden"), Output(ids.LESSON_TITLE, "children"),
                  Output(ids.LESSON_STEP, "children"), Output(ids.LESSON_TEXT, "children"),
                  Output(ids.PAGE_SEARCH, "data", allow_duplicate=True),
                  Output(ids.LESSON_STORE, "data"), Output(ids.LESSON_PREV, "disabled"),
                  Output(ids.LESSON_NEXT, "disabled"),
                  Output(ids.LESSON_HINT_BUTTON, "n_clicks"),
                  Input(ids.LESSON_SEARCH, "data"), Input(ids.LESSON_PREV, "n_clicks"),
                  Input(ids.LESSON_NEXT, "n_clicks"), Input(ids.ROOM_LOCK_STORE, "data"),
                  Input(ids.ROOM_LESSON_STORE, "data"),
                  State(ids.LESSON_STORE, "data"), State(ids.ROOM_STORE, "data"),
                  prevent_initial_call=True)
    def _lesson(search, _p, _n, lock, _room_lesson, applied, room):
        # (the room's lesson version: a lesson replaced or removed is read again)
        trig = ctx.triggered_id if isinstance(ctx.triggered_id, str) else None
        move = {ids.LESSON_PREV: -1, ids.LESSON_NEXT: 1}.get(trig, 0)
        applied = applied if isinstance(applied, list) else None
        r = lesson_state(search if isinstance(search, str) else "", applied, move, lock,
                         roomview.lesson_loader(rooms, room))
        return (r["hidden"], r["title"], r["step"], r["text"],
                no_update if r["search"] is None or r["search"] == search else r["search"],
                r["applied"], r["first"], r["last"],
                0 if r["applied"] != applied else no_update)
    evaluate_cached = memo.wrap("evaluate", views.evaluate_view)

    # a member's lesson choice: the chosen lesson's first step, as its link would open it
    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_LESSON_STATUS, "children"),
                  Input(ids.ROOM_LESSON_OPEN, "n_clicks"), State(ids.ROOM_LESSON_CHOICE, "value"),
                  State(ids.URL, "search"), State(ids.ROOM_STORE, "data"),
                  State(ids.ROOM_LOCK_STORE, "data"), prevent_initial_call=True)
    def _open_lesson(n, choice, search, room, lock):
        if not n:
            return no_update, no_update
        link = roomview.lesson_link(choice, search)
        if link is None:
            return no_update, "Choose a lesson to open."
        r = lesson_state(link, None, 0, lock, roomview.lesson_loader(rooms, room))
        if r["search"] is None:                 # it could not be read: the bar's sentence
            return no_update, r["text"]
        return r["search"], f"Opened {r['title']}."

    # the goal's check reads the evaluation the figures callback just made (a cache hit); the
    # page asks for it only while a lesson step is applied (no request otherwise)
    app.clientside_callback(
        ClientsideFunction("classroom", "goalTrigger"),
        Output(ids.LESSON_GOAL_TRIGGER, "data"),
        Input(ids.FIGURE_SIGNATURES, "data"), Input(ids.LESSON_STORE, "data"))

    @app.callback(Output(ids.LESSON_GOAL_BOX, "hidden"), Output(ids.LESSON_GOAL, "children"),
                  Output(ids.LESSON_GOAL_STATUS, "children"),
                  Output(ids.LESSON_GOAL_STATUS, "data-met"),
                  Output(ids.LESSON_GOAL_PARTS, "children"), Output(ids.LESSON_HINT, "children"),
                  Output(ids.LESSON_HINT_BUTTON, "children"),
                  Output(ids.LESSON_HINT_BUTTON, "disabled"),
                  Output(ids.LESSON_NEXT, "disabled", allow_duplicate=True),
                  Input(ids.LESSON_GOAL_TRIGGER, "data"),
                  Input(ids.LESSON_HINT_BUTTON, "n_clicks"),
                  State(ids.LESSON_STORE, "data"), State(ids.DESIGN_STORE, "data"),
                  State(ids.EXTRA_TRACES, "value"), State(ids.ROOM_LOCK_STORE, "data"),
                  State(ids.ROOM_STORE, "data"), prevent_initial_call=True)
    def _goal(_trigger, hints_asked, applied, data, extras, lock, room):
        load = roomview.lesson_loader(rooms, room)
        step, _last = lessons.applied_step(applied, load)
        measures = None
        controller, params, _ = views.design_from_store(data)
        if step is not None and step.goal is not None:
            extras = extras if isinstance(extras, list) else []
            out = evaluate_cached(views.design_key(controller, params),
                                  views.extras_key(extras))
            measures = out.get("measures")
        g = goal_state(applied, controller, params, measures,
                       hints_asked if isinstance(hints_asked, int) else 0, lock, load)
        return (g["hidden"], g["text"], g["status"], "true" if g["met"] else "false",
                g["parts"], [html.Li(h) for h in g["hints"]], g["hint_label"],
                g["hint_disabled"],
                no_update if g["next_disabled"] is None else g["next_disabled"])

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
    # the narrowed view runs in the page: it hides the controls the link does not name
    app.clientside_callback(
        ClientsideFunction("classroom", "narrow"),
        Output(ids.NARROW_BAR, "hidden"), Output(ids.NARROW_TEXT, "children"),
        Output(ids.NARROW_ALL, "href"),
        Input(ids.URL, "search"), Input(ids.CONTROLLER, "value"))
    app.clientside_callback(
        ClientsideFunction("classroom", "animation"),
        Output(ids.ANIM_TIME, "max"),
        Input(ids.ANIM_STORE, "data"), Input(ids.ANIM_SPEED, "value"),
        Input(ids.ANIM_TIME, "drag_value"), Input(ids.ANIM_TIME, "value"))
