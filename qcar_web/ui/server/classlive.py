"""The teacher's live view of a room (no Dash): what each student's page reports, the class
grid (done / working / stuck), pacing (a step the class cannot pass) and snapshots.

A student's page reports its state through its room poll, at most every
:data:`REPORT_MIN_S` and on a change of design, step or goal: a token (stored hashed, as
the room's submissions are), a display name, the lesson step, whether the step's goal holds,
the design's headline figures and the design itself (its parameters that differ from the
defaults, so the teacher can load any student's current design).  Everything is bounded and
validated (:func:`clean_report`); a room keeps at most :data:`MAX_STUDENTS` states.
These functions work on a :class:`qcar_web.ui.server.rooms.Rooms` store through its public
``locked`` room access (:meth:`Rooms.change` / :meth:`Rooms.teacher_room`).
"""
from __future__ import annotations

import math

from ...params import DEFAULTS
from ..viewmodels.lessons import ROOM_LESSON
from . import rooms as R

#: Most students whose state a room keeps; the shortest gap between two saved reports of one
#: student (s); no change for this long is "stuck" (s); a goal failing after this many design
#: changes at one step is "stuck" too.
MAX_STUDENTS = 120
REPORT_MIN_S = 2.0
STUCK_AFTER_S = 120.0
STUCK_TRIES = 6
#: The grid's states, in their sort order.
STATES = ("stuck", "working", "done")


def _number(v, lo: float, hi: float):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return float(v) if ok and lo <= v <= hi else None


def clean_report(report) -> dict:
    """A page's report, bounded: ``{"lesson", "step"}`` (ints, 0 without a lesson; the
    lesson :data:`.lessons.ROOM_LESSON` for the room's own),
    ``goal_met`` (True/False, None without a goal), ``attenuation_pct``, ``peak_a`` (floats
    or None), ``sig`` (the design's short signature); RoomError if it is not an object."""
    if not isinstance(report, dict):
        raise R.RoomError("The page's report could not be read.")
    les, step = report.get("lesson"), report.get("step")
    met = report.get("goal_met")
    sig = report.get("sig")
    if les != ROOM_LESSON:
        les = int(les) if _number(les, 0, 999) is not None else 0
    return {"lesson": les,
            "step": int(step) if _number(step, 0, 99) is not None else 0,
            "goal_met": met if isinstance(met, bool) else None,
            "attenuation_pct": _number(report.get("attenuation_pct"), -1e4, 100.0),
            "peak_a": _number(report.get("peak_a"), 0.0, 1e4),
            "sig": sig[:16] if isinstance(sig, str) and sig.isalnum() else ""}


def state_of(entry: dict, now: float) -> str:
    """``"done"`` (the step's goal holds), ``"stuck"`` (no change for
    :data:`STUCK_AFTER_S`, or the goal still failing after :data:`STUCK_TRIES` changes at
    this step) or ``"working"``."""
    if entry.get("goal_met") is True:
        return "done"
    if now - entry.get("changed", now) >= STUCK_AFTER_S:
        return "stuck"
    if entry.get("goal_met") is False and entry.get("tries", 0) >= STUCK_TRIES:
        return "stuck"
    return "working"


def report(rooms: R.Rooms, code, student, name, controller, params, page_report) -> bool:
    """Save a student's state in room ``code``; False when it came sooner than
    :data:`REPORT_MIN_S` after the last one saved and changed nothing (not saved)."""
    if not isinstance(student, str) or not 8 <= len(student) <= 64:
        raise R.RoomError("Join the room again.")
    rep = clean_report(page_report)
    try:
        shown = R.clean_name(name)
    except R.RoomError:
        shown = ""
    controller, params = R.clean_design(controller, params)
    changes = {k: v for k, v in params.items() if DEFAULTS.get(k) != v}
    who = R.student_hash(student)
    with rooms.change(code) as room:
        states = dict(room.states or {})
        old = states.get(who)
        now = rooms.now()
        same = (old is not None and old["sig"] == rep["sig"] and old["step"] == rep["step"]
                and old["lesson"] == rep["lesson"] and old["goal_met"] == rep["goal_met"]
                and old["name"] == shown)
        if same and now - old["t"] < REPORT_MIN_S:
            return False
        if old is None and len(states) >= MAX_STUDENTS:
            raise R.RoomError("This room follows as many students as it allows.")
        moved = old is None or old["sig"] != rep["sig"]
        new_step = old is None or (old["lesson"], old["step"]) != (rep["lesson"], rep["step"])
        tries = 0 if new_step else old.get("tries", 0) + (1 if moved else 0)
        states[who] = {**rep, "name": shown, "controller": controller, "changes": changes,
                       "t": now, "changed": now if moved or new_step else old["changed"],
                       "tries": tries}
        room.states = states
        room.class_version = (room.class_version or 0) + (0 if same else 1)
    return True


def class_grid(rooms: R.Rooms, code, key, sort: str = "state") -> tuple[int, list[dict]]:
    """The teacher's grid: ``(version, rows)``, one row per student: ``{"id" (opaque, for
    loading), "name", "state", "lesson", "step", "goal_met", "attenuation_pct", "peak_a",
    "idle_s"}``, sorted by ``sort`` (``"state"``: stuck first, ``"name"``, ``"attenuation"``:
    best first)."""
    room = rooms.teacher_room(code, key)
    now = rooms.now()
    rows = []
    for who, e in (room.states or {}).items():
        rows.append({"id": who[:16], "name": e["name"] or "(no name yet)",
                     "state": state_of(e, now), "lesson": e["lesson"], "step": e["step"],
                     "goal_met": e["goal_met"], "attenuation_pct": e["attenuation_pct"],
                     "peak_a": e["peak_a"], "controller": e["controller"],
                     "idle_s": max(0.0, now - e["changed"])})
    if sort == "name":
        rows.sort(key=lambda r: r["name"].casefold())
    elif sort == "attenuation":
        rows.sort(key=lambda r: -(r["attenuation_pct"] if r["attenuation_pct"] is not None
                                  else -math.inf))
    else:
        rows.sort(key=lambda r: (STATES.index(r["state"]), r["name"].casefold()))
    return room.class_version or 0, rows


def student_design(rooms: R.Rooms, code, key, row_id) -> tuple[str, dict, str]:
    """A student's current design (teacher only), by the grid row's ``id``:
    ``(controller, params, name)``."""
    room = rooms.teacher_room(code, key)
    if isinstance(row_id, str):
        for who, e in (room.states or {}).items():
            if who[:16] == row_id:
                return e["controller"], {**DEFAULTS, **e["changes"]}, e["name"]
    raise R.RoomError("That student's page has not reported yet.")


def lock(rooms: R.Rooms, code, key, step) -> int | None:
    """Hold the class at lesson ``step`` (students cannot go past it); None releases."""
    rooms.teacher_room(code, key)
    value = int(step) if _number(step, 1, 99) is not None else None
    with rooms.change(code) as room:
        room.lock_step = value
        room.class_version = (room.class_version or 0) + 1
    return value


def snapshot(rooms: R.Rooms, code, key) -> list[dict]:
    """Freeze every student's current figures (teacher only): the points of the class's
    scatter, ``{"name", "attenuation_pct", "peak_a", "controller"}``, also kept in the room."""
    rooms.teacher_room(code, key)
    with rooms.change(code) as room:
        points = [{"name": e["name"] or "(no name yet)", "attenuation_pct": e["attenuation_pct"],
                   "peak_a": e["peak_a"], "controller": e["controller"]}
                  for e in (room.states or {}).values()]
        room.snapshot = {"t": rooms.now(), "points": points}
        room.class_version = (room.class_version or 0) + 1
    return points
