# qcar-web scaled out: gunicorn web workers, Redis (shared cache + background-job broker),
# and a celery worker for the background sweeps.  `docker compose up --build`, then
# http://localhost:8050/.  Every variable is described in docs/deployment.md.
x-app-env: &app-env
  REDIS_URL: redis://redis:6379/0          # shared cache + celery broker/backend
  QCAR_SECRET_KEY: ${QCAR_SECRET_KEY:?set QCAR_SECRET_KEY (e.g. openssl rand -hex 32)}
  QCAR_CACHE_DIR: /tmp/qcar-cache          # used only if Redis is unreachable at start
  QCAR_JOBS_DIR: /tmp/qcar-jobs

services:
  web:
    build: .
    image: qcar-web:latest
    environment:
      <<: *app-env
      PORT: "8050"
      WEB_CONCURRENCY: ${WEB_CONCURRENCY:-2}
      GUNICORN_THREADS: ${GUNICORN_THREADS:-1}
    ports:
      - "${QCAR_PUBLISH_PORT:-8050}:8050"
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    image: qcar-web:latest
    command: ["celery", "-A", "app:celery_app", "worker", "--loglevel=INFO",
              "--concurrency=${CELERY_CONCURRENCY:-2}"]
    environment:
      <<: *app-env
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped

  redis:
    image: redis:7-alpine
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory", "256mb",
              "--maxmemory-policy", "allkeys-lru"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped
