# The caging service: `caging serve` (embedded mode by default; scale-out with CAGING_REDIS_URL, see compose.yaml).
#
# No image is pulled from a registry: BASE_IMAGE is a local Debian bookworm base (Python 3.11, venv, CA
# certificates, libgomp1) made by scripts/build_base_image.sh. Build with BuildKit on the host network,
# handing pip the CA bundle it trusts here (the one `pip config list` names) as a build secret:
#
#   DOCKER_BUILDKIT=1 docker build --network host --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt -t caging .
#
# `make docker-test` does all of it (base image, this image, a run, the compose scale-out).
ARG BASE_IMAGE=caging-base:bookworm
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/caging \
    PATH=/opt/caging/bin:$PATH \
    NUMBA_CACHE_DIR=/var/cache/caging/numba

# numba uses a kernel cache only where it may write: one owned by the user the service runs as.
RUN python3 -m venv /opt/caging \
    && useradd --create-home --uid 10001 caging \
    && mkdir -p /data "$NUMBA_CACHE_DIR" \
    && chown caging:caging /data "$NUMBA_CACHE_DIR"
WORKDIR /app
COPY pyproject.toml README.md ./
COPY solver ./solver
COPY service ./service
# The CA bundle is mounted for this step only (a secret, never a layer).
RUN --mount=type=secret,id=ca \
    if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi \
    && pip install ".[service,redis]" \
    && rm -rf /app/solver /app/service

USER caging
WORKDIR /home/caging
# Compile the solver's kernels into the cache now, so containers start warm (about a minute, once).
RUN python -m service.warmup

ENV CAGING_HOST=0.0.0.0 \
    CAGING_PORT=8000 \
    CAGING_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('CAGING_PORT', '8000'), timeout=2)"]

ENTRYPOINT ["caging"]
CMD ["serve"]
