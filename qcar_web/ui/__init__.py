"""The Dash tuning dashboard: layout, callbacks, figures and URL/JSON state.

``create_app()`` builds the app; everything numeric comes from :mod:`qcar_web` and the
parameter registry :mod:`qcar_web.params`.
"""
from __future__ import annotations


def create_app(**dash_kwargs):
    """Build the dashboard's ``dash.Dash`` app (layout + callbacks); kwargs go to ``Dash``.

    Caching (:mod:`.cache`) and the studies' background manager (:mod:`.background`) follow
    the environment: ``REDIS_URL``, ``QCAR_CACHE_DIR``, ``QCAR_JOBS_DIR``; the rooms
    ``QCAR_ROOMS_REDIS_URL`` (:mod:`.rooms`), links ``QCAR_PUBLIC_URL``, a proxy in front
    ``QCAR_BEHIND_PROXY`` (:mod:`.address`), compression ``QCAR_COMPRESS`` (:mod:`.transfer`).  A
    ``background_callback_manager`` keyword (None: studies run inline) replaces the
    environment's; :func:`.background.manager_of` gives the one the app uses.
    """
    import dash

    from .panels import (
        callbacks,
        classroom,
        fuzzy_panel,
        inloop_tab,
        layout,
        onscreen,
        state_sync,
        studies_tab,
        throttle,
    )
    from .server import address, background, cache, security, transfer

    if "background_callback_manager" in dash_kwargs:
        manager = dash_kwargs.pop("background_callback_manager")
    else:
        manager = background.make_manager()
    app = dash.Dash(__name__, title="Quarter-car active suspension",
                    assets_folder=layout.ASSETS_FOLDER, background_callback_manager=manager,
                    **dash_kwargs)
    app.index_string = app.index_string.replace("<html>", '<html lang="en">', 1)
    app.layout = layout.build_layout()
    memo = cache.install(app.server)
    background.install(app.server, manager)
    callbacks.register(app, memo)
    throttle.register(app)
    state_sync.register(app)
    onscreen.register(app)
    classroom.register(app, memo)
    fuzzy_panel.register(app, memo)
    studies_tab.register(app, memo, manager)
    inloop_tab.register(app, manager)
    transfer.install(app.server)
    security.install(app.server)
    address.install(app.server)     # ProxyFix outermost: only with QCAR_BEHIND_PROXY=1
    return app


def warm_up() -> None:
    """Compile every kernel variant and evaluate every controller's default design, uncached,
    then move what the process holds to the garbage collector's permanent generation.

    Loads the compiled kernels and the design code paths into this process; called by
    ``app.py`` before gunicorn forks (``preload_app``), every worker inherits them and no
    student's first slider move (or first switch to ideal mode) pays for it.  The start-up's
    objects (Dash's layout and callbacks, numpy, scipy, numba, python-control: ~270,000
    tracked containers) never become garbage; after ``gc.freeze()`` the cyclic collector no
    longer walks them, so the full collection a request triggers now and then (measured in
    process: 94-786 ms without the freeze) walks only what the requests made.  The forked
    workers inherit the frozen state.
    """
    import gc

    from ..params import CONTROLLER_KEYS, DEFAULTS
    from ..simulation import precompile
    from .viewmodels import views

    precompile()
    for key in CONTROLLER_KEYS:
        views.evaluate(key, dict(DEFAULTS))
    gc.collect()                    # what is garbage now is freed, not frozen
    gc.freeze()


__all__ = ["create_app", "warm_up"]
