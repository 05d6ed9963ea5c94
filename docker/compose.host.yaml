# The compose scale-out on the host network — what `make docker-test` runs on this machine, where images
# are built and run with `--network host`: Redis, two API replicas and (with `--scale worker=2`) two worker
# services, sharing Redis (index and queue) and one volume (artifacts). Ports come from the environment:
#   REDIS_PORT=6390 API_PORT_1=8001 API_PORT_2=8002 docker-compose -f docker/compose.host.yaml up -d --scale worker=2
x-caging-env: &caging-env
  CAGING_REDIS_URL: redis://127.0.0.1:${REDIS_PORT:-6390}/0
  CAGING_REDIS_PREFIX: ${CAGING_REDIS_PREFIX:-caging}
  CAGING_DATA_DIR: /data
  CAGING_ARTIFACTS: directory
  CAGING_WORKERS: "1"
  CAGING_HOST: 127.0.0.1

x-caging: &caging
  image: ${CAGING_IMAGE:-caging:latest}
  network_mode: host
  volumes:
    - caging-data:/data
  depends_on:
    redis:
      condition: service_healthy

services:
  redis:
    image: ${CAGING_REDIS_IMAGE:-caging-redis:bookworm}
    network_mode: host
    command: ["redis-server", "--bind", "127.0.0.1", "--port", "${REDIS_PORT:-6390}", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "-p", "${REDIS_PORT:-6390}", "ping"]
      interval: 1s
      timeout: 3s
      retries: 30

  api-1:
    <<: *caging
    command: ["serve"]
    environment:
      <<: *caging-env
      CAGING_PORT: "${API_PORT_1:-8001}"

  api-2:
    <<: *caging
    command: ["serve"]
    environment:
      <<: *caging-env
      CAGING_PORT: "${API_PORT_2:-8002}"

  worker:
    <<: *caging
    command: ["worker"]
    environment: *caging-env
    stop_signal: SIGINT # huey's graceful stop: finish the running job, then exit

volumes:
  caging-data:
