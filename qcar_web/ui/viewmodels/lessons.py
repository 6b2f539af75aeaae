"""Guided lessons: the thesis's experiments step by step (no Dash).

A lesson is a plain JSON file a teacher can write (``qcar_web/lessons/<n>-<name>.json``,
shipped with the package)::

    {"format": "qcar-web-lesson", "version": 1, "title": "...",
     "steps": [{"title": "...", "controller": "leadlag", "params": {"ll-gain": 3.0},
                "text": "one or two sentences: what to look at"}, ...]}

``params`` changes the thesis's defaults (the ids of :mod:`qcar_web.params`); a step may also
carry ``expect`` (what its text claims, checked by the tests against the model) and a
``goal``: ``{"check": "phase_margin_deg >= 55", "text": "what to reach, in words",
"hints": [up to three sentences, shown one at a time], "required": false}`` (``check`` in the
grammar of :mod:`qcar_web.goals`; ``required`` keeps ``Next`` shut until it holds).
:func:`parse_lesson` validates a file and refuses, with one sentence naming the step and the
parameter, an unknown parameter id, a value out of its range or of the wrong kind, an unknown
controller, a missing title or text.  ``lesson=N`` (and ``step=K``) in the link opens it.

A class room may carry a lesson of its own (its teacher uploads the file: :mod:`.rooms` keeps
its text, checked by this same :func:`parse_lesson`); ``lesson=room`` (:data:`ROOM_LESSON`)
opens it, for the room's members only (the page's loader, :func:`.roomview.lesson_loader`).
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass

from ...goals import GoalError, parse_goal
from ...kinds import CONTROLLERS
from ...params import ALL_PARAMS, DEFAULT_CONTROLLER, DEFAULTS
from ...validation import check_json_object

FORMAT, VERSION = "qcar-web-lesson", 1
LESSONS_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), "lessons")
MAX_LESSON_BYTES = 64_000
MAX_STEPS = 30
MAX_TEXT_CHARS = 600
MAX_HINTS = 3
#: The link's ``lesson=`` of a class room's own lesson (its number in a :class:`Lesson`).
ROOM_LESSON = "room"


class LessonError(ValueError):
    """A lesson file that cannot be used; ``str(exc)`` says where and why."""


@dataclass(frozen=True)
class StepGoal:
    """What a step asks the student to reach: the parsed ``check``
    (:class:`qcar_web.goals.Goal`), its ``text``, ``hints`` and whether ``Next`` needs it."""

    check: object
    text: str
    hints: tuple
    required: bool


@dataclass(frozen=True)
class Step:
    title: str
    controller: str
    params: dict            # every parameter (defaults + the step's changes)
    changes: dict           # only what the step sets
    text: str
    expect: dict
    goal: StepGoal | None = None


@dataclass(frozen=True)
class Lesson:
    number: int | str       # a shipped lesson's number, or ROOM_LESSON
    title: str
    steps: tuple


def _check_value(where: str, pid, value):
    if not isinstance(pid, str) or pid not in ALL_PARAMS:
        raise LessonError(f"{where}: {str(pid)[:40]!r} is not a parameter id "
                          f"(the ids of the dashboard's controls, e.g. ll-gain, smc-epsilon).")
    spec = ALL_PARAMS[pid]
    if spec.kind == "choice":
        if value not in spec.choices:
            raise LessonError(f"{where}: {pid} = {str(value)[:40]!r} is not one of "
                              f"{', '.join(map(str, spec.choices))}.")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        if spec.kind == "text" and isinstance(value, str):
            cleaned, note = spec.clean(value)
            if note:
                raise LessonError(f"{where}: {note}")
            return cleaned
        raise LessonError(f"{where}: {pid} must be a number, not {str(value)[:40]!r}.")
    if not spec.min <= value <= spec.max:
        raise LessonError(f"{where}: {pid} = {value:g} is outside its range "
                          f"{spec.min:g} to {spec.max:g}{' ' + spec.unit if spec.unit else ''}.")
    return float(value) if isinstance(spec.default, float) else value


def _text(where: str, field: str, v) -> str:
    if not isinstance(v, str) or not v.strip() or len(v) > MAX_TEXT_CHARS:
        raise LessonError(f"{where} needs a {field} (text of at most {MAX_TEXT_CHARS} "
                          f"characters).")
    return v.strip()


def _goal(where: str, g) -> StepGoal | None:
    if g is None:
        return None
    if not isinstance(g, dict):
        raise LessonError(f"{where}: goal is an object with check, text and hints.")
    unknown = sorted(set(g) - {"check", "text", "hints", "required"})
    if unknown:
        raise LessonError(f"{where}: the goal has no field {str(unknown[0])[:20]!r} (check, "
                          f"text, hints, required).")
    try:
        check = parse_goal(g.get("check"))
    except GoalError as exc:
        raise LessonError(f"{where}: {exc}") from None
    hints = g.get("hints", [])
    if not isinstance(hints, list) or len(hints) > MAX_HINTS:
        raise LessonError(f"{where}: a goal has a list of at most {MAX_HINTS} hints.")
    required = g.get("required", False)
    if not isinstance(required, bool):
        raise LessonError(f"{where}: the goal's required is true or false.")
    return StepGoal(check, _text(where, "goal text", g.get("text")),
                    tuple(_text(where, "hint", h) for h in hints), required)


def parse_lesson(text, number: int | str = 0) -> Lesson:
    """A lesson from its JSON text; :class:`LessonError` with a clear sentence if invalid."""
    try:
        doc = check_json_object("The lesson file", text, MAX_LESSON_BYTES)
    except ValueError as exc:
        raise LessonError(f"{exc}.") from None
    if doc.get("format") != FORMAT:
        raise LessonError(f'A lesson file starts with "format": "{FORMAT}".')
    if doc.get("version") != VERSION:
        raise LessonError(f"This dashboard reads lesson version {VERSION}.")
    title = doc.get("title")
    if not isinstance(title, str) or not title.strip():
        raise LessonError("The lesson has no title.")
    steps = doc.get("steps")
    if not isinstance(steps, list) or not 1 <= len(steps) <= MAX_STEPS:
        raise LessonError(f"A lesson has 1 to {MAX_STEPS} steps.")
    out = []
    for k, st in enumerate(steps, 1):
        where = f"Step {k}"
        if not isinstance(st, dict):
            raise LessonError(f"{where} is not an object.")
        for field in ("title", "text"):
            _text(where, field, st.get(field))
        controller = st.get("controller", DEFAULT_CONTROLLER)
        if not isinstance(controller, str) or controller not in CONTROLLERS:
            raise LessonError(f"{where}: controller {str(controller)[:40]!r} is not one of "
                              f"{', '.join(CONTROLLERS)}.")
        changes = st.get("params", {})
        if not isinstance(changes, dict):
            raise LessonError(f"{where}: params must be an object of parameter ids and values.")
        changes = {pid: _check_value(where, pid, v) for pid, v in changes.items()}
        expect = st.get("expect", {})
        out.append(Step(st["title"].strip(), controller, {**DEFAULTS, **changes}, changes,
                        st["text"].strip(), expect if isinstance(expect, dict) else {},
                        _goal(where, st.get("goal"))))
    return Lesson(number, title.strip(), tuple(out))


def lesson_files() -> dict[int, str]:
    """``{number: path}`` of the shipped lessons (``<n>-<name>.json``)."""
    found = {}
    for name in sorted(os.listdir(LESSONS_DIR)) if os.path.isdir(LESSONS_DIR) else ():
        m = re.fullmatch(r"(\d{1,3})-[a-z0-9-]+\.json", name)
        if m:
            found[int(m.group(1))] = os.path.join(LESSONS_DIR, name)
    return found


def load_lesson(number) -> Lesson:
    """Shipped lesson ``number`` (an int or its text); LessonError if none or invalid."""
    if str(number) == ROOM_LESSON:
        raise LessonError("lesson=room is a class room's own lesson: join the room (its link "
                          "or code) to open it.")
    try:
        n = int(str(number))
    except ValueError:
        raise LessonError(f"lesson={str(number)[:20]!r} is not a lesson number.") from None
    files = lesson_files()
    if n not in files:
        raise LessonError(f"There is no lesson {n}; the lessons are "
                          f"{', '.join(map(str, sorted(files)))}.")
    with open(files[n], "rb") as fh:
        try:
            return parse_lesson(fh.read(MAX_LESSON_BYTES + 1), n)
        except LessonError as exc:
            raise LessonError(f"Lesson {n} ({os.path.basename(files[n])}): {exc}") from None


def step_of(lesson: Lesson, step) -> int:
    """A 1-based step number of ``lesson`` from the link's ``step`` (clamped; 1 if unreadable)."""
    try:
        k = int(str(step))
    except (TypeError, ValueError):
        return 1
    return min(max(k, 1), len(lesson.steps))


def catalogue() -> list[tuple[int, str]]:
    """``[(number, title)]`` of the shipped lessons that load, in order."""
    out = []
    for n in sorted(lesson_files()):
        try:
            out.append((n, load_lesson(n).title))
        except LessonError:
            continue
    return out


def _whole(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def applied_step(applied, load=load_lesson) -> tuple[Step | None, bool]:
    """``(step, whether it is the last)`` of an applied ``[lesson, step]`` (the lesson bar's
    store; the lesson a number or :data:`ROOM_LESSON`, read by ``load``), ``(None, True)``
    when none can be read."""
    if not (isinstance(applied, list) and len(applied) == 2 and _whole(applied[1])
            and (_whole(applied[0]) or applied[0] == ROOM_LESSON)):
        return None, True
    try:
        les = load(applied[0])
    except LessonError:
        return None, True
    k = min(max(applied[1], 1), len(les.steps))
    return les.steps[k - 1], k == len(les.steps)
