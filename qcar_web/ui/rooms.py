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
pushes, reads the board, loads a submission and closes the room.  Joins and room creations
are rate-limited per client; names are checked (:func:`clean_name`) and the page renders
them as text; rooms, submissions per room and design sizes are capped; a room expires
:data:`ROOM_TTL_S` after its last change.  Every refusal is a :class:`RoomError` whose
message is one sentence for the screen.
"""
from __future__ import annotations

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

from ..params import clean_controller, clean_params

CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"[:31]   # no 0/O, 1/I
CODE_LENGTH = 8
ROOM_TTL_S = 4 * 3600.0
MAX_ROOMS = 200
MAX_SUBMISSIONS = 80
MAX_NAME_CHARS = 24
#: Largest design (its JSON) a room stores, bytes.
MAX_DESIGN_BYTES = 8_000
#: Rate limits: (events, window s) per client and action.
RATE_LIMITS = {"join": (20, 60.0), "create": (5, 600.0), "submit": (20, 60.0)}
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
    from ..goals import GoalError, parse_goal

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
    from ..metrics import rms
    from ..params import controller_from_params, scenario_from_params
    from ..simulation import simulate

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
    from ..params import controller_from_params, scenario_from_params
    from ..simulation import simulate
    from .views import DESIGN_ERRORS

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
    from ..goals import goal_values, parse_goal
    from .views import DESIGN_ERRORS, evaluate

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

    def to_json(self) -> str:
        return json.dumps(self.__dict__)

    @classmethod
    def from_json(cls, text) -> "Room":
        return cls(**json.loads(text))


class Rooms:
    """The room actions over a backend's ``_load``/``_save``/``_locked``/``_hit``."""

    now = staticmethod(time.time)

    # -- backends implement -------------------------------------------------------------
    def _load(self, code: str) -> Room | None:
        raise NotImplementedError

    def _save(self, room: Room) -> None:
        raise NotImplementedError

    def _delete(self, code: str) -> None:
        raise NotImplementedError

    def _count(self) -> int:
        raise NotImplementedError

    def _locked(self, code: str):
        raise NotImplementedError

    def _hit(self, bucket: str, window_s: float) -> int:
        """Count one event in ``bucket`` for ``window_s``; returns the count in the window."""
        raise NotImplementedError

    # -- helpers -------------------------------------------------------------------------
    def _limit(self, action: str, client: str) -> None:
        n, window = RATE_LIMITS[action]
        client = str(client)[:64] or "?"
        if self._hit(f"{action}:{client}", window) > n:
            raise RoomError("Too many attempts; wait a minute and try again.")

    def _room(self, code: str) -> Room:
        room = self._load(code)
        if room is None or room.expires < self.now():
            raise RoomError("There is no open room with that code (it may have expired).")
        return room

    def _teacher(self, code, key) -> Room:
        code = clean_code(code)
        room = self._room(code)
        if not isinstance(key, str) or not hmac.compare_digest(_hash(key), room.key_hash):
            raise RoomError("Only the room's teacher can do that.")
        return room

    def _touch(self, room: Room) -> None:
        room.expires = self.now() + ROOM_TTL_S
        self._save(room)

    @contextmanager
    def change(self, code):
        """The open room ``code`` to change in place, saved (and its expiry renewed) on
        leaving, under the room's lock; RoomError if there is no such open room."""
        code = clean_code(code)
        with self._locked(code):
            room = self._room(code)
            yield room
            self._touch(room)

    def teacher_room(self, code, key) -> Room:
        """Room ``code`` if ``key`` is its teacher's; RoomError otherwise."""
        return self._teacher(code, key)

    # -- actions -------------------------------------------------------------------------
    def create(self, client: str = "?", challenge: dict | None = None) -> tuple[str, str]:
        """A new room: ``(code, teacher key)``."""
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

    def join(self, code, client: str = "?") -> str:
        """Check that a student may join room ``code``: its canonical code."""
        self._limit("join", client)
        code = clean_code(code)
        self._room(code)
        return code

    def info(self, code) -> dict:
        """What any member may see: ``{"code", "challenge", "push_version",
        "board_version", "lock_step", "class_version"}``."""
        room = self._room(clean_code(code))
        return {"code": room.code, "challenge": room.challenge,
                "push_version": room.push["version"] if room.push else 0,
                "board_version": room.board_version, "lock_step": room.lock_step,
                "class_version": room.class_version or 0}

    def push(self, code, key, controller, params) -> int:
        """The teacher sends a design to the room; returns its version."""
        controller, params = clean_design(controller, params)
        with self._locked(clean_code(code)):
            room = self._teacher(code, key)
            version = (room.push["version"] if room.push else 0) + 1
            room.push = {"version": version, "controller": controller, "params": params}
            self._touch(room)
        return version

    def pushed(self, code) -> dict | None:
        """The last pushed design ``{"version", "controller", "params"}`` or None."""
        return self._room(clean_code(code)).push

    def submit(self, code, student: str, name, controller, params,
               client: str = "?") -> dict:
        """A student's design under ``name`` (``student``: the student's own token, so a
        name is theirs: another student cannot replace it).  Returns the board entry."""
        self._limit("submit", client)
        name = clean_name(name)
        if not isinstance(student, str) or not 8 <= len(student) <= 64:
            raise RoomError("Join the room again before submitting.")
        controller, params = clean_design(controller, params)
        code = clean_code(code)
        room = self._room(code)
        figures = score(controller, params, room.challenge)
        with self._locked(code):
            room = self._room(code)
            subs = room.subs or {}
            slot = name.casefold()
            old = subs.get(slot)
            if old is not None and old["student"] != _hash(student):
                raise RoomError("That name is taken in this room; choose another.")
            if old is None and len(subs) >= MAX_SUBMISSIONS:
                raise RoomError("This room has as many submissions as it allows.")
            entry = {"name": name, "student": _hash(student), "controller": controller,
                     "params": params, "t": self.now(),
                     "challenge_version": room.challenge.get("version", 0), **figures}
            subs[slot] = entry
            room.subs = subs
            room.board_version += 1
            self._touch(room)
        return entry

    def set_challenge(self, code, key, challenge: dict) -> dict:
        """The teacher sets the room's challenge (from :func:`clean_challenge`); later
        submissions are scored against it, earlier ones are marked as scored before."""
        with self._locked(clean_code(code)):
            room = self._teacher(code, key)
            room.challenge = {**challenge,
                              "version": int(room.challenge.get("version", 0)) + 1}
            room.board_version += 1
            self._touch(room)
            return room.challenge

    def board(self, code, key) -> tuple[int, list[dict]]:
        """The teacher's board: ``(version, entries in rank order)`` (:func:`ranked`; no
        student tokens)."""
        room = self._teacher(code, key)
        rows = ranked(list((room.subs or {}).values()), room.challenge)
        return room.board_version, [{k: v for k, v in e.items() if k != "student"}
                                    for e in rows]

    def submission(self, code, key, name) -> dict:
        """One submission (teacher only), by name."""
        room = self._teacher(code, key)
        if not isinstance(name, str):
            raise RoomError("No such submission.")
        entry = (room.subs or {}).get(name.casefold())
        if entry is None:
            raise RoomError("No such submission.")
        return entry

    def close(self, code, key) -> None:
        with self._locked(clean_code(code)):
            self._teacher(code, key)
            self._delete(clean_code(code))


class SqliteRooms(Rooms):
    """Rooms in one SQLite file shared by every process of the host (WAL).  A change is one
    ``BEGIN IMMEDIATE`` transaction around its read and write, so the writers of every
    process queue and none loses another's change."""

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
            db.execute("CREATE TABLE IF NOT EXISTS hits (bucket TEXT NOT NULL, t REAL NOT NULL)")
            db.execute("CREATE INDEX IF NOT EXISTS hits_bucket ON hits (bucket, t)")

    @contextmanager
    def _conn(self):
        tx = getattr(self._local, "tx", None)
        if tx is not None:
            yield tx
            return
        db = sqlite3.connect(self.path, timeout=10.0, isolation_level=None)
        try:
            yield db
        finally:
            db.close()

    @contextmanager
    def _locked(self, code):
        db = sqlite3.connect(self.path, timeout=10.0, isolation_level=None)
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
            db.close()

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

    def _count(self):
        with self._conn() as db:
            db.execute("DELETE FROM rooms WHERE expires < ?", (self.now(),))
            return db.execute("SELECT COUNT(*) FROM rooms").fetchone()[0]

    def _hit(self, bucket, window_s):
        t = self.now()
        with self._locked(bucket), self._conn() as db:
            db.execute("DELETE FROM hits WHERE t < ?", (t - 3600.0,))
            db.execute("INSERT INTO hits (bucket, t) VALUES (?, ?)", (bucket, t))
            return db.execute("SELECT COUNT(*) FROM hits WHERE bucket = ? AND t >= ?",
                              (bucket, t - window_s)).fetchone()[0]


class RedisRooms(Rooms):
    """Rooms in Redis: one key per room (expiring with it), a sorted set of the live codes,
    a Redis lock around each change, fixed-window counters for the rate limits."""

    PREFIX = "qcar:room:"

    def __init__(self, url: str):
        import redis

        self.r = redis.Redis.from_url(url, socket_connect_timeout=2.0, socket_timeout=2.0)

    def _load(self, code):
        raw = self.r.get(self.PREFIX + code)
        return Room.from_json(raw) if raw else None

    def _save(self, room):
        ttl = max(1, int(room.expires - self.now()))
        pipe = self.r.pipeline()
        pipe.set(self.PREFIX + room.code, room.to_json(), ex=ttl)
        pipe.zadd(self.PREFIX + "live", {room.code: room.expires})
        pipe.execute()

    def _delete(self, code):
        self.r.delete(self.PREFIX + code)
        self.r.zrem(self.PREFIX + "live", code)

    def _count(self):
        self.r.zremrangebyscore(self.PREFIX + "live", 0, self.now())
        return int(self.r.zcard(self.PREFIX + "live"))

    def _locked(self, code):
        return self.r.lock(self.PREFIX + "lock:" + code, timeout=10, blocking_timeout=10)

    def _hit(self, bucket, window_s):
        key = f"{self.PREFIX}hits:{bucket}:{int(self.now() // window_s)}"
        pipe = self.r.pipeline()
        pipe.incr(key)
        pipe.expire(key, int(window_s) + 1)
        return int(pipe.execute()[0])


def rooms_dir(environ=None) -> str:
    """``QCAR_ROOMS_DIR`` or ``<state root>/rooms`` (beside the cache's folder)."""
    from .statedirs import state_dir

    return state_dir("QCAR_ROOMS_DIR", "rooms", environ)


def make_rooms(environ=None) -> Rooms:
    """The host's rooms: Redis when ``REDIS_URL`` is set, else the SQLite file in the
    private folder :func:`rooms_dir` (:func:`.statedirs.private_dir`: refused unless this
    user's with mode 0700)."""
    from .statedirs import private_dir

    environ = os.environ if environ is None else environ
    if environ.get("REDIS_URL"):
        return RedisRooms(environ["REDIS_URL"])
    folder = private_dir(rooms_dir(environ), "QCAR_ROOMS_DIR")
    return SqliteRooms(os.path.join(folder, "rooms.sqlite3"))
