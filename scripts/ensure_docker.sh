#!/bin/sh
# Make sure a Docker engine answers (for `make docker-test`): Debian's docker.io, and dockerd started when
# it is not running. Idempotent; installs with apt-get when we are root; otherwise explains and fails.
# dockerd is started without its bridge network and iptables rules: the images are built and run with
# `--network host` (this machine reaches package registries only through its own network setup).
set -eu

DOCKER=${DOCKER:-/usr/bin/docker}

if [ ! -x /usr/sbin/dockerd ] || [ ! -x "$DOCKER" ] || ! command -v debootstrap >/dev/null || ! command -v docker-compose >/dev/null; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "ensure_docker: run as root: apt-get update && apt-get install -y docker.io docker-compose debootstrap" >&2
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq --no-install-recommends docker.io docker-compose debootstrap >/dev/null
fi

if "$DOCKER" info >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "ensure_docker: no Docker engine answers; start one: dockerd --iptables=false --bridge=none &" >&2
    exit 1
fi
log=${DOCKERD_LOG:-/tmp/dockerd.log}
nohup /usr/sbin/dockerd --iptables=false --ip-masq=false --bridge=none >"$log" 2>&1 &
for _ in $(seq 1 60); do
    "$DOCKER" info >/dev/null 2>&1 && exit 0
    sleep 0.5
done
echo "ensure_docker: dockerd did not start (see $log)" >&2
exit 1
