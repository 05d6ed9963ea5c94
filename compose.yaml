# Scale-out mode: API replicas and worker processes started separately, sharing one Redis (index and queue)
# and one volume (artifacts, memory-mapped by the API). `docker compose up --scale worker=3` for more
# workers; put more API replicas behind a load balancer (each is stateless apart from its LRU cache).
x-caging-env: &caging-env
  CAGING_REDIS_URL: redis://redis:6379/0
  CAGING_REDIS_PREFIX: caging
  CAGING_DATA_DIR: /data
  CAGING_ARTIFACTS: directory # or "redis": artifacts in Redis, no shared volume needed
  CAGING_WORKERS: "2" # worker processes per worker container
  # CAGING_API_KEYS: "change-me,another-key"

services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20

  api:
    build: .
    command: ["serve"]
    environment:
      <<: *caging-env
      CAGING_HOST: 0.0.0.0
      CAGING_PORT: "8000"
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - caging-data:/data
    depends_on:
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    build: .
    command: ["worker"]
    environment: *caging-env
    volumes:
      - caging-data:/data
    depends_on:
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import os, redis; redis.Redis.from_url(os.environ['CAGING_REDIS_URL']).ping()"]
      interval: 15s
      timeout: 3s
      retries: 3
    restart: unless-stopped
    stop_signal: SIGINT # huey's graceful stop: finish the running job, then exit

volumes:
  redis-data:
  caging-data:
