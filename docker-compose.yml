# qcar-web as a school runs it: `docker compose up --build`, then http://<this host>:8050/.
#
#   phones --> proxy (nginx: buffers slow clients, gzip, caches assets) --> web (gunicorn,
#   not published) ; web + worker --> rooms (Redis that keeps its data) and cache (Redis LRU)
#
# Set QCAR_SECRET_KEY (e.g. openssl rand -hex 32) and QCAR_PUBLIC_URL (the address the
# phones open, e.g. http://10.0.0.5:8050: the base of join links and QR codes).
# More app instances: `docker compose up --scale web=3` (then `docker compose restart proxy`,
# which resolves `web` to every replica at start). docs/deployment.md has the details and
# the same topology without Docker.
x-app-env: &app-env
  REDIS_URL: redis://cache:6379/0                # memoized figures + celery broker/backend
  QCAR_ROOMS_REDIS_URL: redis://rooms:6379/0     # class rooms: never evicted, on disk
  QCAR_SECRET_KEY: ${QCAR_SECRET_KEY:?set QCAR_SECRET_KEY (e.g. openssl rand -hex 32)}
  QCAR_PUBLIC_URL: ${QCAR_PUBLIC_URL:-}
  QCAR_BEHIND_PROXY: "1"                         # trust exactly one hop: the proxy

services:
  proxy:
    build:
      context: .
      dockerfile: deploy/proxy.Dockerfile
    ports:
      - "${QCAR_PUBLISH_PORT:-8050}:8080"
    depends_on:
      - web
    restart: unless-stopped

  web:
    build: .
    image: qcar-web:latest
    environment:
      <<: *app-env
      PORT: "8050"
      WEB_CONCURRENCY: ${WEB_CONCURRENCY:-2}
      GUNICORN_THREADS: ${GUNICORN_THREADS:-1}
    expose:
      - "8050"                                   # reached through the proxy only
    depends_on:
      rooms:
        condition: service_healthy
      cache:
        condition: service_healthy
    restart: unless-stopped

  worker:
    image: qcar-web:latest
    command: ["celery", "-A", "app:celery_app", "worker", "--loglevel=INFO",
              "--concurrency=${CELERY_CONCURRENCY:-2}"]
    environment:
      <<: *app-env
    depends_on:
      cache:
        condition: service_healthy
    restart: unless-stopped

  rooms:
    image: redis:7-alpine
    # the class's work: refuse writes rather than evict, append-only file on a volume
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec",
              "--maxmemory", "128mb", "--maxmemory-policy", "noeviction"]
    volumes:
      - rooms-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  cache:
    image: redis:7-alpine
    # recomputable: least recently used entries go first, nothing on disk
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory", "256mb",
              "--maxmemory-policy", "allkeys-lru"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

volumes:
  rooms-data:
