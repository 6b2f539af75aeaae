"""The class room in the page: the layout blocks and the callbacks over :mod:`.rooms`.

The teacher opens a room (``room-create``) and gets its code, a join link (``/?room=CODE``)
and a QR code of it; students open the link or type the code.  The teacher's key stays in
the teacher's browser session (``room-store``); students follow the teacher's pushes by
polling (``room-poll``: every second, backing off to every 2 s while nothing changes) and
submit under a name; the teacher's board lists the submissions with their attenuation,
whole-run peak current and pass/fail against the room's challenge, and loads any of them.
A refused action says why in ``room-status``; nothing here raises into Dash.
"""
from __future__ import annotations

import secrets

from dash import Input, Output, State, ctx, dcc, html, no_update

from . import ids, qr, state, views
from . import rooms as R
from .tables import scroll_region

POLL_MS, POLL_MAX_MS, BACKOFF = 1000, 2000, 1.25


def entry_block() -> html.Details:
    """The sidebar's way in: open a room (teacher) or join one by code (student)."""
    return html.Details([
        html.Summary("Class room"),
        html.P("Teachers: open a room, push your design to the class and watch the "
               "students' submissions. Students: open the teacher's link or type the code.",
               className="room-help"),
        html.Button("Open a room (teacher)", id=ids.ROOM_CREATE, n_clicks=0, type="button"),
        html.Div([html.Label("Room code", htmlFor=ids.ROOM_CODE, className="param-label"),
                  dcc.Input(id=ids.ROOM_CODE, type="text", maxLength=12, debounce=False,
                            autoComplete="off", placeholder="ABCD-EFGH", className="room-code"),
                  html.Button("Join", id=ids.ROOM_JOIN, n_clicks=0, type="button")],
                 className="room-join"),
    ], id=ids.ROOM_ENTRY, className="panel room-entry")


def bar_block() -> html.Section:
    """The room's bar in the Tune tab (hidden outside a room)."""
    return html.Section([
        html.H2(id=ids.ROOM_TITLE, className="room-title"),
        html.Div(id=ids.ROOM_INFO, className="room-info"),
        html.Div([
            html.Button("Push my design to the class", id=ids.ROOM_PUSH, n_clicks=0,
                        type="button", className="room-push"),
            html.Div(id=ids.ROOM_BOARD, className="room-board", **{"aria-live": "polite"}),
            html.Div([html.Label("Load a submission", htmlFor=ids.ROOM_PICK,
                                 className="param-label"),
                      dcc.RadioItems(id=ids.ROOM_PICK, options=[], value=None,
                                     className="choice room-pick"),
                      html.Button("Load", id=ids.ROOM_LOAD, n_clicks=0, type="button")],
                     className="room-load"),
        ], id=ids.ROOM_TEACHER, hidden=True),
        html.Div([
            html.Label("Your name", htmlFor=ids.ROOM_NAME, className="param-label"),
            dcc.Input(id=ids.ROOM_NAME, type="text", maxLength=R.MAX_NAME_CHARS,
                      autoComplete="off", className="room-name"),
            html.Button("Submit my design", id=ids.ROOM_SUBMIT, n_clicks=0, type="button"),
        ], id=ids.ROOM_STUDENT, hidden=True, className="room-student"),
        html.P(id=ids.ROOM_STATUS, className="room-status", **{"aria-live": "polite"}),
        html.Button("Leave the room (the teacher's leaving closes it)", id=ids.ROOM_LEAVE,
                    n_clicks=0, type="button", className="room-leave"),
    ], id=ids.ROOM_BAR, className="room-bar cell", hidden=True)


def stores() -> list:
    return [dcc.Store(id=ids.ROOM_STORE, storage_type="session"),
            dcc.Interval(id=ids.ROOM_POLL, interval=POLL_MS, disabled=True)]


def member(data) -> dict | None:
    """The session's room store, checked: ``{"code", "role", "key" | "student", "seen",
    "board"}`` or None."""
    if not isinstance(data, dict):
        return None
    try:
        code = R.clean_code(data.get("code"))
    except R.RoomError:
        return None
    role = data.get("role")
    secret = data.get("key") if role == "teacher" else data.get("student")
    if role not in ("teacher", "student") or not isinstance(secret, str) or len(secret) > 64:
        return None
    seen, board = data.get("seen"), data.get("board")
    return {"code": code, "role": role, ("key" if role == "teacher" else "student"): secret,
            "seen": seen if isinstance(seen, int) else 0,
            "board": board if isinstance(board, int) else -1}


def pick_options(entries: list[dict]) -> list[dict]:
    """The submissions as options of the teacher's pick (labels and values are the names,
    as text)."""
    return [{"label": e["name"], "value": e["name"]} for e in entries]


def board_table(entries: list[dict], challenge: dict) -> list:
    """The teacher's board as components (names as text, never markup)."""
    head = html.P(f"Challenge: {R.challenge_text(challenge)}. {len(entries)} submission"
                  f"{'s' if len(entries) != 1 else ''}.", className="room-challenge")
    if not entries:
        return [head]

    def pct(x):
        return "—" if x is None else f"{x:.1f} %"
    rows = [html.Tr([html.Td(e["name"]), html.Td(e["controller"]),
                     html.Td(pct(e["attenuation_pct"])),
                     html.Td("—" if e["peak_a"] is None else f"{e['peak_a']:.2f} A"),
                     html.Td("pass" if e["passed"] else e["status"],
                             className="pass" if e["passed"] else "fail")])
            for e in entries]
    return [head, scroll_region(html.Table([html.Thead(html.Tr([html.Th(h) for h in (
        "name", "controller", "attenuation", "peak current (whole run)", "challenge")])),
        html.Tbody(rows)], className="compare-table room-table"), "Submissions")]


def _client() -> str:
    from flask import request

    return request.remote_addr or "?"


def _design_query(controller, params, search) -> str:
    return state.to_query(controller, params, keep=state.classroom_query(search))


def register(app, rooms: R.Rooms | None = None) -> R.Rooms:
    """Attach the room's callbacks; ``rooms``: the store (default :func:`rooms.make_rooms`)."""
    rooms = rooms if rooms is not None else R.make_rooms()

    @app.callback(Output(ids.ROOM_STORE, "data"),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_CREATE, "n_clicks"), Input(ids.ROOM_JOIN, "n_clicks"),
                  Input(ids.ROOM_LEAVE, "n_clicks"), Input(ids.ROOM_SEARCH, "data"),
                  State(ids.ROOM_CODE, "value"), State(ids.ROOM_STORE, "data"),
                  prevent_initial_call=True)
    def _enter(_c, _j, _l, search, typed, data):
        trig = ctx.triggered_id
        me = member(data)
        try:
            if trig == ids.ROOM_CREATE:
                code, key = rooms.create(_client())
                return ({"code": code, "role": "teacher", "key": key, "seen": 0, "board": -1},
                        f"Room {R.show_code(code)} is open: show the class its link or QR code.")
            if trig == ids.ROOM_JOIN:
                code = rooms.join(typed, _client())
                return ({"code": code, "role": "student", "student": secrets.token_urlsafe(16),
                         "seen": 0}, f"You joined room {R.show_code(code)}.")
            if trig == ids.ROOM_LEAVE:
                if me is not None and me["role"] == "teacher":
                    rooms.close(me["code"], me["key"])   # the teacher's leaving closes it
                    return None, f"Room {R.show_code(me['code'])} is closed."
                return None, "You left the room."
            wanted = dict(state.classroom_query(search)).get("room")
            if not wanted:
                return no_update, no_update
            code = R.clean_code(wanted)
            if me is not None and me["code"] == code:
                return no_update, no_update
            code = rooms.join(code, _client())
            return ({"code": code, "role": "student", "student": secrets.token_urlsafe(16),
                     "seen": 0}, f"You joined room {R.show_code(code)}.")
        except R.RoomError as exc:
            return no_update, str(exc)

    @app.callback(Output(ids.ROOM_BAR, "hidden"), Output(ids.ROOM_TITLE, "children"),
                  Output(ids.ROOM_INFO, "children"), Output(ids.ROOM_TEACHER, "hidden"),
                  Output(ids.ROOM_STUDENT, "hidden"), Output(ids.ROOM_POLL, "disabled"),
                  Input(ids.ROOM_SHOWN, "data"), State(ids.URL, "href"),
                  prevent_initial_call=True)
    def _view(data, href):
        me = member(data)
        if me is None:
            return True, "", None, True, True, True
        code = me["code"]
        link = f"/?room={code}"
        info = [html.Span("Join link: "), html.A(link, href=link, id=ids.ROOM_LINK,
                                                 className="room-link")]
        if me["role"] == "teacher":
            try:
                src = qr.link_qr_src(href, link)
                info.append(html.Img(src=src, id=ids.ROOM_QR, className="room-qr",
                                     alt=f"QR code of the join link of room {R.show_code(code)}"))
            except ValueError:
                pass
        else:
            info.append(html.Span(" Your page follows the designs the teacher pushes."))
        return (False, f"Class room {R.show_code(code)}"
                       + (" (you teach)" if me["role"] == "teacher" else ""),
                info, me["role"] != "teacher", me["role"] != "student", False)

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_STORE, "data", allow_duplicate=True),
                  Output(ids.ROOM_BOARD, "children"), Output(ids.ROOM_PICK, "options"),
                  Output(ids.ROOM_POLL, "interval"),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_POLL, "n_intervals"), State(ids.ROOM_STORE, "data"),
                  State(ids.URL, "search"), State(ids.ROOM_POLL, "interval"),
                  prevent_initial_call=True)
    def _poll(_n, data, search, interval):
        me = member(data)
        if me is None:
            return no_update, no_update, no_update, no_update, no_update, no_update
        slower = int(min(POLL_MAX_MS, max(POLL_MS, (interval if isinstance(
            interval, (int, float)) else POLL_MS) * BACKOFF)))
        try:
            info = rooms.info(me["code"])
            if me["role"] == "student":
                if info["push_version"] <= me["seen"]:
                    return no_update, no_update, no_update, no_update, slower, no_update
                pushed = rooms.pushed(me["code"])
                me["seen"] = pushed["version"]
                return (_design_query(pushed["controller"], pushed["params"], search), me,
                        no_update, no_update, POLL_MS, "The teacher's design arrived.")
            if info["board_version"] == me["board"]:
                return no_update, no_update, no_update, no_update, slower, no_update
            version, entries = rooms.board(me["code"], me["key"])
            me["board"] = version
            return (no_update, me, board_table(entries, info["challenge"]),
                    pick_options(entries), POLL_MS, no_update)
        except R.RoomError as exc:
            return no_update, None, no_update, no_update, no_update, str(exc)

    @app.callback(Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_PUSH, "n_clicks"), State(ids.ROOM_STORE, "data"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _push(n, data, design):
        me = member(data)
        if not n or me is None or me["role"] != "teacher":
            return no_update if not n else "Only the room's teacher can push a design."
        controller, params, _ = views.design_from_store(design)
        try:
            version = rooms.push(me["code"], me["key"], controller, params)
        except R.RoomError as exc:
            return str(exc)
        return f"Pushed to the class (push {version})."

    @app.callback(Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_SUBMIT, "n_clicks"), State(ids.ROOM_NAME, "value"),
                  State(ids.ROOM_STORE, "data"), State(ids.DESIGN_STORE, "data"),
                  prevent_initial_call=True)
    def _submit(n, name, data, design):
        me = member(data)
        if not n:
            return no_update
        if me is None or me["role"] != "student":
            return "Join a room as a student to submit."
        controller, params, _ = views.design_from_store(design)
        try:
            entry = rooms.submit(me["code"], me["student"], name, controller, params,
                                 _client())
        except R.RoomError as exc:
            return str(exc)
        att = "—" if entry["attenuation_pct"] is None else f"{entry['attenuation_pct']:.1f} %"
        return (f"Submitted as {entry['name']}: attenuation {att}, "
                f"{'passes' if entry['passed'] else 'does not pass'} the challenge.")

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_LOAD, "n_clicks"), State(ids.ROOM_PICK, "value"),
                  State(ids.ROOM_STORE, "data"), State(ids.URL, "search"),
                  prevent_initial_call=True)
    def _load(n, name, data, search):
        me = member(data)
        if not n:
            return no_update, no_update
        if me is None or me["role"] != "teacher":
            return no_update, "Only the room's teacher can load a submission."
        if not isinstance(name, str):
            return no_update, "Pick a submission to load."
        try:
            entry = rooms.submission(me["code"], me["key"], name)
        except R.RoomError as exc:
            return no_update, str(exc)
        return (_design_query(entry["controller"], entry["params"], search),
                f"Loaded {entry['name']}'s design.")

    return rooms
