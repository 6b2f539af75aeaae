"""Server-side memoization of the dashboard's expensive pure steps (flask-caching).

:func:`init_cache` attaches a ``flask_caching.Cache`` to the Flask server (:func:`install`
also builds the app's :class:`Memo` over it):

- ``RedisCache`` when ``REDIS_URL`` is set (short socket timeouts, so a dead Redis costs
  milliseconds, not seconds);
- else ``FileSystemCache`` in ``QCAR_CACHE_DIR`` (default: ``cache`` in the private state
  root of :mod:`.statedirs`, never the shared temp folder), shared by every worker process of
  the host; the folder must be this user's, mode 0700, or the app refuses to start.

Entries are pickles, so every entry is signed (:class:`SignedSerializer`: HMAC-SHA256 over
the pickle) and one whose signature does not verify is a miss, never unpickled: a value
another user planted (in the folder, or in a Redis other local users reach) runs nothing.
The key is ``QCAR_SECRET_KEY`` (or its file) when set, else a random key kept in the cache
folder (``0600``; the folder is private) or, for Redis, a random key of this process.

:class:`Memo` wraps a pure function of *scalars* (str, int, float, bool, None and tuples of
them; never arrays, lists or dicts) into a memoized one.  The key is the function's name,
a fingerprint of the package's source (so a code change never serves stale figures) and a
hash of the arguments.  When the backend fails (Redis down, refused, timing out, a full
disk), the wrapper computes the value instead, logs one warning line (then at most one every
:data:`WARN_EVERY_S`) and leaves the backend alone for :data:`RETRY_AFTER_S` before trying
again.  The state of that breaker lives on the :class:`Memo` instance (one per app), never
at module level (the breaker is :class:`.breaker.Breaker`, the room store's too).
"""
from __future__ import annotations

import hashlib
import hmac
import logging
import math
import os
import pickle
import secrets
import threading
from pathlib import Path

from flask_caching import Cache
from flask_caching.backends.filesystemcache import FileSystemCache

from .breaker import RETRY_AFTER_S, WARN_EVERY_S, Breaker

log = logging.getLogger("qcar_web.cache")

#: Redis socket timeouts, s: connect, then each read/write.
REDIS_CONNECT_TIMEOUT_S = 0.2
REDIS_READ_TIMEOUT_S = 0.5
#: Entries expire after this long, s.
DEFAULT_TIMEOUT_S = 24 * 3600
#: Files kept by the FileSystemCache before it prunes (each entry is ~100-250 KB).
FILE_THRESHOLD = 500
KEY_PREFIX = "qcar:"
_SCALARS = (str, int, float, bool, type(None))


#: A full FileSystemCache is pruned down to this fraction of its threshold in one go.
PRUNE_TO = 0.8
#: The file cache counts its entries once every this many writes of a process.
COUNT_EVERY = 20
#: ``CACHE_TYPE`` of the file cache (flask-caching imports it by this path).
FILE_CACHE_TYPE = "qcar_web.ui.server.cache.BulkPruningFileSystemCache"


class BulkPruningFileSystemCache(FileSystemCache):
    """flask-caching's FileSystemCache with a pruning that stays cheap when the cache is full.

    The stock one, once over its threshold, opens every file to read its expiry and then
    deletes a single file, on *every* write: a full cache of 500 entries turned a 30 ms
    answer into 1-2 s under a classroom's load.  This one deletes the oldest files by
    modification time (no file opened) down to ``PRUNE_TO`` of the threshold, so a scan
    happens once per ``(1 - PRUNE_TO) * threshold`` writes.  Nor does it keep the stock
    count file (read before and rewritten after every write: two more file operations per
    write, and racy between workers anyway): it counts the folder's entries itself, once
    every :data:`COUNT_EVERY` writes of this process, so the folder holds at most the
    threshold plus that many entries per worker.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._writes = 0            # this process's writes since its last count (no user data)

    def _list_dir(self):
        for name in super()._list_dir():
            if os.path.basename(name) != KEY_FILE:     # never pruned nor cleared
                yield name

    def _update_count(self, delta=None, value=None) -> None:
        return None

    def _over_threshold(self) -> bool:
        if self._threshold == 0:
            return False
        self._writes += 1
        if self._writes < COUNT_EVERY:
            return False
        self._writes = 0
        return sum(1 for _ in self._list_dir()) > self._threshold

    def _prune(self) -> None:
        if not self._over_threshold():
            return
        entries = []
        for fname in self._list_dir():
            try:
                entries.append((os.stat(fname).st_mtime, fname))
            except FileNotFoundError:
                pass
        entries.sort()
        excess = max(0, len(entries) - int(self._threshold * PRUNE_TO))
        for _, fname in entries[:excess]:
            try:
                os.remove(fname)
            except FileNotFoundError:
                pass


def per_user_dir(env_var: str, stem: str) -> str:
    """The folder named by ``env_var``, else ``<state root>/<stem>``
    (:func:`.statedirs.state_dir`: one per user, shared by all workers of the host)."""
    from .statedirs import state_dir

    return state_dir(env_var, stem)


def default_cache_dir() -> str:
    """``QCAR_CACHE_DIR`` or ``<state root>/cache``."""
    return per_user_dir("QCAR_CACHE_DIR", "cache")


#: First bytes of a signed entry (the format's version).
SIGNED_MAGIC = b"QCS1"
_MAC_BYTES = 32
#: The file in the cache folder holding its signing key when no secret key is set.
KEY_FILE = "signing-key"


class SignedSerializer:
    """cachelib's serializer interface (``dump``/``load`` for files, ``dumps``/``loads``
    for Redis) over pickles signed with HMAC-SHA256: ``MAGIC | mac | pickle``.  ``load``
    returns None (a miss) for anything whose signature does not verify, before unpickling
    it; ``rejected`` counts those in this process."""

    def __init__(self, key: bytes):
        self._key = bytes(key)
        self.rejected = 0           # entries refused (counted for tests and the log)

    def _mac(self, payload: bytes) -> bytes:
        return hmac.new(self._key, payload, hashlib.sha256).digest()

    def dumps(self, value, protocol: int = pickle.HIGHEST_PROTOCOL) -> bytes:
        payload = pickle.dumps(value, protocol)
        return SIGNED_MAGIC + self._mac(payload) + payload

    def loads(self, blob):
        if blob is None:
            return None
        blob = bytes(blob)
        head = len(SIGNED_MAGIC)
        mac, payload = blob[head:head + _MAC_BYTES], blob[head + _MAC_BYTES:]
        if not (blob.startswith(SIGNED_MAGIC) and hmac.compare_digest(mac, self._mac(payload))):
            self.rejected += 1
            log.warning("qcar-web cache: an entry with no valid signature was ignored "
                        "(not unpickled)")
            return None
        return pickle.loads(payload)

    def dump(self, value, f, protocol: int = pickle.HIGHEST_PROTOCOL) -> None:
        f.write(self.dumps(value, protocol))

    def load(self, f):
        return self.loads(f.read())


def signing_key(directory: str | None, env=None) -> bytes:
    """The cache's HMAC key: from ``QCAR_SECRET_KEY`` / ``QCAR_SECRET_KEY_FILE`` (hashed with
    a purpose label, so the cache never signs with the handles' own key), else the key file
    :data:`KEY_FILE` in the (private) cache ``directory``, created 0600 on first use, else a
    random key of this process (Redis without a secret key)."""
    from .security import secret_key_from_env

    secret, _ = secret_key_from_env(env)
    if secret:
        return hashlib.sha256(b"qcar-web cache\0" + secret.encode()).digest()
    if directory is None:
        return secrets.token_bytes(32)
    path = os.path.join(directory, KEY_FILE)
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                     0o600)
    except FileExistsError:
        pass
    else:
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(32))
    fd = os.open(path, flags)
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        key = fh.read(64)
    if st.st_uid != os.geteuid() or st.st_mode & 0o077 or len(key) < 32:
        from .statedirs import StateDirError

        raise StateDirError(f"qcar-web refuses to start: the cache's key file {path} is not "
                            f"a private file of this user (0600, 32 bytes); remove it.")
    return key


def cache_config(environ=None) -> dict:
    """flask-caching configuration from the environment (``REDIS_URL``, ``QCAR_CACHE_DIR``)."""
    environ = os.environ if environ is None else environ
    url = environ.get("REDIS_URL", "").strip()
    if url:
        return {"CACHE_TYPE": "RedisCache", "CACHE_REDIS_URL": url,
                "CACHE_KEY_PREFIX": KEY_PREFIX, "CACHE_DEFAULT_TIMEOUT": DEFAULT_TIMEOUT_S,
                "CACHE_OPTIONS": {"socket_connect_timeout": REDIS_CONNECT_TIMEOUT_S,
                                  "socket_timeout": REDIS_READ_TIMEOUT_S}}
    directory = environ.get("QCAR_CACHE_DIR") or default_cache_dir()
    return {"CACHE_TYPE": FILE_CACHE_TYPE, "CACHE_DIR": directory,
            "CACHE_THRESHOLD": FILE_THRESHOLD, "CACHE_DEFAULT_TIMEOUT": DEFAULT_TIMEOUT_S}


def init_cache(server, config: dict | None = None) -> Cache:
    """Attach a ``flask_caching.Cache`` to the Flask ``server`` (see :func:`cache_config`)."""
    from .statedirs import private_dir

    config = dict(cache_config() if config is None else config)
    directory = None
    if config.get("CACHE_TYPE") in ("FileSystemCache", FILE_CACHE_TYPE):
        directory = private_dir(config["CACHE_DIR"], "QCAR_CACHE_DIR")
    cache = Cache(server, config=config)
    backend = getattr(cache, "cache", None)
    if backend is not None and hasattr(backend, "serializer"):
        backend.serializer = SignedSerializer(signing_key(directory))
    kind = config.get("CACHE_TYPE")
    where = _redacted(config.get("CACHE_REDIS_URL", "")) if kind == "RedisCache" else \
        config.get("CACHE_DIR")
    log.info("qcar-web cache: %s (%s)", kind, where)
    return cache


def install(server, config: dict | None = None) -> "Memo":
    """:func:`init_cache` on ``server`` and a :class:`Memo` over it, kept in
    ``server.extensions["qcar_memo"]`` (benchmarks and tests read its ``stats``)."""
    memo = Memo(init_cache(server, config))
    server.extensions["qcar_memo"] = memo
    return memo


def _redacted(url: str) -> str:
    """A Redis URL without its password."""
    if "@" in url and "://" in url:
        scheme, rest = url.split("://", 1)
        return f"{scheme}://***@{rest.rsplit('@', 1)[1]}"
    return url


def code_fingerprint() -> str:
    """Short hash of the package's Python source: part of every key."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def check_scalars(args) -> None:
    """``TypeError`` unless ``args`` is made of scalars and tuples of scalars only."""
    stack = [args]
    while stack:
        x = stack.pop()
        if isinstance(x, tuple):
            stack.extend(x)
        elif not isinstance(x, _SCALARS):
            raise TypeError(f"memoized arguments must be scalars or tuples of scalars, "
                            f"not {type(x).__name__}")
        elif isinstance(x, float) and not math.isfinite(x):
            raise TypeError("memoized arguments must be finite")


class Memo:
    """Memoizer over one flask-caching ``Cache``, tolerant of backend outages.

    ``stats`` counts ``hits``, ``misses`` (computed and stored) and ``errors`` (backend
    failures, value computed) in this process.
    """

    def __init__(self, cache: Cache | None, namespace: str | None = None,
                 retry_after_s: float = RETRY_AFTER_S, warn_every_s: float = WARN_EVERY_S,
                 logger: logging.Logger | None = None):
        self.cache = cache
        self.namespace = namespace or ("nocache" if cache is None else code_fingerprint())
        self.log = logger or log
        self.stats = {"hits": 0, "misses": 0, "errors": 0}
        self._lock = threading.Lock()
        self.breaker = Breaker("cache", retry_after_s, warn_every_s, self.log,
                               "computing without it")

    @property
    def retry_after_s(self) -> float:
        return self.breaker.retry_after_s

    @retry_after_s.setter
    def retry_after_s(self, value: float) -> None:
        self.breaker.retry_after_s = value

    @property
    def warn_every_s(self) -> float:
        return self.breaker.warn_every_s

    @warn_every_s.setter
    def warn_every_s(self, value: float) -> None:
        self.breaker.warn_every_s = value

    def key(self, name: str, args: tuple) -> str:
        check_scalars(args)
        digest = hashlib.sha256(repr(args).encode()).hexdigest()[:32]
        return f"{name}:{self.namespace}:{digest}"

    def cached(self, name: str, args: tuple, compute):
        """The value stored for ``(name, args)``, else ``compute()`` (then stored)."""
        k = self.key(name, args)
        found, value = self._get(k)
        if found:
            return value
        value = compute()
        self._set(k, value)
        return value

    def put(self, name: str, args: tuple, value) -> None:
        """Store ``value`` as the result for ``(name, args)`` (a value computed alongside
        another one, e.g. :func:`qcar_web.ui.viewmodels.views.evaluate_parts`)."""
        self._set(self.key(name, args), value)

    def wrap(self, name: str, fn):
        """A memoized ``fn(*args)``; ``.uncached`` is ``fn``."""
        def memoized(*args):
            return self.cached(name, args, lambda: fn(*args))
        memoized.uncached = fn
        memoized.__name__ = f"memoized_{name}"
        memoized.__doc__ = fn.__doc__
        return memoized

    # --- backend access with a breaker ----------------------------------------------------
    def _usable(self) -> bool:
        return self.cache is not None and self.breaker.usable()

    def _get(self, key):
        if self.cache is None:
            return False, None
        if not self._usable():
            self._count("errors")
            return False, None
        try:
            raw = self.cache.get(key)
        except Exception as exc:
            self._failed(exc)
            return False, None
        self._recovered()
        if isinstance(raw, tuple) and len(raw) == 2 and raw[0] == "qcar-memo":
            self._count("hits")
            return True, raw[1]
        self._count("misses")
        return False, None

    def _set(self, key, value) -> None:
        if not self._usable():
            return
        try:
            self.cache.set(key, ("qcar-memo", value))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            self.log.warning("qcar-web cache: value of %s not cacheable: %s", key, exc)
        except Exception as exc:
            self._failed(exc)

    def _count(self, what: str) -> None:
        with self._lock:
            self.stats[what] += 1

    def _failed(self, exc: Exception) -> None:
        self._count("errors")
        self.breaker.failed(exc)

    def _recovered(self) -> None:
        self.breaker.recovered()
