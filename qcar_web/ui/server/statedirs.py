"""The folders the dashboard keeps state in (cache, background jobs, rooms), checked private.

Each folder is named by its own variable (``QCAR_CACHE_DIR``, ``QCAR_JOBS_DIR``,
``QCAR_ROOMS_DIR``); unset, it is ``<root>/<stem>`` under one root:

- ``QCAR_STATE_DIR`` when set (the image sets ``/var/lib/qcar-web``);
- else ``$XDG_RUNTIME_DIR/qcar-web`` when ``XDG_RUNTIME_DIR`` names a folder (systemd gives
  every user one, private and in memory);
- else ``$XDG_CACHE_HOME/qcar-web`` (default ``~/.cache/qcar-web``).

Never the shared temp folder: another local user could create the folder there first.
:func:`private_dir` creates a missing folder ``0700``, then ``lstat``s it and refuses
(:class:`StateDirError`, one sentence naming the folder and the fix) anything but a real
directory (no symbolic link) owned by this process's user with mode ``0700``: a folder another
user can write could hold a planted pickle, and the caches unpickle what they read.  Files
the store creates in it are ``0600`` (:func:`private_file`).  No Dash import.
"""
from __future__ import annotations

import os
import stat

#: Name of the default root folder under the runtime or cache home.
APP_DIR = "qcar-web"


class StateDirError(RuntimeError):
    """A state folder that is not private; ``str(exc)`` is one sentence with the fix."""


def state_root(environ=None) -> str:
    """The root of the default state folders (see the module docstring)."""
    environ = os.environ if environ is None else environ
    if environ.get("QCAR_STATE_DIR"):
        return environ["QCAR_STATE_DIR"]
    runtime = environ.get("XDG_RUNTIME_DIR", "")
    if runtime and os.path.isabs(runtime) and os.path.isdir(runtime):
        return os.path.join(runtime, APP_DIR)
    cache_home = environ.get("XDG_CACHE_HOME", "")
    if not (cache_home and os.path.isabs(cache_home)):
        cache_home = os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(cache_home, APP_DIR)


def state_dir(env_var: str, stem: str, environ=None) -> str:
    """The folder ``env_var`` names, else ``<state root>/<stem>`` (not created here)."""
    environ = os.environ if environ is None else environ
    return environ.get(env_var) or os.path.join(state_root(environ), stem)


def _mkdir_private(path: str) -> bool:
    """Create ``path`` 0700 (its missing parents with the default mode); whether it was new."""
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        os.makedirs(parent, exist_ok=True)
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        return False
    os.chmod(path, 0o700)        # a umask such as 0277 must not leave it unusable
    return True


def check_private(path: str, env_var: str) -> None:
    """:class:`StateDirError` unless ``path`` is a directory (not a link) owned by this
    process's effective user with mode 0700."""
    try:
        st = os.lstat(path)
    except OSError as exc:
        raise StateDirError(f"qcar-web refuses to start: its state folder {path} "
                            f"({env_var}) cannot be read ({exc.strerror}); set {env_var} "
                            f"to a folder of your own.") from None
    uid = os.geteuid()
    if stat.S_ISLNK(st.st_mode):
        problem, fix = "is a symbolic link", f"remove it or set {env_var} to a real folder"
    elif not stat.S_ISDIR(st.st_mode):
        problem, fix = "is not a directory", f"remove it or set {env_var} to a folder"
    elif st.st_uid != uid:
        problem = f"belongs to uid {st.st_uid}, not to this user (uid {uid})"
        fix = f"remove it (another user may have planted it) or set {env_var} to your own folder"
    elif stat.S_IMODE(st.st_mode) != 0o700:
        problem = f"has mode {stat.S_IMODE(st.st_mode):04o}, not 0700"
        fix = f"run chmod 700 {path}, after checking nobody else wrote into it"
    else:
        return
    raise StateDirError(f"qcar-web refuses to start: its state folder {path} ({env_var}) "
                        f"{problem}; {fix}.")


def private_dir(path: str, env_var: str) -> str:
    """``path``, created 0700 if missing, after :func:`check_private`."""
    try:
        _mkdir_private(path)
    except OSError as exc:
        raise StateDirError(f"qcar-web refuses to start: its state folder {path} "
                            f"({env_var}) cannot be created ({exc.strerror}); set {env_var} "
                            f"to a folder of your own.") from None
    check_private(path, env_var)
    return path


def private_file(path: str) -> str:
    """Create the file ``path`` 0600 when missing (never through a link) and make an
    existing one 0600; returns ``path``.  Its folder is :func:`private_dir`-checked first."""
    flags = os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags, 0o600)
    try:
        os.fchmod(fd, 0o600)
    finally:
        os.close(fd)
    return path
