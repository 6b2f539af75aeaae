# The compose `proxy`: Debian's nginx (the same package as the docs' topology without Docker)
# with deploy/nginx.conf. Build context: the repository root.
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nginx-light \
 && rm -rf /var/lib/apt/lists/*
COPY deploy/nginx.conf /etc/nginx/nginx.conf
COPY deploy/qcar-upstream.compose.conf /etc/nginx/qcar-upstream.conf
# `web` resolves only in the running stack (then to every replica of `--scale web=N`): the
# build checks the configuration with the upstream names pointed at loopback
COPY deploy/check-nginx.sh /usr/local/bin/qcar-check-nginx
RUN sh /usr/local/bin/qcar-check-nginx /etc/nginx/nginx.conf /etc/nginx/qcar-upstream.conf
EXPOSE 8080
CMD ["nginx", "-g", "daemon off;"]
