#!/bin/sh
# nginx -t on an nginx.conf with its upstream file, each `server NAME:PORT` of the upstream
# pointed at 127.0.0.1:PORT first. nginx -t resolves every upstream name, and the compose
# service `web` resolves only inside the running stack: checking the real file in the image
# build fails with `host not found in upstream "web:8050"`.
# Usage: deploy/check-nginx.sh NGINX_CONF UPSTREAM_CONF   (deploy/proxy.Dockerfile, tests)
set -eu
conf=$1
upstream=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -E 's/^([[:space:]]*server[[:space:]]+)[^:[:space:]]+:/\1127.0.0.1:/' "$upstream" \
    > "$tmp/qcar-upstream.conf"
sed "s#include qcar-upstream.conf;#include $tmp/qcar-upstream.conf;#" "$conf" > "$tmp/nginx.conf"
grep -q "include $tmp/qcar-upstream.conf;" "$tmp/nginx.conf" || {
    echo "check-nginx: $conf does not include qcar-upstream.conf" >&2; exit 1; }
nginx -t -c "$tmp/nginx.conf"
