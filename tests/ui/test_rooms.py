"""Class rooms (qcar_web.ui.rooms): codes, keys, push and follow, submissions and the board,
caps, rate limits, expiry, two processes on one SQLite file, and the same on Redis."""
import multiprocessing as mp

import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui import rooms as R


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
