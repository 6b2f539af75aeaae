"""The class room in the page: the layout blocks and the callbacks over :mod:`.rooms`.

The teacher opens a room (``room-create``) and gets its code, a join link (``/?room=CODE``
on the public address of :mod:`.address`) and a QR code of it, plus a recovery link shown
once (``/#teach=CODE.KEY``: the key in the fragment, which no request carries) that brings
the room back into a new tab; students open the link or type the code.  The teacher's key
stays in the teacher's browser session (``room-store``); students follow the teacher's
pushes by polling (``room-poll``: every second, backing off to every 2 s while nothing
changes) and submit under a name; the teacher's board lists the submissions with their
attenuation, whole-run peak current and pass/fail against the room's challenge, and loads
or removes any of them.  The teacher may upload a lesson file of the room's own
(:meth:`.rooms.Rooms.set_lesson`, checked like the shipped lessons; a new file replaces it,
a button removes it); every member's lesson choice in the room's bar offers the shipped
lessons and, while they are in the room, the room's own (``lesson=room``,
:func:`lesson_loader`).

Every refusal is a sentence where the person looks: a join's beside the join box (the entry
opens to show it, also when a room closes or expires under a student), a submit's beside the
submit button (one that did not reach the store says "Not submitted, try again"), the
teacher's in the room's bar.  A store that cannot be reached keeps the membership and says
so.  Nothing here raises into Dash.
"""
from __future__ import annotations

import hashlib
import secrets
import time
from urllib.parse import urlencode

from dash import ALL, ClientsideFunction, Input, Output, State, ctx, dcc, html, no_update

from ...goals import goal_values
from .. import ids
from ..plots import figures as fg
from ..plots import qr
from ..server import address, classlive
from ..server import rooms as R
from ..viewmodels import lessons, state, views
from .tables import scroll_region

POLL_MS, POLL_MAX_MS, BACKOFF = 1000, 2000, 1.25
#: The live view's poll (ms): a student's page reports at most this often (and the server
#: keeps at most one report per :data:`classlive.REPORT_MIN_S`); an unchanged page reports
#: again after ``HEARTBEAT_S``.
LIVE_MS, HEARTBEAT_S = 3000, 15.0
#: The recovery link's fragment: ``#teach=CODE.KEY``.
RECOVERY_PREFIX = "#teach="


def _status(cid) -> html.P:
    return html.P(id=cid, className="room-status", role="status", **{"aria-live": "polite"})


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
        _status(ids.ROOM_JOIN_STATUS),
    ], id=ids.ROOM_ENTRY, className="panel room-entry", open=False)


def bar_block() -> html.Section:
    """The room's bar in the Tune tab (hidden outside a room)."""
    return html.Section([
        html.H2(id=ids.ROOM_TITLE, className="room-title"),
        html.Div(id=ids.ROOM_INFO, className="room-info"),
        lesson_choice_block(),
        html.Div([
            html.Div(id=ids.ROOM_RECOVERY, className="room-recovery"),
            html.Button("Push my design to the class", id=ids.ROOM_PUSH, n_clicks=0,
                        type="button", className="room-push"),
            html.Div(id=ids.ROOM_BOARD, className="room-board", **{"aria-live": "polite"}),
            html.Div([html.Label("Load or remove a submission", htmlFor=ids.ROOM_PICK,
                                 className="param-label"),
                      dcc.RadioItems(id=ids.ROOM_PICK, options=[], value=None,
                                     className="choice room-pick"),
                      html.Button("Load", id=ids.ROOM_LOAD, n_clicks=0, type="button"),
                      html.Button("Remove", id=ids.ROOM_REMOVE, n_clicks=0, type="button")],
                     className="room-load"),
            lesson_upload_block(),
            live_block(),
        ], id=ids.ROOM_TEACHER, hidden=True),
        html.Div([
            html.Label("Your name", htmlFor=ids.ROOM_NAME, className="param-label"),
            dcc.Input(id=ids.ROOM_NAME, type="text", maxLength=R.MAX_NAME_CHARS,
                      autoComplete="off", className="room-name"),
            html.Button("Submit my design", id=ids.ROOM_SUBMIT, n_clicks=0, type="button"),
            _status(ids.ROOM_SUBMIT_STATUS),
        ], id=ids.ROOM_STUDENT, hidden=True, className="room-student"),
        _status(ids.ROOM_STATUS),
        html.Button("Leave the room (the teacher's leaving closes it)", id=ids.ROOM_LEAVE,
                    n_clicks=0, type="button", className="room-leave"),
    ], id=ids.ROOM_BAR, className="room-bar cell", hidden=True)


def lesson_choice_block() -> html.Div:
    """Every member's lesson choice: the shipped lessons and the room's own (its options
    come with the room's poll, :func:`lesson_options`)."""
    return html.Div([
        html.Label("Lessons", htmlFor=ids.ROOM_LESSON_CHOICE, className="param-label"),
        dcc.RadioItems(id=ids.ROOM_LESSON_CHOICE, options=[], value=None,
                       className="choice room-lesson-choice"),
        html.Button("Open the lesson", id=ids.ROOM_LESSON_OPEN, n_clicks=0, type="button"),
        _status(ids.ROOM_LESSON_STATUS),
    ], className="room-lessons")


def lesson_upload_block() -> html.Div:
    """The teacher's upload of the room's own lesson, its sentence and its remove button."""
    return html.Div([
        html.H3("The room's own lesson"),
        html.P(f"Upload a lesson file (JSON in the format of the shipped lessons, at most "
               f"{lessons.MAX_LESSON_BYTES / 1000:g} KB): the room's students find it in "
               "their lesson choice while they are in the room. A new file replaces it.",
               className="room-help"),
        dcc.Upload(html.Button("Upload a lesson (JSON)", tabIndex="-1"),
                   id=ids.ROOM_LESSON_UPLOAD, accept="application/json,.json",
                   multiple=False, className="room-lesson-upload-box"),
        html.Button("Remove the room's lesson", id=ids.ROOM_LESSON_REMOVE, n_clicks=0,
                    type="button"),
        _status(ids.ROOM_LESSON_UPLOAD_STATUS),
    ], className="room-lesson-upload")


def lesson_options(meta) -> list[dict]:
    """The lesson choice's options: the shipped lessons, then the room's own (``meta``: the
    room's :meth:`.rooms.Rooms.info` ``lesson``, or None); labels are text."""
    opts = [{"label": f"{n}. {title}", "value": str(n)} for n, title in lessons.catalogue()]
    if isinstance(meta, dict) and isinstance(meta.get("title"), str):
        opts.append({"label": f"This room's lesson: {meta['title']}",
                     "value": lessons.ROOM_LESSON})
    return opts


def lesson_loader(rooms: R.Rooms, data):
    """The lessons a page of the session's room store ``data`` may open: a shipped lesson by
    its number (:func:`.lessons.load_lesson`) and, for a member of a room, the room's own
    (:data:`.lessons.ROOM_LESSON`, read from the room and checked again); LessonError with a
    sentence otherwise."""
    me = member(data)

    def load(ref):
        if str(ref) != lessons.ROOM_LESSON or me is None:
            return lessons.load_lesson(ref)
        try:
            text = rooms.lesson_text(me["code"])
        except R.RoomError as exc:
            raise lessons.LessonError(str(exc)) from None
        if text is None:
            raise lessons.LessonError("This room has no lesson of its own (its teacher has "
                                      "not uploaded one, or removed it).")
        return lessons.parse_lesson(text, lessons.ROOM_LESSON)
    return load


def lesson_link(choice, search) -> str | None:
    """The link that opens lesson ``choice`` (a shipped lesson's number as text, or
    :data:`.lessons.ROOM_LESSON`) at its first step, keeping the page's other classroom
    keys; None if ``choice`` is neither."""
    if not isinstance(choice, str) or not (
            (choice.isascii() and choice.isdigit() and len(choice) <= 3)
            or choice == lessons.ROOM_LESSON):
        return None
    keep = [(k, v) for k, v in state.classroom_query(search) if k not in ("lesson", "step")]
    return "?" + urlencode([*keep, ("lesson", choice), ("step", "1")])


def lesson_upload_outcome(rooms: R.Rooms, data, upload, client: str = "?") -> str:
    """The sentence beside the teacher's upload for ``upload`` (what the browser's gate
    passed on: ``{"contents", "filename"}`` or ``{"too_large_bytes"}``): the lesson is
    checked (size first, then :func:`.lessons.parse_lesson`) and stored in the room."""
    me = member(data)
    if me is None or me["role"] != "teacher":
        return "Only the room's teacher can give it a lesson."
    cap = lessons.MAX_LESSON_BYTES
    try:
        if not isinstance(upload, dict):
            raise ValueError("no file content received")
        if "too_large_bytes" in upload:
            raise ValueError(state.too_large(cap))
        raw = state.decode_upload(upload.get("contents"), cap)
    except ValueError as exc:
        return f"The lesson was not accepted: {exc}."
    try:
        meta = rooms.set_lesson(me["code"], me["key"], raw, client)
    except R.RoomError as exc:
        return str(exc)
    return (f"The room's lesson is now {meta['title']} ({meta['steps']} step"
            f"{'s' if meta['steps'] != 1 else ''}): the room's students find it in their "
            "lesson choice.")


def live_block() -> html.Div:
    """The teacher's live view: the class grid, pacing, the snapshot and its scatter."""
    return html.Div([
        html.Div([
            html.Label("Challenge goal", htmlFor=ids.ROOM_CHALLENGE, className="param-label"),
            dcc.Input(id=ids.ROOM_CHALLENGE, type="text", maxLength=300, debounce=False,
                      autoComplete="off", className="room-challenge-goal",
                      placeholder="attenuation_pct >= 35 and peak_current_a <= 4"),
            html.Label("Rank by", htmlFor=ids.ROOM_RANK, className="param-label"),
            dcc.RadioItems(id=ids.ROOM_RANK, value="attenuation", className="choice",
                           options=[{"label": v, "value": k} for k, v in R.RANKINGS.items()]),
            html.Button("Set the challenge", id=ids.ROOM_CHALLENGE_SET, n_clicks=0,
                        type="button"),
        ], className="room-challenge-set"),
        html.H3("The class, live"),
        html.Div([html.Label("Sort by", htmlFor=ids.ROOM_GRID_SORT, className="param-label"),
                  dcc.RadioItems(id=ids.ROOM_GRID_SORT, value="state", inline=True,
                                 className="choice",
                                 options=[{"label": "stuck first", "value": "state"},
                                          {"label": "name", "value": "name"},
                                          {"label": "attenuation", "value": "attenuation"}])],
                 className="room-grid-sort"),
        html.Div(id=ids.ROOM_CLASS_GRID, className="room-class-grid",
                 **{"aria-live": "polite"}),
        html.Div([html.Button("Hold the class at my lesson step", id=ids.ROOM_LOCK,
                              n_clicks=0, type="button"),
                  html.Button("Take a snapshot of the class", id=ids.ROOM_SNAPSHOT,
                              n_clicks=0, type="button"),
                  dcc.Checklist(id=ids.ROOM_SCATTER_NAMES, value=[], inline=True,
                                options=[{"label": "show names", "value": "names"}])],
                 className="toolbar room-pacing"),
        dcc.Graph(id=ids.ROOM_SCATTER, config=fg.GRAPH_CONFIG, style={"height": "320px"},
                  figure=fg.class_scatter_figure([], title="No snapshot yet")),
    ], className="room-live")


def stores() -> list:
    return [dcc.Store(id=ids.ROOM_STORE, storage_type="session"),
            dcc.Interval(id=ids.ROOM_POLL, interval=POLL_MS, disabled=True),
            dcc.Interval(id=ids.ROOM_LIVE_POLL, interval=LIVE_MS, disabled=True),
            dcc.Store(id=ids.ROOM_LIVE_STORE), dcc.Store(id=ids.ROOM_LOCK_STORE),
            dcc.Store(id=ids.ROOM_LESSON_FILE), dcc.Store(id=ids.ROOM_LESSON_STORE),
            dcc.Store(id=ids.ROOM_LESSON_LIMITS, data={"max_bytes": lessons.MAX_LESSON_BYTES})]


_STATE_WORDS = {"done": "done", "working": "working", "stuck": "stuck"}


def class_grid_table(rows: list[dict]) -> list:
    """The class grid as components: one row per student (``data-state`` done / working /
    stuck), names as text, and a button that loads the student's current design."""
    if not rows:
        return [html.P("No student's page has reported yet.", className="room-help")]

    def fmt(x, f, unit):
        return "—" if x is None else f"{x:{f}}{unit}"

    def step(r):
        if r["lesson"] == lessons.ROOM_LESSON:
            return f"the room's lesson, step {r['step']}"
        return "—" if not r["lesson"] else f"lesson {r['lesson']}, step {r['step']}"

    def goal(r):
        return {True: "met", False: "not yet", None: "—"}[r["goal_met"]]
    body = [html.Tr([html.Td(r["name"]), html.Td(_STATE_WORDS[r["state"]],
                                                  className=f"class-{r['state']}"),
                     html.Td(step(r)), html.Td(goal(r)), html.Td(r["controller"]),
                     html.Td(fmt(r["attenuation_pct"], ".1f", " %")),
                     html.Td(fmt(r["peak_a"], ".2f", " A")),
                     html.Td(f"{r['idle_s']:.0f} s"),
                     html.Td(html.Button("Load", id={"type": ids.ROOM_LOAD_STUDENT,
                                                     "index": r["id"]},
                                         n_clicks=0, type="button",
                                         **{"aria-label": f"Load {r['name']}'s design"}))],
                    **{"data-state": r["state"]})
            for r in rows]
    counts = {k: sum(r["state"] == k for r in rows) for k in _STATE_WORDS}
    head = html.P(f"{len(rows)} student{'s' if len(rows) != 1 else ''}: {counts['done']} "
                  f"done, {counts['working']} working, {counts['stuck']} stuck (no change for "
                  f"{classlive.STUCK_AFTER_S / 60:.0f} min, or the goal still failing after "
                  f"{classlive.STUCK_TRIES} tries).", className="room-help")
    return [head, scroll_region(html.Table([html.Thead(html.Tr([html.Th(h) for h in (
        "name", "state", "lesson step", "goal", "controller", "attenuation", "peak current",
        "since last change", "design")])), html.Tbody(body)],
        className="compare-table room-table"), "The class")]


def page_report(controller, params, applied, measures, load=lessons.load_lesson) -> dict:
    """What a student's page reports (:func:`classlive.clean_report`'s fields) for the design
    on screen, its evaluation's ``measures`` and the applied lesson step (its lesson read by
    ``load``, :func:`lesson_loader`)."""
    step, _last = lessons.applied_step(applied, load)
    met = None
    if step is not None and step.goal is not None:
        met = step.goal.check.check(goal_values(measures, controller, params)).met
    measures = measures if isinstance(measures, dict) else {}
    sig = hashlib.sha256(repr(views.design_key(controller, params)).encode()).hexdigest()[:16]
    return {"lesson": applied[0] if step is not None else 0,
            "step": applied[1] if step is not None else 0, "goal_met": met,
            "attenuation_pct": measures.get("att_pct"),
            "peak_a": measures.get("current_peak_a"), "sig": sig}


def member(data) -> dict | None:
    """The session's room store, checked: ``{"code", "role", "key" | "student", "seen",
    "board", "lesson" (the room's lesson version the page last saw; -1: none yet)}`` or
    None."""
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
    seen, board, les = data.get("seen"), data.get("board"), data.get("lesson")
    return {"code": code, "role": role, ("key" if role == "teacher" else "student"): secret,
            "seen": seen if isinstance(seen, int) else 0,
            "board": board if isinstance(board, int) else -1,
            "lesson": les if isinstance(les, int) and not isinstance(les, bool) else -1}


def student_token(data) -> str:
    """The token of a student: the one this tab had (a rejoin keeps its name on the board),
    else a new one."""
    old = data.get("student") if isinstance(data, dict) else None
    if isinstance(old, str) and 16 <= len(old) <= 64:
        return old
    return secrets.token_urlsafe(16)


def recovery_fragment(code: str, key: str) -> str:
    return f"{RECOVERY_PREFIX}{code}.{key}"


def parse_recovery(fragment) -> tuple[str, str] | None:
    """``(code, key)`` of a recovery link's fragment, else None."""
    if not isinstance(fragment, str) or not fragment.startswith(RECOVERY_PREFIX) \
            or len(fragment) > 120:
        return None
    code, _, key = fragment[len(RECOVERY_PREFIX):].partition(".")
    return (code, key) if code and key else None


def pick_options(entries: list[dict]) -> list[dict]:
    """The submissions as options of the teacher's pick (labels and values are the names,
    as text)."""
    return [{"label": e["name"], "value": e["name"]} for e in entries]


def _iso(v) -> str:
    return "—" if not isinstance(v, (int, float)) else f"{v:.3f} m/s²"


def board_table(entries: list[dict], challenge: dict) -> list:
    """The teacher's board as components, in rank order (names as text, never markup)."""
    iso = challenge.get("rank") == "iso-rms"
    head = html.P(f"Challenge: {R.challenge_text(challenge)}. {len(entries)} submission"
                  f"{'s' if len(entries) != 1 else ''}.", className="room-challenge")
    if not entries:
        return [head]

    def pct(x):
        return "—" if x is None else f"{x:.1f} %"
    version = challenge.get("version", 0)

    def mark(e):
        if e.get("challenge_version", 0) != version:
            return "scored against an earlier challenge"
        return "pass" if e["passed"] else e["status"]
    rows = [html.Tr([html.Td(str(k)), html.Td(e["name"]), html.Td(e["controller"]),
                     html.Td(pct(e["attenuation_pct"])),
                     html.Td("—" if e["peak_a"] is None else f"{e['peak_a']:.2f} A"),
                     *([html.Td(_iso(e.get("rank_value")))] if iso else []),
                     html.Td(mark(e), className="pass" if e["passed"] else "fail")])
            for k, e in enumerate(entries, 1)]
    return [head, scroll_region(html.Table([html.Thead(html.Tr([html.Th(h) for h in (
        "rank", "name", "controller", "attenuation", "peak current (whole run)",
        *(["ISO RMS acceleration"] if iso else []), "challenge")])),
        html.Tbody(rows)], className="compare-table room-table"), "Submissions")]


def room_info(code: str, role: str, href, environ=None, addresses=None) -> list:
    """The bar's join link (absolute, on :func:`.address.base_of`), and for the teacher its
    QR code, or the sentence of :func:`.address.unreachable_note` with no QR code."""
    base = address.base_of(href, environ) or ""
    link = address.absolute(base, f"/?room={code}") if base else f"/?room={code}"
    info = [html.Span("Join link: "), html.A(link, href=link, id=ids.ROOM_LINK,
                                             className="room-link")]
    if role != "teacher":
        info.append(html.Span(" Your page follows the designs the teacher pushes."))
        return info
    note = address.unreachable_note(base, environ, addresses)
    if note:
        info.append(html.P(note, id=ids.ROOM_ADDRESS_NOTE, className="room-address-note"))
        return info
    try:
        info.append(html.Img(src=qr.link_qr_src(base + "/", f"/?room={code}"), id=ids.ROOM_QR,
                             className="room-qr",
                             alt=f"QR code of the join link of room {R.show_code(code)}"))
    except ValueError:
        pass
    return info


def recovery_block(code: str, key: str, href, environ=None) -> list:
    base = address.base_of(href, environ) or ""
    link = address.absolute(base, "/" + recovery_fragment(code, key)) if base else \
        "/" + recovery_fragment(code, key)
    return [html.P("Your teacher link (shown only now): bookmark it to manage this room "
                   "from another tab or after closing this one. Keep it to yourself: it "
                   "holds the room's key.", className="room-help"),
            html.A(link, href=link, className="room-link", rel="nofollow")]


def _client() -> str:
    from flask import request

    return request.remote_addr or "?"


def _design_query(controller, params, search) -> str:
    return state.to_query(controller, params, keep=state.classroom_query(search))


def submit_failure(exc: R.RoomError) -> str:
    """The sentence beside the submit button for a refused submit."""
    if isinstance(exc, R.RoomBusy):
        return f"Not submitted, try again: {exc}"
    return f"Not submitted: {exc}"


def register(app, rooms: R.Rooms | None = None, memo=None) -> R.Rooms:
    """Attach the room's callbacks; ``rooms``: the store (default :func:`rooms.make_rooms`);
    ``memo``: the evaluation's :class:`.cache.Memo` (a student's report reads the figures
    the page's own evaluation made, a cache hit)."""
    rooms = rooms if rooms is not None else R.make_rooms()
    _register_live(app, rooms, memo)
    _register_pacing(app, rooms)
    _register_snapshots(app, rooms)
    _register_entry(app, rooms)
    _register_sharing(app, rooms)
    _register_submissions(app, rooms)
    _register_lesson(app, rooms)
    return rooms


def _register_entry(app, rooms: R.Rooms) -> None:
    """Opening, joining and leaving a room, and the room bar that shows where one is."""

    @app.callback(Output(ids.ROOM_STORE, "data"),
                  Output(ids.ROOM_JOIN_STATUS, "children", allow_duplicate=True),
                  Output(ids.ROOM_ENTRY, "open", allow_duplicate=True),
                  Output(ids.ROOM_RECOVERY, "children"),
                  Output(ids.URL, "hash", allow_duplicate=True),
                  Input(ids.ROOM_CREATE, "n_clicks"), Input(ids.ROOM_JOIN, "n_clicks"),
                  Input(ids.ROOM_LEAVE, "n_clicks"), Input(ids.ROOM_SEARCH, "data"),
                  State(ids.ROOM_CODE, "value"), State(ids.ROOM_STORE, "data"),
                  State(ids.URL, "hash"), State(ids.URL, "href"),
                  prevent_initial_call=True)
    def _enter(_c, _j, _l, search, typed, data, fragment, href):
        trig = ctx.triggered_id
        me = member(data)
        skip = (no_update,) * 5
        try:
            if trig == ids.ROOM_CREATE:
                code, key = rooms.create(_client())
                return ({"code": code, "role": "teacher", "key": key, "seen": 0, "board": -1},
                        f"Room {R.show_code(code)} is open: show the class its link or QR "
                        f"code.", no_update, recovery_block(code, key, href), no_update)
            if trig == ids.ROOM_JOIN:
                token = student_token(data)
                code = rooms.join(typed, _client(), token)
                return ({"code": code, "role": "student", "student": token, "seen": 0},
                        f"You joined room {R.show_code(code)}.", no_update, None, no_update)
            if trig == ids.ROOM_LEAVE:
                if me is not None and me["role"] == "teacher":
                    rooms.close(me["code"], me["key"], _client())  # the teacher's leaving closes it
                    return (None, f"Room {R.show_code(me['code'])} is closed.", no_update,
                            None, no_update)
                return None, "You left the room.", no_update, None, no_update
            back = parse_recovery(fragment)
            if back is not None:                # the teacher's recovery link
                code = rooms.recover(back[0], back[1], _client())
                return ({"code": code, "role": "teacher", "key": back[1], "seen": 0,
                         "board": -1}, f"You manage room {R.show_code(code)} again.",
                        no_update, None, "")
            wanted = dict(state.classroom_query(search)).get("room")
            if not wanted:
                return skip
            code = R.clean_code(wanted)
            if me is not None and me["code"] == code:
                return skip
            token = student_token(data)
            code = rooms.join(code, _client(), token)
            return ({"code": code, "role": "student", "student": token, "seen": 0},
                    f"You joined room {R.show_code(code)}.", no_update, None, no_update)
        except R.RoomError as exc:
            # beside the join box, and the entry opened so that it shows
            return (no_update, str(exc), True, no_update,
                    "" if parse_recovery(fragment) else no_update)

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
        return (False, f"Class room {R.show_code(code)}"
                       + (" (you teach)" if me["role"] == "teacher" else ""),
                room_info(code, me["role"], href), me["role"] != "teacher",
                me["role"] != "student", False)


def _register_sharing(app, rooms: R.Rooms) -> None:
    """The room's traffic: the poll that brings pushes and the board, the teacher's push."""
    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_STORE, "data", allow_duplicate=True),
                  Output(ids.ROOM_BOARD, "children"), Output(ids.ROOM_PICK, "options"),
                  Output(ids.ROOM_POLL, "interval"),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Output(ids.ROOM_JOIN_STATUS, "children", allow_duplicate=True),
                  Output(ids.ROOM_ENTRY, "open", allow_duplicate=True),
                  Output(ids.ROOM_LESSON_CHOICE, "options"),
                  Output(ids.ROOM_LESSON_STORE, "data"),
                  Input(ids.ROOM_POLL, "n_intervals"), State(ids.ROOM_STORE, "data"),
                  State(ids.URL, "search"), State(ids.ROOM_POLL, "interval"),
                  prevent_initial_call=True)
    def _poll(_n, data, search, interval):
        me = member(data)
        if me is None:
            return (no_update,) * 10
        slower = int(min(POLL_MAX_MS, max(POLL_MS, (interval if isinstance(
            interval, (int, float)) else POLL_MS) * BACKOFF)))
        try:
            info = rooms.watch(me["code"], me.get("student") or me.get("key"), _client())
            # the room's lesson, new or changed (or the page's first poll): the choice's
            # options and the lesson bar's cue to read it again
            lesson_out = (no_update, no_update)
            if info["lesson_version"] != me["lesson"]:
                me["lesson"] = info["lesson_version"]
                lesson_out = (lesson_options(info["lesson"]), info["lesson_version"])
            store_out = me if lesson_out[1] is not no_update else no_update
            quiet = (no_update, store_out, no_update, no_update, slower, no_update, no_update,
                     no_update, *lesson_out)
            if me["role"] == "student":
                if info["push_version"] <= me["seen"]:
                    return quiet
                pushed = rooms.pushed(me["code"])
                me["seen"] = pushed["version"]
                return (_design_query(pushed["controller"], pushed["params"], search), me,
                        no_update, no_update, POLL_MS, "The teacher's design arrived.",
                        no_update, no_update, *lesson_out)
            if info["board_version"] == me["board"]:
                return quiet
            version, entries = rooms.board(me["code"], me["key"], _client())
            me["board"] = version
            return (no_update, me, board_table(entries, info["challenge"]),
                    pick_options(entries), POLL_MS, no_update, no_update, no_update,
                    *lesson_out)
        except R.RoomBusy as exc:          # still a member: say so in the bar, poll slower
            return (no_update, no_update, no_update, no_update, POLL_MAX_MS, str(exc),
                    no_update, no_update, no_update, no_update)
        except R.RoomError as exc:         # the room is gone: out, and said beside the box
            return (no_update, None, no_update, no_update, no_update, no_update, str(exc),
                    True, no_update, no_update)

    @app.callback(Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_PUSH, "n_clicks"), State(ids.ROOM_STORE, "data"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _push(n, data, design):
        me = member(data)
        if not n or me is None or me["role"] != "teacher":
            return no_update if not n else "Only the room's teacher can push a design."
        controller, params, _ = views.design_from_store(design)
        try:
            version = rooms.push(me["code"], me["key"], controller, params, _client())
        except R.RoomError as exc:
            return f"Not pushed: {exc}"
        return f"Pushed to the class (push {version})."


def _register_submissions(app, rooms: R.Rooms) -> None:
    """A student's submit, and the teacher loading or removing a submission."""
    @app.callback(Output(ids.ROOM_SUBMIT_STATUS, "children"),
                  Input(ids.ROOM_SUBMIT, "n_clicks"), State(ids.ROOM_NAME, "value"),
                  State(ids.ROOM_STORE, "data"), State(ids.DESIGN_STORE, "data"),
                  running=[(Output(ids.ROOM_SUBMIT, "disabled"), True, False)],
                  prevent_initial_call=True)
    def _submit(n, name, data, design):
        me = member(data)
        if not n:
            return no_update
        if me is None or me["role"] != "student":
            return "Not submitted: join a room as a student to submit."
        controller, params, _ = views.design_from_store(design)
        try:
            entry = rooms.submit(me["code"], me["student"], name, controller, params,
                                 _client())
        except R.RoomError as exc:
            return submit_failure(exc)
        att = "—" if entry["attenuation_pct"] is None else f"{entry['attenuation_pct']:.1f} %"
        return (f"Submitted as {entry['name']}: attenuation {att}, "
                f"{'passes' if entry['passed'] else 'does not pass'} the challenge.")

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_LOAD, "n_clicks"), Input(ids.ROOM_REMOVE, "n_clicks"),
                  State(ids.ROOM_PICK, "value"), State(ids.ROOM_STORE, "data"),
                  State(ids.URL, "search"), prevent_initial_call=True)
    def _load(n, n_remove, name, data, search):
        me = member(data)
        removing = ctx.triggered_id == ids.ROOM_REMOVE
        if not (n_remove if removing else n):
            return no_update, no_update
        verb = "remove" if removing else "load"
        if me is None or me["role"] != "teacher":
            return no_update, f"Only the room's teacher can {verb} a submission."
        if not isinstance(name, str):
            return no_update, f"Pick a submission to {verb}."
        try:
            if removing:
                gone = rooms.remove(me["code"], me["key"], name, _client())
                return no_update, f"Removed {gone}'s submission."
            entry = rooms.submission(me["code"], me["key"], name, _client())
        except R.RoomError as exc:
            return no_update, str(exc)
        return (_design_query(entry["controller"], entry["params"], search),
                f"Loaded {entry['name']}'s design.")

    # the teacher's lesson file, size-checked in the browser first (the Data tab's gate: a
    # file over the cap is never sent), then here, then by the lessons' validator


def _register_lesson(app, rooms: R.Rooms) -> None:
    """The teacher's upload of the room's own lesson, and its removal."""
    app.clientside_callback(ClientsideFunction("classroom", "lessonFile"),
                            Output(ids.ROOM_LESSON_FILE, "data"),
                            Input(ids.ROOM_LESSON_UPLOAD, "contents"),
                            State(ids.ROOM_LESSON_UPLOAD, "filename"),
                            State(ids.ROOM_LESSON_LIMITS, "data"), prevent_initial_call=True)

    @app.callback(Output(ids.ROOM_LESSON_UPLOAD_STATUS, "children"),
                  Input(ids.ROOM_LESSON_FILE, "data"), Input(ids.ROOM_LESSON_REMOVE, "n_clicks"),
                  State(ids.ROOM_STORE, "data"), prevent_initial_call=True)
    def _lesson_upload(upload, n_remove, data):
        if ctx.triggered_id == ids.ROOM_LESSON_REMOVE:
            me = member(data)
            if not n_remove:
                return no_update
            if me is None or me["role"] != "teacher":
                return "Only the room's teacher can remove its lesson."
            try:
                rooms.set_lesson(me["code"], me["key"], None, _client())
            except R.RoomError as exc:
                return str(exc)
            return "The room's lesson is removed: its students' lesson choice no longer offers it."
        if upload is None:
            return no_update
        return lesson_upload_outcome(rooms, data, upload, _client())


def _register_live(app, rooms: R.Rooms, memo) -> None:
    """The live view's callbacks: the students' reports and the class grid, on their own
    slow poll (on only in a room)."""
    from ..server.cache import Memo

    memo = memo if memo is not None else Memo(None)
    evaluate_cached = memo.wrap("evaluate", views.evaluate_view)

    app.clientside_callback(
        ClientsideFunction("classroom", "livePoll"),
        Output(ids.ROOM_LIVE_POLL, "disabled"), Input(ids.ROOM_STORE, "data"))

    @app.callback(Output(ids.ROOM_LIVE_STORE, "data"), Output(ids.ROOM_CLASS_GRID, "children"),
                  Output(ids.ROOM_LOCK_STORE, "data"), Output(ids.ROOM_LOCK, "children"),
                  Input(ids.ROOM_LIVE_POLL, "n_intervals"), Input(ids.ROOM_GRID_SORT, "value"),
                  State(ids.ROOM_STORE, "data"), State(ids.ROOM_LIVE_STORE, "data"),
                  State(ids.DESIGN_STORE, "data"), State(ids.LESSON_STORE, "data"),
                  State(ids.ROOM_NAME, "value"), State(ids.EXTRA_TRACES, "value"),
                  State(ids.ROOM_LOCK_STORE, "data"), prevent_initial_call=True)
    def _live(_n, sort, data, seen, design, applied, name, extras, lock):
        me = member(data)
        if me is None:
            return no_update, no_update, None if lock is not None else no_update, no_update
        seen = seen if isinstance(seen, dict) else {}
        try:
            # a member's poll, limited like the push poll (a code it guesses is a miss)
            info = rooms.watch(me["code"], me.get("student") or me.get("key"), _client())
            lock_out = no_update if info["lock_step"] == lock else info["lock_step"]
            if me["role"] == "teacher":
                label = ("Release the class (held at step " f"{info['lock_step']})"
                         if info["lock_step"] else "Hold the class at my lesson step")
                if seen.get("class") == info["class_version"] and ctx.triggered_id == \
                        ids.ROOM_LIVE_POLL:
                    return no_update, no_update, lock_out, label
                version, rows = classlive.class_grid(rooms, me["code"], me["key"],
                                                     sort if isinstance(sort, str) else "state")
                return {"class": version}, class_grid_table(rows), lock_out, label
            controller, params, _ = views.design_from_store(design)
            out = evaluate_cached(views.design_key(controller, params),
                                  views.extras_key(extras if isinstance(extras, list) else []))
            rep = page_report(controller, params, applied, out.get("measures"),
                              lesson_loader(rooms, data))
            now = time.time()
            fresh = (rep, name) != (seen.get("rep"), seen.get("name"))
            if not fresh and now - float(seen.get("t", 0.0)) < HEARTBEAT_S:
                return no_update, no_update, lock_out, no_update
            classlive.report(rooms, me["code"], me["student"], name, controller, params, rep)
            return {"rep": rep, "name": name, "t": now}, no_update, lock_out, no_update
        except R.RoomError:
            return no_update, no_update, no_update, no_update   # the push poll says why



def _register_pacing(app, rooms: R.Rooms) -> None:
    """The teacher's controls over the class: the challenge and the step lock."""
    @app.callback(Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_CHALLENGE_SET, "n_clicks"), State(ids.ROOM_CHALLENGE, "value"),
                  State(ids.ROOM_RANK, "value"), State(ids.ROOM_STORE, "data"),
                  prevent_initial_call=True)
    def _challenge(n, goal, rank, data):
        me = member(data)
        if not n or me is None or me["role"] != "teacher":
            return no_update
        try:
            ch = rooms.set_challenge(me["code"], me["key"], R.clean_challenge(goal, rank),
                                     _client())
        except R.RoomError as exc:
            return str(exc)
        return f"The challenge is now {R.challenge_text(ch)}."

    @app.callback(Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Output(ids.ROOM_LOCK_STORE, "data", allow_duplicate=True),
                  Input(ids.ROOM_LOCK, "n_clicks"), State(ids.ROOM_STORE, "data"),
                  State(ids.LESSON_STORE, "data"), State(ids.ROOM_LOCK_STORE, "data"),
                  prevent_initial_call=True)
    def _lock(n, data, applied, lock):
        me = member(data)
        if not n or me is None or me["role"] != "teacher":
            return no_update, no_update
        try:
            if lock:
                classlive.lock(rooms, me["code"], me["key"], None)
                return "The class may move on through the lesson.", None
            step, _last = lessons.applied_step(applied, lesson_loader(rooms, data))
            if step is None:
                return ("Open a lesson (the room's lesson choice, or its link, lesson=N) and "
                        "go to the step to hold the class at.", no_update)
            held = classlive.lock(rooms, me["code"], me["key"], applied[1])
            return f"The class is held at step {held}: no one goes past it.", held
        except R.RoomError as exc:
            return str(exc), no_update


def _register_snapshots(app, rooms: R.Rooms) -> None:
    """The class snapshot and its scatter, and loading a student's current design."""
    @app.callback(Output(ids.ROOM_SCATTER, "figure"),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input(ids.ROOM_SNAPSHOT, "n_clicks"), Input(ids.ROOM_SCATTER_NAMES, "value"),
                  State(ids.ROOM_STORE, "data"), prevent_initial_call=True)
    def _snapshot(n, names, data):
        me = member(data)
        if me is None or me["role"] != "teacher":
            return no_update, no_update
        show = isinstance(names, list) and "names" in names
        try:
            if ctx.triggered_id == ids.ROOM_SNAPSHOT:
                points = classlive.snapshot(rooms, me["code"], me["key"])
                said = f"Snapshot of {len(points)} student{'s' if len(points) != 1 else ''}."
            else:
                snap = rooms.teacher_room(me["code"], me["key"], _client()).snapshot
                if not snap:
                    return no_update, no_update
                points, said = snap["points"], no_update
        except R.RoomError as exc:
            return no_update, str(exc)
        return fg.class_scatter_figure(points, names=show), said

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.ROOM_STATUS, "children", allow_duplicate=True),
                  Input({"type": ids.ROOM_LOAD_STUDENT, "index": ALL}, "n_clicks"),
                  State(ids.ROOM_STORE, "data"), State(ids.URL, "search"),
                  prevent_initial_call=True)
    def _load_student(clicks, data, search):
        me = member(data)
        trig = ctx.triggered_id
        if (me is None or me["role"] != "teacher" or not isinstance(trig, dict)
                or not any(isinstance(c, int) and c > 0 for c in (clicks or []))):
            return no_update, no_update
        try:
            controller, params, name = classlive.student_design(rooms, me["code"], me["key"],
                                                                trig.get("index"))
        except R.RoomError as exc:
            return no_update, str(exc)
        return (_design_query(controller, params, search),
                f"Loaded {name or 'the student'}'s current design.")
