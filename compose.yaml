# Scale-out mode: API replicas and worker services started separately, sharing one Redis (index and queue)
# and one volume (artifacts, memory-mapped by the API). `docker compose up --scale worker=3` for more
# workers; put more API replicas behind a load balancer (each is stateless apart from its LRU cache).
#
# Every image is built locally: the service's from the Dockerfile on the base image that
# scripts/build_base_image.sh makes, Redis from docker/redis.Dockerfile on the same base. Build the service
# image first (it needs the build secret for pip's CA bundle, see the Dockerfile). On a machine that
# builds and runs with `--network host`, use docker/compose.host.yaml (what `make docker-test` runs).
x-caging-env: &caging-env
  CAGING_REDIS_URL: redis://redis:6379/0
  CAGING_REDIS_PREFIX: caging
  CAGING_DATA_DIR: /data
  CAGING_ARTIFACTS: directory # or "redis": artifacts in Redis, no shared volume needed
  CAGING_WORKERS: "2" # worker processes per worker container
  # CAGING_API_KEYS: "change-me,another-key"

x-caging: &caging
  image: ${CAGING_IMAGE:-caging:latest}
  volumes:
    - caging-data:/data
  depends_on:
    redis:
      condition: service_healthy
  restart: unless-stopped

services:
  redis:
    image: ${CAGING_REDIS_IMAGE:-caging-redis:bookworm}
    build:
      context: docker
      dockerfile: redis.Dockerfile
      network: host
      args:
        BASE_IMAGE: ${CAGING_BASE_IMAGE:-caging-base:bookworm}
    volumes:
      - redis-data:/var/lib/redis
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20

  api:
    <<: *caging
    command: ["serve"]
    environment:
      <<: *caging-env
      CAGING_HOST: 0.0.0.0
      CAGING_PORT: "8000"
    ports:
      - "127.0.0.1:8000:8000"

  worker:
    <<: *caging
    command: ["worker"]
    environment: *caging-env
    healthcheck:
      test: ["CMD", "python", "-c", "import os, redis; redis.Redis.from_url(os.environ['CAGING_REDIS_URL']).ping()"]
      interval: 15s
      timeout: 3s
      retries: 3
    stop_signal: SIGINT # huey's graceful stop: finish the running job, then exit

volumes:
  redis-data:
  caging-data:
