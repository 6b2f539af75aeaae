"""gunicorn settings, all from the environment (documented in docs/deployment.md)."""
import os

# every matrix the app factors is tiny (a 5x5 Riccati equation at most): in a process that
# loads numpy itself, OpenBLAS's threads only spin against the rest on a 2-core box (measured in
# process, load average ~1.7: an LQ weight change 72.6 -> 15.7 ms at p50). The forked workers
# were seen with one thread either way (OpenBLAS's pool does not survive the fork); this keeps
# it so if a worker re-creates it. Set before the master loads the app (and numpy).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

bind = f"0.0.0.0:{int(os.environ.get('PORT', '8050'))}"
workers = int(os.environ.get("WEB_CONCURRENCY", "2"))
# CPU-bound requests: one thread per worker process is fastest (measured: p95 63-91 ms at 30
# users against 125-1130 ms with 2-8 threads, whose workers also share connections unevenly)
threads = int(os.environ.get("GUNICORN_THREADS", "1"))
timeout = int(os.environ.get("GUNICORN_TIMEOUT", "60"))
graceful_timeout = 20
max_requests = int(os.environ.get("GUNICORN_MAX_REQUESTS", "2000"))
max_requests_jitter = 200
accesslog = os.environ.get("GUNICORN_ACCESSLOG", None)
errorlog = "-"
preload_app = True
# one listening socket per worker (SO_REUSEPORT) spreads keep-alive connections over the
# workers, but a restarting worker then resets the connections waiting on its socket
reuse_port = os.environ.get("GUNICORN_REUSE_PORT", "0") == "1"
worker_class = os.environ.get("GUNICORN_WORKER_CLASS", "sync")   # threads > 1 switches to gthread
# gunicorn 27 opens a control socket (default ~/.gunicorn/gunicorn.ctl) that every gunicorn of
# the same user shares: the app's, the tests', the benchmarks'. Nothing here uses it.
control_socket_disable = True
