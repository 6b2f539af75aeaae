"""gunicorn settings, all from the environment (documented in the README)."""
import os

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
