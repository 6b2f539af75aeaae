"""Class rooms: a teacher's room that students join with a short code (no Dash).

A room holds the design the teacher pushed last (students' pages follow it) and the
designs students submitted under a name (the teacher's board).  Its state lives in a store
every worker of the host shares, never in process memory:

- :class:`RedisRooms` when ``REDIS_URL`` is set (keys with expiry; a room is one JSON value
  changed under a Redis lock);
- else :class:`SqliteRooms`: one SQLite file (WAL) in ``QCAR_ROOMS_DIR`` (default: ``rooms``
  in the private state root of :mod:`.statedirs`, beside the cache's; this user's, mode 0700,
  or the app refuses to start; the database and its WAL files 0600), so two gunicorn workers,
  and a restarted one, see the same rooms.

Security: the join code (:data:`CODE_LENGTH` characters of :data:`CODE_ALPHABET` from
:mod:`secrets`: 31^8 ~ 8.5e11 codes against at most :data:`MAX_ROOMS` live rooms) only lets
a student follow and submit; the teacher's key (``secrets.token_urlsafe``, stored hashed)
pushes, reads the board, loads or removes a submission and closes the room.  A class sits
behind one address (a school router, a proxy), so the limits of :data:`RATE_LIMITS` are
keyed on the room code and the student's token; the address carries only a coarse flood
guard and a guard on wrong codes (joins and polls of a room that does not exist), which is
what bounds guessing.  A refused attempt is not counted, so retrying never extends a lockout
(fixed windows).  Names are checked (:func:`clean_name`), one per student token per room (a
rename replaces it), unique after NFKC and case folding (:func:`name_slot`), and the page
renders them as text; rooms, submissions per room and design sizes are capped; a room expires
:data:`ROOM_TTL_S` after its last change.  A room may carry one lesson of its teacher's
(:meth:`Rooms.set_lesson`: a lesson file's text, checked by :func:`.lessons.parse_lesson`, at
most :data:`.lessons.MAX_LESSON_BYTES`), kept beside the room's state (its own row or key,
expiring with the room) so that the members' polls do not read it.  Every refusal is a
:class:`RoomError` whose message is one sentence for the screen; a refusal that may pass
on retry (a rate limit, the store unreachable) is a :class:`RoomBusy`.

The store sits behind a :class:`.breaker.Breaker`: a store that fails or stalls (Redis
socket timeouts of :data:`REDIS_TIMEOUT_S`, no retries) opens it, and every room call then
fails at once with :class:`RoomUnavailable` for :data:`STORE_RETRY_S`.
"""
from __future__ import annotations

import functools
import hashlib
import hmac
import json
import os
import re
import secrets
import sqlite3
import threading
import time
import unicodedata
from contextlib import contextmanager
from dataclasses import dataclass

from ...params import clean_controller, clean_params
from .breaker import Breaker

CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"[:31]   # no 0/O, 1/I
CODE_LENGTH = 8
ROOM_TTL_S = 4 * 3600.0
MAX_ROOMS = 200
MAX_SUBMISSIONS = 80
MAX_NAME_CHARS = 24
#: Largest design (its JSON) a room stores, bytes.
MAX_DESIGN_BYTES = 8_000
#: The most of a room's lesson's title its state keeps (the lesson choice's label).
MAX_LESSON_TITLE_CHARS = 120
#: Rate limits: (events, window s).  ``join``, ``submit`` and ``poll`` count per room code
#: and student token (the page polls at most once a second); ``create`` per address;
#: ``flood`` every join, submit and room creation of one address (a coarse guard: a class
#: behind one router joins within it); ``miss`` the wrong codes of one address (joins and
#: polls of a room that does not exist): the guessing rate.
RATE_LIMITS = {"join": (10, 60.0), "submit": (10, 60.0), "poll": (150, 60.0),
               "create": (5, 600.0), "flood": (300, 60.0), "miss": (60, 60.0)}
#: Redis socket timeouts (connect, each read or write), s: a stalled store fails this fast.
REDIS_TIMEOUT_S = 0.2
#: After a store failure, room calls fail at once this long, s, before the store is tried.
STORE_RETRY_S = 3.0
#: A room's Redis lock expires after LOCK_TIMEOUT_S and is waited for LOCK_WAIT_S at most, s.
LOCK_TIMEOUT_S, LOCK_WAIT_S = 2.0, 1.0
UNAVAILABLE = "The class room's server cannot be reached just now; try again in a moment."
#: The challenge of a new room: at least this attenuation (%) with the whole run's peak
#: phase current at most this (A).
DEFAULT_CHALLENGE = {"min_attenuation_pct": 35.0, "max_peak_a": 4.0}
#: How a board ranks the passing designs: by attenuation on the design's own scenario (most
#: first) or by the RMS sprung acceleration on the ISO road (class C, 10 m/s) at the room's
#: peak-current cap (least first).
RANKINGS = {"attenuation": "attenuation (most first)",
            "iso-rms": "RMS sprung acceleration on the ISO road (least first)"}


class RoomError(ValueError):
    """A refused room action; ``str(exc)`` is one sentence for the screen."""


class RoomBusy(RoomError):
    """A refusal that may pass on retry (a rate limit, the store unreachable): the room and
    the membership still stand."""


class RoomUnavailable(RoomBusy):
    """The room store failed, stalled or is skipped by its breaker."""


def _guarded(fn):
    """A room action through the store's breaker: skipped at once while it is open; a store
    failure opens it and becomes :class:`RoomUnavailable`."""
    @functools.wraps(fn)
    def run(self, *args, **kwargs):
        if not self.breaker.usable():
            raise RoomUnavailable(UNAVAILABLE)
        try:
            out = fn(self, *args, **kwargs)
        except RoomError:
            self.breaker.recovered()
            raise
        except self.STORE_DOWN as exc:
            self.breaker.failed(exc)
            raise RoomUnavailable(UNAVAILABLE) from None
        except self.STORE_ERRORS:
            raise RoomUnavailable(UNAVAILABLE) from None
        self.breaker.recovered()
        return out
    return run


def new_code() -> str:
    return "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))


def clean_code(text) -> str:
    """A join code as typed (any case, spaces or dashes) -> its canonical form; RoomError
    if it cannot be one."""
    if not isinstance(text, str) or len(text) > 40:
        raise RoomError("Type the room's code (8 letters and digits).")
    code = re.sub(r"[\s-]", "", text).upper()
    if len(code) != CODE_LENGTH or any(c not in CODE_ALPHABET for c in code):
        raise RoomError("That is not a room code: a code has 8 letters and digits.")
    return code


def show_code(code: str) -> str:
    """The code as shown: two groups of four (``ABCD-EFGH``)."""
    return f"{code[:4]}-{code[4:]}"


def clean_name(text) -> str:
    """A student's name for the board: 1 to :data:`MAX_NAME_CHARS` printable characters,
    spaces collapsed; RoomError otherwise."""
    if not isinstance(text, str):
        raise RoomError("Type a name to submit under.")
    name = " ".join(unicodedata.normalize("NFC", text).split())
    if not name:
        raise RoomError("Type a name to submit under.")
    if len(name) > MAX_NAME_CHARS:
        raise RoomError(f"Names are at most {MAX_NAME_CHARS} characters.")
    if any(unicodedata.category(c)[0] == "C" for c in name):
        raise RoomError("A name cannot contain control characters.")
    return name


def name_slot(name: str) -> str:
    """The board's key of a cleaned name: NFKC and case folded (``Ａｄａ``, ``ADA`` and
    ``ada`` are one name)."""
    return unicodedata.normalize("NFKC", unicodedata.normalize("NFKC", name).casefold())


def _hash(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


#: How a room stores a student's token (hashed, never as sent).
student_hash = _hash


def clean_design(controller, params) -> tuple[str, dict]:
    """The design as a room stores it (cleaned like every design); RoomError if too large."""
    if not isinstance(params, dict):
        raise RoomError("There is no design to send.")
    controller, _ = clean_controller(controller)
    params, _ = clean_params(params)
    if len(json.dumps(params)) > MAX_DESIGN_BYTES:
        raise RoomError("That design is too large to share.")
    return controller, params


def clean_challenge(goal, rank, cap_a=None) -> dict:
    """A room's challenge from the teacher's words: a ``goal`` in the grammar of
    :mod:`qcar_web.goals` (empty: the default's attenuation and current bounds), a ``rank``
    of :data:`RANKINGS`; RoomError with the goal's own sentence if it cannot be read."""
    from ...goals import GoalError, parse_goal

    out = dict(DEFAULT_CHALLENGE)
    if cap_a is not None:
        out["max_peak_a"] = float(cap_a)
    if isinstance(goal, str) and goal.strip():
        try:
            out["goal"] = parse_goal(goal).source
        except GoalError as exc:
            raise RoomError(f"The challenge's goal: {exc}") from None
    out["rank"] = rank if isinstance(rank, str) and rank in RANKINGS else "attenuation"
    return out


def _iso_rms(controller: str, params: dict, cap_a: float) -> float | None:
    """RMS sprung acceleration (m/s^2) of the design on the ISO road at the room's cap."""
    from ...metrics import rms
    from ...params import controller_from_params, scenario_from_params
    from ...simulation import simulate

    p = {**params, "road": "iso", "iso-class": "C", "iso-speed": 10.0,
         "current-limit": min(float(params.get("current-limit", cap_a)), cap_a)}
    p, _ = clean_params(p)
    res = simulate(controller_from_params(controller, p), **scenario_from_params(p).kwargs())
    if res.diverged or not res.t.size:
        return None
    return float(rms(res.sprung_acceleration))


def score(controller: str, params: dict, challenge: dict) -> dict:
    """The board's figures of a design: ``attenuation_pct`` (None off the cam or when it
    cannot be measured), ``peak_a`` (largest phase current over the whole run), ``passed``
    against ``challenge`` (its ``goal`` when it has one, else its attenuation and current
    bounds), ``rank_value`` (by its ``rank``) and ``status`` (a short sentence)."""
    if challenge.get("goal") or challenge.get("rank", "attenuation") != "attenuation":
        return _score_goal(controller, params, challenge)
    from ...params import controller_from_params, scenario_from_params
    from ...simulation import simulate
    from ..viewmodels.views import DESIGN_ERRORS

    try:
        scen = scenario_from_params(params)
        res = simulate(controller_from_params(controller, params), **scen.kwargs())
        if res.diverged:
            return {"attenuation_pct": None, "peak_a": None, "passed": False,
                    "status": "diverged"}
        peak = float(abs(res.phase_currents).max()) if res.t.size else 0.0
        try:
            att = float(res.attenuation_pct)
        except DESIGN_ERRORS:
            att = None
    except DESIGN_ERRORS as exc:
        return {"attenuation_pct": None, "peak_a": None, "passed": False,
                "status": f"cannot run: {str(exc)[:80]}"}
    ok = (att is not None and att >= challenge["min_attenuation_pct"]
          and peak <= challenge["max_peak_a"])
    return {"attenuation_pct": att, "peak_a": peak, "passed": ok,
            "status": "pass" if ok else "not yet"}


def _score_goal(controller: str, params: dict, challenge: dict) -> dict:
    """:func:`score` for a challenge with a goal or a ranking other than attenuation: the
    goal is checked against the dashboard's own evaluation (its loop margins too)."""
    from ...goals import goal_values, parse_goal
    from ..viewmodels.views import DESIGN_ERRORS, evaluate

    out = evaluate(controller, params, detail=False)
    m = out.get("measures") or {}
    att, peak = m.get("att_pct"), m.get("current_peak_a")
    if peak is None:
        return {"attenuation_pct": None, "peak_a": None, "passed": False, "rank_value": None,
                "status": "cannot run: " + " ".join(out.get("warnings", []))[:80]}
    if challenge.get("goal"):
        ok = parse_goal(challenge["goal"]).check(goal_values(m, controller, params)).met
    else:
        ok = (att is not None and att >= challenge["min_attenuation_pct"]
              and peak <= challenge["max_peak_a"])
    value = att
    if challenge.get("rank") == "iso-rms":
        try:
            value = _iso_rms(controller, params, challenge["max_peak_a"])
        except DESIGN_ERRORS:
            value = None
    return {"attenuation_pct": att, "peak_a": peak, "passed": bool(ok), "rank_value": value,
            "status": "pass" if ok else "not yet"}


def challenge_text(ch: dict) -> str:
    rank = ch.get("rank", "attenuation")
    shown = "goal" in ch or rank != "attenuation"
    ranked = f"; ranked by {RANKINGS.get(rank, RANKINGS['attenuation'])}" if shown else ""
    if ch.get("goal"):
        return f"the goal {ch['goal']}{ranked}"
    return (f"at least {ch['min_attenuation_pct']:g} % attenuation with the whole run's peak "
            f"phase current within {ch['max_peak_a']:g} A{ranked}")


def ranked(entries: list[dict], challenge: dict) -> list[dict]:
    """The board's entries in rank order: passing designs first, then by the challenge's
    ranking (attenuation most first; the ISO road's RMS acceleration least first); entries
    scored against an earlier challenge last."""
    version = challenge.get("version", 0)
    low_first = challenge.get("rank") == "iso-rms"

    def key(e):
        v = e.get("rank_value", e.get("attenuation_pct"))
        v = (v if low_first else -v) if isinstance(v, (int, float)) else float("inf")
        return (e.get("challenge_version", 0) != version, not e.get("passed"), v, -e["t"])
    return sorted(entries, key=key)


@dataclass
class Room:
    """One room's state (what the store keeps as JSON)."""

    code: str
    key_hash: str
    created: float
    expires: float
    challenge: dict
    push: dict | None = None          # {"version", "controller", "params"}
    subs: dict | None = None          # {name casefolded: {...}}
    board_version: int = 0
    states: dict | None = None        # the live view: {student hash: state} (.classlive)
    lock_step: int | None = None      # pacing: the lesson step the class cannot pass
    snapshot: dict | None = None      # {"t", "points"}: the class's figures, frozen
    class_version: int = 0
    lesson: dict | None = None        # the teacher's lesson: {"version", "title", "steps",
    #                                   "bytes"}; its text is kept beside (_load_lesson)
    lesson_version: int = 0

    def to_json(self) -> str:
        return json.dumps(self.__dict__)

    @classmethod
    def from_json(cls, text) -> "Room":
        return cls(**json.loads(text))


class Rooms:
    """The room actions over a backend's ``_load``/``_save``/``_delete``/``_count``/
    ``_locked``/``_peek``/``_take``; every public action goes through the breaker."""

    now = staticmethod(time.time)
    #: Exceptions that mean the store is down or stalled (open the breaker).
    STORE_DOWN: tuple = (OSError,)
    #: Other store exceptions (the call fails with RoomUnavailable; the breaker stays).
    STORE_ERRORS: tuple = ()

    def __init__(self, retry_after_s: float = STORE_RETRY_S):
        self.breaker = Breaker("room store", retry_after_s=retry_after_s,
                               action="room actions refused")

    # -- backends implement -------------------------------------------------------------
    def _load(self, code: str) -> Room | None:
        raise NotImplementedError

    def _save(self, room: Room) -> None:
        raise NotImplementedError

    def _delete(self, code: str) -> None:
        raise NotImplementedError

    def _count(self) -> int:
        raise NotImplementedError

    def _load_lesson(self, code: str) -> str | None:
        """The text of room ``code``'s lesson (None without one)."""
        raise NotImplementedError

    def _save_lesson(self, code: str, text: str | None, expires: float) -> None:
        """Keep ``text`` as room ``code``'s lesson until ``expires`` (None: remove it); a
        room's ``_save`` renews it with the room, its ``_delete`` removes it."""
        raise NotImplementedError

    def _locked(self, code: str):
        raise NotImplementedError

    def _peek(self, bucket: str) -> int:
        """The events counted in ``bucket`` (a fixed window's key)."""
        raise NotImplementedError

    def _take(self, bucket: str, limit: int, window_s: float) -> bool:
        """Count one event in ``bucket`` unless it holds ``limit`` already (then False: a
        refused event is not counted)."""
        raise NotImplementedError

    # -- helpers -------------------------------------------------------------------------
    def _bucket(self, action: str, key: str) -> tuple[str, int, float]:
        n, window = RATE_LIMITS[action]
        key = _hash(str(key)[:200])[:24]               # no token or address kept in clear
        return f"{action}:{key}:{int(self.now() // window)}", n, window

    def _limit(self, action: str, key: str) -> None:
        bucket, n, window = self._bucket(action, key)
        if not self._take(bucket, n, window):
            raise RoomBusy("Too many attempts; wait a minute and try again.")

    def _guess_guard(self, client: str) -> None:
        """Refuse while ``client`` has had too many wrong codes in this window."""
        bucket, n, _ = self._bucket("miss", client)
        if self._peek(bucket) >= n:
            raise RoomBusy("Too many attempts with wrong room codes from this network; "
                           "wait a minute and try again.")

    def _open_room(self, code: str, client: str) -> Room:
        """Room ``code`` for a member's request; a missing room counts against ``client``."""
        self._guess_guard(client)
        room = self._load(code)
        if room is None or room.expires < self.now():
            bucket, n, window = self._bucket("miss", client)
            self._take(bucket, n, window)
            raise RoomError("There is no open room with that code (it may have expired "
                            "or been closed).")
        return room

    def _room(self, code: str) -> Room:
        room = self._load(code)
        if room is None or room.expires < self.now():
            raise RoomError("There is no open room with that code (it may have expired "
                            "or been closed).")
        return room

    def _teacher(self, code, key, client: str = "?") -> Room:
        code = clean_code(code)
        room = self._open_room(code, client)
        if not isinstance(key, str) or not hmac.compare_digest(_hash(key), room.key_hash):
            raise RoomError("Only the room's teacher can do that.")
        return room

    def _touch(self, room: Room) -> None:
        room.expires = self.now() + ROOM_TTL_S
        self._save(room)

    @contextmanager
    def change(self, code):
        """The open room ``code`` to change in place, saved (and its expiry renewed) on
        leaving, under the room's lock; RoomError if there is no such open room (through
        the store's breaker, like every action: RoomUnavailable when the store fails)."""
        code = clean_code(code)
        if not self.breaker.usable():
            raise RoomUnavailable(UNAVAILABLE)
        try:
            with self._locked(code):
                room = self._room(code)
                yield room
                self._touch(room)
        except self.STORE_DOWN as exc:
            self.breaker.failed(exc)
            raise RoomUnavailable(UNAVAILABLE) from None
        except self.STORE_ERRORS:
            raise RoomUnavailable(UNAVAILABLE) from None

    @_guarded
    def teacher_room(self, code, key, client: str = "?") -> Room:
        """Room ``code`` if ``key`` is its teacher's; RoomError otherwise."""
        return self._teacher(code, key, client)

    # -- actions -------------------------------------------------------------------------
    @_guarded
    def create(self, client: str = "?", challenge: dict | None = None) -> tuple[str, str]:
        """A new room: ``(code, teacher key)``."""
        self._limit("flood", client)
        self._limit("create", client)
        if self._count() >= MAX_ROOMS:
            raise RoomError("The server has as many open rooms as it allows; try again later.")
        key = secrets.token_urlsafe(24)
        for _ in range(20):
            code = new_code()
            if self._load(code) is None:
                break
        else:  # pragma: no cover - 8.5e11 codes
            raise RoomError("Could not make a new room code; try again.")
        t = self.now()
        self._save(Room(code, _hash(key), t, t + ROOM_TTL_S,
                        dict(challenge or DEFAULT_CHALLENGE), None, {}, 0))
        return code, key

    @_guarded
    def join(self, code, client: str = "?", student: str | None = None) -> str:
        """Check that a student may join room ``code``: its canonical code.  ``client``: the
        address (flood and wrong-code guards); ``student``: the student's token (the
        join limit is per code and token; None: per code and address)."""
        self._limit("flood", client)
        code = clean_code(code)
        self._open_room(code, client)
        self._limit("join", f"{code}:{student if isinstance(student, str) else client}")
        return code

    @_guarded
    def recover(self, code, key, client: str = "?") -> str:
        """The teacher's way back into room ``code`` (the recovery link): its canonical code,
        if ``key`` is its teacher's key."""
        self._limit("flood", client)
        code = clean_code(code)
        self._teacher(code, key, client)
        return code

    @_guarded
    def info(self, code) -> dict:
        """What any member may see: ``{"code", "challenge", "push_version",
        "board_version", "lock_step", "class_version", "lesson" (the teacher's lesson's
        ``{"version", "title", "steps", "bytes"}`` or None), "lesson_version"}``."""
        room = self._room(clean_code(code))
        return self._info(room)

    @staticmethod
    def _info(room: Room) -> dict:
        return {"code": room.code, "challenge": room.challenge,
                "push_version": room.push["version"] if room.push else 0,
                "board_version": room.board_version, "lock_step": room.lock_step,
                "class_version": room.class_version or 0, "lesson": room.lesson,
                "lesson_version": room.lesson_version or 0}

    @_guarded
    def watch(self, code, member: str, client: str = "?") -> dict:
        """:meth:`info` for a member's poll: limited per code and ``member`` token, and a
        missing room counts as a wrong code of ``client`` (polls cannot guess codes faster
        than joins)."""
        code = clean_code(code)
        room = self._open_room(code, client)
        self._limit("poll", f"{code}:{member}")
        return self._info(room)

    @_guarded
    def push(self, code, key, controller, params, client: str = "?") -> int:
        """The teacher sends a design to the room; returns its version.  (``client``, here
        and in every teacher action: the address, whose wrong codes are counted.)"""
        controller, params = clean_design(controller, params)
        with self._locked(clean_code(code)):
            room = self._teacher(code, key, client)
            version = (room.push["version"] if room.push else 0) + 1
            room.push = {"version": version, "controller": controller, "params": params}
            self._touch(room)
        return version

    @_guarded
    def pushed(self, code) -> dict | None:
        """The last pushed design ``{"version", "controller", "params"}`` or None."""
        return self._room(clean_code(code)).push

    @_guarded
    def submit(self, code, student: str, name, controller, params,
               client: str = "?") -> dict:
        """A student's design under ``name`` (``student``: the student's own token, so a
        name is theirs: another student cannot replace it, and a student has one name per
        room: a new name replaces the old one).  Returns the board entry."""
        self._limit("flood", client)
        name = clean_name(name)
        if not isinstance(student, str) or not 8 <= len(student) <= 64:
            raise RoomError("Join the room again before submitting.")
        controller, params = clean_design(controller, params)
        code = clean_code(code)
        self._limit("submit", f"{code}:{student}")
        room = self._open_room(code, client)
        figures = score(controller, params, room.challenge)
        who = _hash(student)
        with self._locked(code):
            room = self._room(code)
            subs = room.subs or {}
            slot = name_slot(name)
            old = subs.get(slot)
            if old is not None and old["student"] != who:
                raise RoomError("That name is taken in this room; choose another.")
            mine = [k for k, e in subs.items() if e["student"] == who and k != slot]
            if old is None and not mine and len(subs) >= MAX_SUBMISSIONS:
                raise RoomError("This room has as many submissions as it allows.")
            for k in mine:                      # a rename replaces the student's old name
                del subs[k]
            entry = {"name": name, "student": who, "controller": controller,
                     "params": params, "t": self.now(),
                     "challenge_version": room.challenge.get("version", 0), **figures}
            subs[slot] = entry
            room.subs = subs
            room.board_version += 1
            self._touch(room)
        return entry

    @_guarded
    def set_challenge(self, code, key, challenge: dict, client: str = "?") -> dict:
        """The teacher sets the room's challenge (from :func:`clean_challenge`); later
        submissions are scored against it, earlier ones are marked as scored before."""
        with self._locked(clean_code(code)):
            room = self._teacher(code, key, client)
            room.challenge = {**challenge,
                              "version": int(room.challenge.get("version", 0)) + 1}
            room.board_version += 1
            self._touch(room)
            return room.challenge

    @_guarded
    def board(self, code, key, client: str = "?") -> tuple[int, list[dict]]:
        """The teacher's board: ``(version, entries in rank order)`` (:func:`ranked`; no
        student tokens)."""
        room = self._teacher(code, key, client)
        rows = ranked(list((room.subs or {}).values()), room.challenge)
        return room.board_version, [{k: v for k, v in e.items() if k != "student"}
                                    for e in rows]

    @_guarded
    def submission(self, code, key, name, client: str = "?") -> dict:
        """One submission (teacher only), by name."""
        room = self._teacher(code, key, client)
        entry = (room.subs or {}).get(self._slot_of(name))
        if entry is None:
            raise RoomError("No such submission.")
        return entry

    @staticmethod
    def _slot_of(name) -> str:
        if not isinstance(name, str):
            raise RoomError("No such submission.")
        try:
            return name_slot(clean_name(name))
        except RoomError:
            raise RoomError("No such submission.") from None

    @_guarded
    def remove(self, code, key, name, client: str = "?") -> str:
        """The teacher removes a submission (by name); returns the name removed."""
        slot = self._slot_of(name)
        with self._locked(clean_code(code)):
            room = self._teacher(code, key, client)
            entry = (room.subs or {}).pop(slot, None)
            if entry is None:
                raise RoomError("No such submission.")
            room.board_version += 1
            self._touch(room)
        return entry["name"]

    @_guarded
    def set_lesson(self, code, key, text, client: str = "?") -> dict | None:
        """The teacher gives the room a lesson of its own: ``text``, a lesson file (bytes or
        str), checked by :func:`.lessons.parse_lesson` (the shipped lessons' validator, its
        size cap first) and kept as sent; it replaces the room's lesson before.  ``text``
        None removes it.  Returns the lesson's ``{"version", "title", "steps", "bytes"}``
        (None when removed); RoomError with the validator's sentence if it is refused."""
        from ..viewmodels import lessons

        les = None
        if text is not None:
            try:
                les = lessons.parse_lesson(text, lessons.ROOM_LESSON)
            except lessons.LessonError as exc:
                raise RoomError(f"The lesson was not accepted: {exc}") from None
            if isinstance(text, (bytes, bytearray)):
                text = bytes(text).decode("utf-8")     # parse_lesson read it as UTF-8
        code = clean_code(code)
        with self._locked(code):
            room = self._teacher(code, key, client)
            if les is None and room.lesson is None:
                raise RoomError("This room has no lesson of its own to remove.")
            version = (room.lesson_version or 0) + 1
            room.lesson = None if les is None else {
                "version": version, "title": les.title[:MAX_LESSON_TITLE_CHARS],
                "steps": len(les.steps),
                "bytes": len(text.encode("utf-8"))}
            room.lesson_version = version
            self._save_lesson(code, text, self.now() + ROOM_TTL_S)
            self._touch(room)
            return room.lesson

    @_guarded
    def lesson_text(self, code) -> str | None:
        """The text of the open room ``code``'s own lesson (what any member may open), None
        without one; RoomError if there is no such open room."""
        code = clean_code(code)
        room = self._room(code)
        return self._load_lesson(code) if room.lesson else None

    @_guarded
    def close(self, code, key, client: str = "?") -> None:
        with self._locked(clean_code(code)):
            self._teacher(code, key, client)
            self._delete(clean_code(code))


class SqliteRooms(Rooms):
    """Rooms in one SQLite file shared by every process of the host (WAL).  A change is one
    ``BEGIN IMMEDIATE`` transaction around its read and write, so the writers of every
    process queue and none loses another's change."""

    STORE_DOWN = (sqlite3.Error, OSError)

    def __init__(self, path: str):
        from .statedirs import private_file

        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        # 0600 before SQLite opens it: SQLite gives its -wal and -shm files the same mode
        self.path = private_file(path)
        self._local = threading.local()
        with self._conn() as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("CREATE TABLE IF NOT EXISTS rooms (code TEXT PRIMARY KEY, "
                       "doc TEXT NOT NULL, expires REAL NOT NULL)")
            db.execute("DROP TABLE IF EXISTS hits")      # the sliding windows of before
            db.execute("CREATE TABLE IF NOT EXISTS counters (bucket TEXT PRIMARY KEY, "
                       "n INTEGER NOT NULL, expires REAL NOT NULL)")
            db.execute("CREATE INDEX IF NOT EXISTS counters_expires ON counters (expires)")
            db.execute("CREATE TABLE IF NOT EXISTS lessons (code TEXT PRIMARY KEY, "
                       "doc TEXT NOT NULL)")
        self.close_connection()
        super().__init__()

    @contextmanager
    def _conn(self):
        tx = getattr(self._local, "tx", None)
        yield tx if tx is not None else self._connect()

    @contextmanager
    def _locked(self, code):
        if getattr(self._local, "tx", None) is not None:
            yield                               # inside a change already: part of it
            return
        db = self._connect()
        db.execute("BEGIN IMMEDIATE")
        self._local.tx = db
        try:
            yield
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise
        finally:
            self._local.tx = None

    def _connect(self) -> sqlite3.Connection:
        """This thread's connection, kept open (closing the last one of a file checkpoints
        the WAL: ~10 ms per room call); a new one in a forked process, never the parent's."""
        local = self._local
        if getattr(local, "pid", None) != os.getpid():
            local.db = sqlite3.connect(self.path, timeout=10.0, isolation_level=None)
            # WAL: NORMAL never corrupts the file; a power cut may lose the last changes
            local.db.execute("PRAGMA synchronous=NORMAL")
            local.pid, local.tx = os.getpid(), None
        return local.db

    def close_connection(self) -> None:
        """Close this thread's connection (the master's, before gunicorn forks)."""
        local = self._local
        if getattr(local, "pid", None) == os.getpid():
            local.db.close()
            local.pid = None

    def _load(self, code):
        with self._conn() as db:
            row = db.execute("SELECT doc FROM rooms WHERE code = ?", (code,)).fetchone()
        return Room.from_json(row[0]) if row else None

    def _save(self, room):
        with self._conn() as db:
            db.execute("INSERT OR REPLACE INTO rooms (code, doc, expires) VALUES (?, ?, ?)",
                       (room.code, room.to_json(), room.expires))

    def _delete(self, code):
        with self._conn() as db:
            db.execute("DELETE FROM rooms WHERE code = ?", (code,))
            db.execute("DELETE FROM lessons WHERE code = ?", (code,))

    def _count(self):
        with self._conn() as db:
            db.execute("DELETE FROM rooms WHERE expires < ?", (self.now(),))
            db.execute("DELETE FROM lessons WHERE code NOT IN (SELECT code FROM rooms)")
            return db.execute("SELECT COUNT(*) FROM rooms").fetchone()[0]

    def _load_lesson(self, code):
        # a lesson lives while its room does: an expired room's row goes with the next count
        with self._conn() as db:
            row = db.execute("SELECT l.doc FROM lessons l JOIN rooms r ON r.code = l.code "
                             "WHERE l.code = ? AND r.expires >= ?",
                             (code, self.now())).fetchone()
        return row[0] if row else None

    def _save_lesson(self, code, text, expires):
        with self._conn() as db:
            if text is None:
                db.execute("DELETE FROM lessons WHERE code = ?", (code,))
            else:
                db.execute("INSERT OR REPLACE INTO lessons (code, doc) VALUES (?, ?)",
                           (code, text))

    def _peek(self, bucket):
        with self._conn() as db:
            row = db.execute("SELECT n FROM counters WHERE bucket = ? AND expires >= ?",
                             (bucket, self.now())).fetchone()
        return row[0] if row else 0

    def _take(self, bucket, limit, window_s):
        t = self.now()
        with self._locked(bucket), self._conn() as db:
            db.execute("DELETE FROM counters WHERE expires < ?", (t,))
            row = db.execute("SELECT n FROM counters WHERE bucket = ?", (bucket,)).fetchone()
            if row and row[0] >= limit:
                return False
            db.execute("INSERT INTO counters (bucket, n, expires) VALUES (?, 1, ?) "
                       "ON CONFLICT (bucket) DO UPDATE SET n = n + 1",
                       (bucket, t + window_s + 1.0))
            return True


class RedisRooms(Rooms):
    """Rooms in Redis: one key per room (expiring with it), a sorted set of the live codes,
    a Redis lock around each change, fixed-window counters for the rate limits."""

    PREFIX = "qcar:room:"
    #: Count one event unless the window holds ``limit`` already (atomic in Redis).
    TAKE_SCRIPT = """
local n = tonumber(redis.call('GET', KEYS[1]) or '0')
if n >= tonumber(ARGV[1]) then return 0 end
if redis.call('INCR', KEYS[1]) == 1 then redis.call('EXPIRE', KEYS[1], ARGV[2]) end
return 1
"""

    def __init__(self, url: str, timeout_s: float = REDIS_TIMEOUT_S):
        import redis
        from redis.backoff import NoBackoff
        from redis.retry import Retry

        # no retries: a stalled store costs one timeout, then the breaker answers
        self.r = redis.Redis.from_url(url, socket_connect_timeout=timeout_s,
                                      socket_timeout=timeout_s, retry=Retry(NoBackoff(), 0))
        self._take_script = self.r.register_script(self.TAKE_SCRIPT)
        self.STORE_DOWN = (redis.exceptions.ConnectionError, redis.exceptions.TimeoutError,
                           OSError)
        self.STORE_ERRORS = (redis.exceptions.RedisError,)
        super().__init__()

    def _load(self, code):
        raw = self.r.get(self.PREFIX + code)
        return Room.from_json(raw) if raw else None

    def _save(self, room):
        ttl = max(1, int(room.expires - self.now()))
        pipe = self.r.pipeline()
        pipe.set(self.PREFIX + room.code, room.to_json(), ex=ttl)
        pipe.zadd(self.PREFIX + "live", {room.code: room.expires})
        if room.lesson:                         # the lesson expires with its room
            pipe.expire(self._lesson_key(room.code), ttl)
        pipe.execute()

    def _delete(self, code):
        self.r.delete(self.PREFIX + code, self._lesson_key(code))
        self.r.zrem(self.PREFIX + "live", code)

    def _lesson_key(self, code):
        return f"{self.PREFIX}lesson:{code}"

    def _load_lesson(self, code):
        raw = self.r.get(self._lesson_key(code))
        return raw.decode("utf-8") if raw is not None else None

    def _save_lesson(self, code, text, expires):
        if text is None:
            self.r.delete(self._lesson_key(code))
        else:
            self.r.set(self._lesson_key(code), text.encode("utf-8"),
                       ex=max(1, int(expires - self.now())))

    def _count(self):
        self.r.zremrangebyscore(self.PREFIX + "live", 0, self.now())
        return int(self.r.zcard(self.PREFIX + "live"))

    def _locked(self, code):
        # a change holds it for milliseconds; one left behind by a crash or a restart (the
        # append-only file keeps it) expires in LOCK_TIMEOUT_S, and nobody waits longer than
        # LOCK_WAIT_S for it: a sync worker blocked on a room lock would hold up the pages
        return self.r.lock(self.PREFIX + "lock:" + code, timeout=LOCK_TIMEOUT_S,
                           blocking_timeout=LOCK_WAIT_S, sleep=0.01)

    def _peek(self, bucket):
        return int(self.r.get(f"{self.PREFIX}hits:{bucket}") or 0)

    def _take(self, bucket, limit, window_s):
        return bool(self._take_script(keys=[f"{self.PREFIX}hits:{bucket}"],
                                      args=[int(limit), int(window_s) + 1]))


def rooms_dir(environ=None) -> str:
    """``QCAR_ROOMS_DIR`` or ``<state root>/rooms`` (beside the cache's folder)."""
    from .statedirs import state_dir

    return state_dir("QCAR_ROOMS_DIR", "rooms", environ)


def make_rooms(environ=None) -> Rooms:
    """The host's rooms: Redis when ``QCAR_ROOMS_REDIS_URL`` (a Redis that keeps its data:
    ``noeviction``, append-only) or else ``REDIS_URL`` is set, else the SQLite file in the
    private folder :func:`rooms_dir` (:func:`.statedirs.private_dir`: refused unless this
    user's with mode 0700)."""
    from .statedirs import private_dir

    environ = os.environ if environ is None else environ
    url = environ.get("QCAR_ROOMS_REDIS_URL") or environ.get("REDIS_URL")
    if url:
        return RedisRooms(url)
    folder = private_dir(rooms_dir(environ), "QCAR_ROOMS_DIR")
    return SqliteRooms(os.path.join(folder, "rooms.sqlite3"))
