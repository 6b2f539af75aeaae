"""Class rooms (qcar_web.ui.server.rooms): codes, keys, push and follow, submissions and the board,
caps, rate limits, expiry, two processes on one SQLite file, and the same on Redis."""
import multiprocessing as mp

import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui.server import rooms as R


@pytest.fixture
def rooms(tmp_path):
    return R.SqliteRooms(str(tmp_path / "rooms.sqlite3"))


def _gain(g):
    return dict(DEFAULTS, **{"ll-gain": g})


def test_codes_are_long_random_and_forgiving_to_type():
    codes = {R.new_code() for _ in range(2000)}
    assert len(codes) == 2000
    assert all(len(c) == 8 and set(c) <= set(R.CODE_ALPHABET) for c in codes)
    assert len(R.CODE_ALPHABET) ** R.CODE_LENGTH > 1e11
    c = R.new_code()
    assert R.clean_code(R.show_code(c).lower()) == c
    for bad in ("", "ABC", "ABCD-EFG0", None, 12, "x" * 100):
        with pytest.raises(R.RoomError):
            R.clean_code(bad)


def test_teacher_pushes_students_follow(rooms):
    code, key = rooms.create("t")
    assert rooms.join(R.show_code(code), "s1") == code
    assert rooms.pushed(code) is None
    v = rooms.push(code, key, "smc", dict(DEFAULTS, **{"smc-epsilon": 0.012}))
    got = rooms.pushed(code)
    assert v == 1 and got["version"] == 1 and got["controller"] == "smc"
    assert got["params"]["smc-epsilon"] == 0.012
    assert rooms.push(code, key, "leadlag", _gain(6.0)) == 2
    assert rooms.info(code)["push_version"] == 2


def test_the_join_code_is_not_the_teachers_key(rooms):
    code, key = rooms.create("t")
    for wrong in (None, "", code, key[:-1] + ("A" if key[-1] != "A" else "B")):
        with pytest.raises(R.RoomError, match="teacher"):
            rooms.push(code, wrong, "leadlag", DEFAULTS)
        with pytest.raises(R.RoomError, match="teacher"):
            rooms.board(code, wrong)
        with pytest.raises(R.RoomError, match="teacher"):
            rooms.close(code, wrong)
    rooms.close(code, key)
    with pytest.raises(R.RoomError, match="no open room"):
        rooms.join(code, "s")


def test_submissions_reach_the_board_with_their_figures(rooms):
    code, key = rooms.create("t")
    low = rooms.submit(code, "student-aaaa", "Ada", "leadlag", _gain(3.0), "a")
    high = rooms.submit(code, "student-bbbb", "Bo", "leadlag", _gain(12.0), "b")
    version, board = rooms.board(code, key)
    assert version == 2 and [e["name"] for e in board] == ["Bo", "Ada"]
    assert all("student" not in e for e in board)
    # the figures are the run's own: a gain of 12 (as-run) exceeds 4 A, so it fails
    assert high["peak_a"] > 4.0 and high["passed"] is False
    assert low["attenuation_pct"] is not None
    assert low["passed"] == (low["attenuation_pct"] >= 35 and low["peak_a"] <= 4.0)
    assert rooms.submission(code, key, "ada")["params"]["ll-gain"] == 3.0
    # a name belongs to its student; they may resubmit, others may not take it
    rooms.submit(code, "student-aaaa", "ADA", "leadlag", _gain(4.0), "a")
    with pytest.raises(R.RoomError, match="taken"):
        rooms.submit(code, "student-cccc", "ada", "leadlag", _gain(4.0), "c")
    assert len(rooms.board(code, key)[1]) == 2


@pytest.mark.parametrize("name", ["", "   ", "x" * 25, "a\x00b", None, 5])
def test_bad_names_get_a_sentence(rooms, name):
    code, _ = rooms.create("t")
    with pytest.raises(R.RoomError) as err:
        rooms.submit(code, "student-aaaa", name, "leadlag", DEFAULTS, "a")
    assert str(err.value).endswith(".")


def test_names_are_kept_as_text():
    assert R.clean_name("  <b>Ada</b>  Lovelace ") == "<b>Ada</b> Lovelace"


def test_caps_and_rate_limits(rooms, monkeypatch):
    monkeypatch.setattr(R, "MAX_SUBMISSIONS", 3)
    code, key = rooms.create("t")
    for k in range(3):
        rooms.submit(code, f"student-{k:04d}", f"s{k}", "leadlag", DEFAULTS, f"c{k}")
    with pytest.raises(R.RoomError, match="as many submissions"):
        rooms.submit(code, "student-9999", "late", "leadlag", DEFAULTS, "c9")
    n, _ = R.RATE_LIMITS["join"]
    for _ in range(n):
        rooms.join(code, "same-client")
    with pytest.raises(R.RoomError, match="Too many"):
        rooms.join(code, "same-client")
    rooms.join(code, "another-client")
    monkeypatch.setattr(R, "MAX_ROOMS", 2)
    rooms.create("t2")
    with pytest.raises(R.RoomError, match="as many open rooms"):
        rooms.create("t3")
    monkeypatch.setattr(R, "MAX_DESIGN_BYTES", 100)
    with pytest.raises(R.RoomError, match="too large"):
        rooms.push(code, key, "leadlag", DEFAULTS)
    with pytest.raises(R.RoomError, match="no design"):
        R.clean_design("leadlag", "not a dict")


def test_rooms_expire(rooms):
    code, _ = rooms.create("t")
    t = rooms.now()
    rooms.now = lambda: t + R.ROOM_TTL_S + 1
    with pytest.raises(R.RoomError, match="expired"):
        rooms.join(code, "s")
    assert rooms._count() == 0


def _push_from_another_process(path, code, key, q):
    other = R.SqliteRooms(path)
    q.put(other.push(code, key, "fuzzy", DEFAULTS))


def test_every_process_of_the_host_sees_the_same_rooms(tmp_path):
    path = str(tmp_path / "rooms.sqlite3")
    first = R.SqliteRooms(path)
    code, key = first.create("t")
    q = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=_push_from_another_process,
                                        args=(path, code, key, q))
    p.start()
    p.join(60)
    assert q.get(timeout=5) == 1
    assert first.pushed(code)["controller"] == "fuzzy"
    # a "restarted worker": a new instance on the same file
    assert R.SqliteRooms(path).pushed(code)["version"] == 1


def test_make_rooms_follows_the_environment(tmp_path):
    r = R.make_rooms({"QCAR_ROOMS_DIR": str(tmp_path / "r")})
    assert isinstance(r, R.SqliteRooms) and r.path.startswith(str(tmp_path))
    assert isinstance(R.make_rooms({"REDIS_URL": "redis://127.0.0.1:1/0"}), R.RedisRooms)


@pytest.mark.redis
def test_redis_rooms(redis_server):
    rooms = R.RedisRooms(redis_server.url)
    code, key = rooms.create("t")
    assert rooms.push(code, key, "lq", DEFAULTS) == 1
    assert R.RedisRooms(redis_server.url).pushed(code)["controller"] == "lq"
    rooms.submit(code, "student-aaaa", "Ada", "leadlag", _gain(3.0), "a")
    assert [e["name"] for e in rooms.board(code, key)[1]] == ["Ada"]
    with pytest.raises(R.RoomError, match="teacher"):
        rooms.board(code, "nope")
    assert rooms._count() == 1


# -- a class behind one address (issue 25) ------------------------------------------------

def _tokens(n):
    return [f"student-token-{k:04d}-{'x' * 8}" for k in range(n)]


def _class_behind_one_router(rooms):
    """40 students, one address, each with its own token: join, follow a push, submit."""
    code, key = rooms.create("10.1.1.1")
    rooms.push(code, key, "smc", DEFAULTS)
    for token in _tokens(40):
        assert rooms.join(R.show_code(code).lower(), "10.1.1.1", token) == code
        assert rooms.watch(code, token, "10.1.1.1")["push_version"] == 1
        assert rooms.pushed(code)["controller"] == "smc"
    for k, token in enumerate(_tokens(40)):
        rooms.submit(code, token, f"student {k}", "leadlag", _gain(3.0 + k % 5), "10.1.1.1")
    _, board = rooms.board(code, key)
    assert len(board) == 40


def test_forty_students_behind_one_address_all_join(rooms):
    _class_behind_one_router(rooms)


def test_the_address_is_only_a_coarse_flood_guard(rooms):
    code, _ = rooms.create("t")
    n, window = R.RATE_LIMITS["flood"]
    assert n >= 200 and window <= 60.0        # at least 200 joins a minute from one address
    t = rooms.now()
    rooms.now = lambda: t - t % window + 1.0  # the start of a window
    for k in range(n):
        rooms.join(code, "one-router", f"token-{k:05d}")
    with pytest.raises(R.RoomBusy, match="Too many"):
        rooms.join(code, "one-router", "token-late")
    rooms.join(code, "another-router", "token-late")


def test_a_flood_of_wrong_codes_from_one_address_is_refused(rooms):
    code, _ = rooms.create("t")
    t = rooms.now()
    window = R.RATE_LIMITS["miss"][1]
    rooms.now = lambda: t - t % window + 1.0
    said = {"no room": 0, "too many": 0}
    for k in range(1000):
        wrong = R.new_code()
        with pytest.raises(R.RoomError) as err:
            rooms.join(wrong, "attacker", f"tok-{k:05d}")
        said["too many" if isinstance(err.value, R.RoomBusy) else "no room"] += 1
    assert said["no room"] <= R.RATE_LIMITS["miss"][0]
    assert said["too many"] >= 1000 - R.RATE_LIMITS["miss"][0]
    # locked out: the right code is refused too (no hint of which codes exist) ...
    with pytest.raises(R.RoomBusy):
        rooms.join(code, "attacker", "tok-right")
    # ... and the refused attempts were not counted: the next window opens the address
    bucket, n, _ = rooms._bucket("miss", "attacker")
    assert rooms._peek(bucket) == n
    rooms.now = lambda: t - t % window + window + 1.0
    assert rooms.join(code, "attacker", "tok-right") == code


def test_polls_and_teacher_actions_cannot_guess_codes(rooms):
    code, key = rooms.create("t")
    n = R.RATE_LIMITS["miss"][0]
    for _ in range(n):
        with pytest.raises(R.RoomError, match="no open room"):
            rooms.watch(R.new_code(), "poller-token", "guesser")
    with pytest.raises(R.RoomBusy):
        rooms.watch(code, "poller-token", "guesser")
    with pytest.raises(R.RoomBusy):
        rooms.board(code, key, "guesser")
    assert rooms.board(code, key, "teacher-address")[0] == 0


def test_a_student_retrying_does_not_extend_the_lockout(rooms):
    code, _ = rooms.create("t")
    n, window = R.RATE_LIMITS["join"]
    t = rooms.now()
    rooms.now = lambda: t - t % window + 1.0
    for _ in range(n):
        rooms.join(code, "router", "one-token-aaaa")
    for _ in range(30):                        # a client retrying every 2 s
        with pytest.raises(R.RoomBusy):
            rooms.join(code, "router", "one-token-aaaa")
    rooms.now = lambda: t - t % window + window + 1.0
    assert rooms.join(code, "router", "one-token-aaaa") == code


# -- moderation ---------------------------------------------------------------------------

def test_one_name_per_student_a_rename_replaces_it(rooms):
    code, key = rooms.create("t")
    rooms.submit(code, "student-aaaa", "Ada", "leadlag", _gain(3.0), "a")
    rooms.submit(code, "student-aaaa", "Ada L", "leadlag", _gain(4.0), "a")
    names = [e["name"] for e in rooms.board(code, key)[1]]
    assert names == ["Ada L"]
    # the old name is free again
    rooms.submit(code, "student-bbbb", "ada", "leadlag", _gain(3.0), "b")
    assert sorted(e["name"] for e in rooms.board(code, key)[1]) == ["Ada L", "ada"]


def test_one_token_cannot_fill_the_room(rooms, monkeypatch):
    monkeypatch.setattr(R, "MAX_SUBMISSIONS", 3)
    code, key = rooms.create("t")
    for k in range(10):
        rooms.submit(code, "student-aaaa", f"name {k}", "leadlag", DEFAULTS, "a")
    assert len(rooms.board(code, key)[1]) == 1
    for k in range(2):
        rooms.submit(code, f"student-{k:04d}-b", f"other {k}", "leadlag", DEFAULTS, "a")


@pytest.mark.parametrize("twin", ["ＡＤＡ", "ADA", "Ada", "ａｄａ", "ada"])
def test_look_alike_names_are_one_name(rooms, twin):
    code, _ = rooms.create("t")
    rooms.submit(code, "student-aaaa", "ada", "leadlag", DEFAULTS, "a")
    with pytest.raises(R.RoomError, match="taken"):
        rooms.submit(code, "student-bbbb", twin, "leadlag", DEFAULTS, "b")


def test_the_teacher_removes_a_submission(rooms):
    code, key = rooms.create("t")
    rooms.submit(code, "student-aaaa", "Ada", "leadlag", DEFAULTS, "a")
    rooms.submit(code, "student-bbbb", "Bo", "leadlag", DEFAULTS, "b")
    v0 = rooms.board(code, key)[0]
    with pytest.raises(R.RoomError, match="teacher"):
        rooms.remove(code, "not-the-key", "Ada")
    assert rooms.remove(code, key, "ＡＤＡ") == "Ada"
    version, board = rooms.board(code, key)
    assert version == v0 + 1 and [e["name"] for e in board] == ["Bo"]
    with pytest.raises(R.RoomError, match="No such"):
        rooms.remove(code, key, "Ada")


def test_the_teacher_recovers_the_room_with_the_key(rooms):
    code, key = rooms.create("t")
    assert rooms.recover(R.show_code(code), key, "t") == code
    with pytest.raises(R.RoomError, match="teacher"):
        rooms.recover(code, key[:-2] + "xx", "t")


# -- the store's breaker ------------------------------------------------------------------

class StalledServer:
    """A TCP server that accepts connections and never answers (a stalled Redis)."""

    def __init__(self):
        import socket
        import threading

        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.url = f"redis://127.0.0.1:{self.sock.getsockname()[1]}/0"
        self.accepted = []
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.accepted.append(conn)

    def close(self):
        self.sock.close()
        for c in self.accepted:
            c.close()


@pytest.fixture
def stalled():
    s = StalledServer()
    yield s
    s.close()


def test_a_stalled_store_fails_fast_through_the_breaker(stalled):
    rooms = R.RedisRooms(stalled.url)
    assert R.REDIS_TIMEOUT_S < 0.3             # one socket timeout, and no retries
    with pytest.raises(R.RoomUnavailable) as err:
        rooms.join(R.new_code(), "a", "token-aaaa")
    assert "cannot be reached" in str(err.value)
    tried = len(stalled.accepted)
    assert tried == 1
    # while the breaker is open no call touches the store
    for action in (lambda: rooms.create("t"), lambda: rooms.info(R.new_code()),
                   lambda: rooms.submit(R.new_code(), "student-aaaa", "Ada", "leadlag",
                                        DEFAULTS, "a")):
        with pytest.raises(R.RoomUnavailable):
            action()
    assert len(stalled.accepted) == tried
    rooms.breaker.retry_after_s = 0.0
    rooms.breaker._down_until = 0.0
    with pytest.raises(R.RoomUnavailable):
        rooms.info(R.new_code())
    assert rooms.breaker.failures == 2


@pytest.mark.redis
def test_a_refused_store_is_unavailable(redis_server):
    rooms = R.RedisRooms(redis_server.url)
    code, _ = rooms.create("t")
    redis_server.stop()
    with pytest.raises(R.RoomUnavailable):
        rooms.info(code)
    assert rooms.breaker.down



@pytest.mark.redis
def test_forty_students_behind_one_address_on_redis(redis_server):
    _class_behind_one_router(R.RedisRooms(redis_server.url))


@pytest.mark.redis
def test_a_wrong_code_flood_on_redis(redis_server):
    rooms = R.RedisRooms(redis_server.url)
    rooms.create("t")
    refused = 0
    for k in range(1000):
        try:
            rooms.join(R.new_code(), "attacker", f"tok-{k:05d}")
        except R.RoomBusy:
            refused += 1
        except R.RoomError:
            pass
    assert refused >= 1000 - 2 * R.RATE_LIMITS["miss"][0]   # a window may turn over


@pytest.mark.redis
def test_a_lock_left_behind_expires_and_is_not_waited_for_long(redis_server):
    """A Redis restart keeps a lock of a change in flight (the append-only file): it
    expires in LOCK_TIMEOUT_S, and a change waits LOCK_WAIT_S for it at most, then says so."""
    rooms = R.RedisRooms(redis_server.url)
    code, key = rooms.create("t")
    lock = rooms.PREFIX + "lock:" + code
    assert redis_server.client.set(lock, "left-behind", px=int(R.LOCK_TIMEOUT_S * 1000))
    with pytest.raises(R.RoomBusy):
        rooms.push(code, key, "leadlag", DEFAULTS)
    assert 0 < redis_server.client.pttl(lock) <= R.LOCK_TIMEOUT_S * 1000
    assert not rooms.breaker.down              # a busy lock is no outage
    redis_server.client.delete(lock)           # (as its expiry does)
    assert rooms.push(code, key, "leadlag", DEFAULTS) == 1


def test_a_challenge_with_a_goal_and_a_ranking(rooms):
    code, key = rooms.create("t")
    with pytest.raises(R.RoomError, match="The challenge's goal: 'phase' is not a name"):
        R.clean_challenge("phase >= 50", "attenuation")
    ch = rooms.set_challenge(code, key, R.clean_challenge(
        "attenuation_pct >= 34 and phase_margin_deg >= 60", "attenuation"))
    assert ch["version"] == 1 and "the goal attenuation_pct >= 34" in R.challenge_text(ch)
    six = rooms.submit(code, "student-aaaa", "Ada", "leadlag", _gain(6.0), "a")
    three = rooms.submit(code, "student-bbbb", "Bo", "leadlag", _gain(3.0), "b")
    assert six["passed"] is True and three["passed"] is False      # the goal, not the default
    assert [e["name"] for e in rooms.board(code, key)[1]] == ["Ada", "Bo"]
    with pytest.raises(R.RoomError, match="teacher"):
        rooms.set_challenge(code, "nope", ch)
    # a new challenge: earlier submissions are ranked last, marked as scored before
    iso = rooms.set_challenge(code, key, R.clean_challenge("", "iso-rms"))
    assert iso["version"] == 2 and "ISO road" in R.challenge_text(iso)
    ten = rooms.submit(code, "student-cccc", "Cy", "leadlag", _gain(10.0), "c")
    four = rooms.submit(code, "student-dddd", "Di", "leadlag", _gain(4.0), "d")
    assert ten["rank_value"] > 0 and four["rank_value"] > 0
    board = rooms.board(code, key)[1]
    assert [e["name"] for e in board[2:]] == ["Ada", "Bo"]           # earlier challenge
    fresh = board[:2]
    passing = [e for e in fresh if e["passed"]]
    assert fresh[0]["passed"] >= fresh[1]["passed"]
    if len(passing) == 2 or not passing:                            # same pass: least RMS first
        assert fresh[0]["rank_value"] <= fresh[1]["rank_value"]
