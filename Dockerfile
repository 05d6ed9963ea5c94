# The caging service: `caging serve` (embedded mode by default; scale-out with CAGING_REDIS_URL, see compose.yaml).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# libgomp1: the OpenMP threading layer of the solver's numba kernels (thread-safe, unlike the fallback).
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY solver ./solver
COPY service ./service
RUN pip install ".[redis]" httptools uvloop \
    && python -c "import numpy, solver; a = solver.analyze([[[0, 0], [3, 0], [3, 1], [2, 1], [2, 0.4], [1, 0.4], [1, 1], [0, 1]]]); a.query(numpy.zeros((1, 2, 2))); solver.analyze([[[0, 0], [1, 0], [1, 1]]], method='edges')"
# ^ compiles the solver's kernels into their on-disk cache at build time, so containers start warm.

RUN useradd --create-home --uid 10001 caging \
    && mkdir -p /data \
    && chown caging:caging /data
USER caging

ENV CAGING_HOST=0.0.0.0 \
    CAGING_PORT=8000 \
    CAGING_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('CAGING_PORT', '8000'), timeout=2)"]

ENTRYPOINT ["caging"]
CMD ["serve"]
