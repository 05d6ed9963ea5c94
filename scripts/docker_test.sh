#!/usr/bin/env bash
# `make docker-test` (opt-in, not part of `make test`): build the images and run them, all locally.
#
#  1. the base image (scripts/build_base_image.sh), when it is missing;
#  2. the service image (Dockerfile, BASE_IMAGE build argument), on the host network, with the CA bundle
#     that `pip config list` names handed to pip as a build secret; and the Redis image (docker/);
#  3. the image alone (embedded mode) with `--network host`: wait until Docker reports it healthy, then
#     upload an object, wait for it, query it and compare with the solver (scripts/smoke.py);
#  4. the compose scale-out (docker/compose.host.yaml): Redis, two API replicas, two worker services;
#     the same check, uploading through one replica and reading through the other.
#
# Needs root (or a running Docker engine): scripts/ensure_docker.sh installs Debian's docker.io and starts
# dockerd when needed. Everything it starts is removed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."

DOCKER=${DOCKER:-/usr/bin/docker}
COMPOSE=${COMPOSE:-docker-compose}
PY=${PYTHON:-.venv/bin/python}
BASE=${CAGING_BASE_IMAGE:-caging-base:bookworm}
TAG=${CAGING_TEST_TAG:-test}
IMAGE=caging:$TAG
REDIS_IMAGE=caging-redis:$TAG
NAME=caging-docker-test-$$
PROJECT=cagingtest$$
export DOCKER_BUILDKIT=1 DOCKER

step() { printf '\n== %s (%ss)\n' "$1" "$SECONDS"; }
free_port() { "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
wait_healthy() {  # container, seconds
    for _ in $(seq 1 "$2"); do
        case "$("$DOCKER" inspect --format '{{.State.Health.Status}}' "$1" 2>/dev/null)" in
            healthy) return 0 ;;
            unhealthy) echo "$1 is unhealthy" >&2; "$DOCKER" logs "$1" | tail -20 >&2; return 1 ;;
        esac
        sleep 1
    done
    echo "$1 did not become healthy" >&2; "$DOCKER" logs "$1" | tail -20 >&2; return 1
}

cleanup() {
    "$DOCKER" rm -f "$NAME" >/dev/null 2>&1 || true
    if [ -n "${COMPOSE_ENV:-}" ]; then
        env $COMPOSE_ENV "$COMPOSE" -p "$PROJECT" -f docker/compose.host.yaml down -v --remove-orphans >/dev/null 2>&1 || true
    fi
}
trap cleanup EXIT

step "Docker engine"
bash scripts/ensure_docker.sh
"$DOCKER" version --format 'client {{.Client.Version}}, server {{.Server.Version}}'

step "base image $BASE"
if ! "$DOCKER" image inspect "$BASE" >/dev/null 2>&1; then
    bash scripts/build_base_image.sh "$BASE"
fi
"$DOCKER" image ls --format '{{.Repository}}:{{.Tag}} {{.Size}}' "$BASE"

step "service image $IMAGE"
ca=$("$PY" -m pip config get global.cert 2>/dev/null || true)
[ -s "$ca" ] || ca=/etc/ssl/certs/ca-certificates.crt
echo "pip's CA bundle: $ca"
"$DOCKER" build --network host --build-arg BASE_IMAGE="$BASE" --secret id=ca,src="$ca" -t "$IMAGE" .
"$DOCKER" build --network host --build-arg BASE_IMAGE="$BASE" -f docker/redis.Dockerfile -t "$REDIS_IMAGE" docker
"$DOCKER" image ls --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep -E "^caging(-redis)?:$TAG "

step "the image alone (embedded mode, --network host)"
port=$(free_port)
"$DOCKER" run -d --name "$NAME" --network host --health-interval 2s -e CAGING_PORT="$port" "$IMAGE" >/dev/null
wait_healthy "$NAME" 120
"$PY" scripts/smoke.py "http://127.0.0.1:$port"
"$DOCKER" rm -f "$NAME" >/dev/null

step "compose scale-out: Redis, two API replicas, two workers (--network host)"
REDIS_PORT=$(free_port); API_PORT_1=$(free_port); API_PORT_2=$(free_port)
COMPOSE_ENV="CAGING_IMAGE=$IMAGE CAGING_REDIS_IMAGE=$REDIS_IMAGE REDIS_PORT=$REDIS_PORT API_PORT_1=$API_PORT_1 API_PORT_2=$API_PORT_2"
env $COMPOSE_ENV "$COMPOSE" -p "$PROJECT" -f docker/compose.host.yaml up -d --scale worker=2
env $COMPOSE_ENV "$COMPOSE" -p "$PROJECT" -f docker/compose.host.yaml ps
"$PY" scripts/smoke.py "http://127.0.0.1:$API_PORT_1" "http://127.0.0.1:$API_PORT_2"
leases=$("$DOCKER" exec "${PROJECT}_redis_1" redis-cli -p "$REDIS_PORT" hlen caging:leases)
echo "worker services holding a lease: $leases"
[ "$leases" -ge 2 ]

step "docker-test passed"
