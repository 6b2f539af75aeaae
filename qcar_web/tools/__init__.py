"""The project's own measuring tools (not the library): ``python -m qcar_web bench``, ``perf``,
``montecarlo``, and ``python -m qcar_web.tools.kernel_profile`` / ``.room_bench``.

They time and size what the library and the app do (figures written to ``bench-results/``);
nothing in the library or the app imports them.
"""
