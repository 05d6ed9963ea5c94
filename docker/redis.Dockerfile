# Redis for the compose scale-out, from the same local base image (no registry): Debian's redis-server.
ARG BASE_IMAGE=caging-base:bookworm
FROM ${BASE_IMAGE}
RUN apt-get update \
    && apt-get install -y --no-install-recommends redis-server redis-tools \
    && rm -rf /var/lib/apt/lists/*
USER redis
CMD ["redis-server", "--protected-mode", "no", "--appendonly", "yes", "--dir", "/var/lib/redis"]
