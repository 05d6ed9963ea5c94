"""Helpers of the service tests: real ``caging`` processes (uvicorn API, huey workers) on free ports.

Every process is started in a session of its own so that a test can stop it — and the worker processes it
forked — by its process-group id. Data directories are the tests' temporary directories; Redis tests use a
key prefix of their own and delete their keys.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np

REPO = Path(__file__).resolve().parent.parent
REDIS_URL = "redis://127.0.0.1:6379/0"

# Small objects with cages of both kinds (from the project's reference cases).
U_SHAPE = [[[0, 0], [1.8, 0], [1.8, 1.6], [1.35, 1.6], [1.35, 0.45], [0.45, 0.45], [0.45, 1.6], [0, 1.6]]]
CUPS = [
    [[0, 0], [2, 0], [2, 1], [1.7, 1], [1.7, 0.3], [0.3, 0.3], [0.3, 1], [0, 1]],
    [[0, 2.6], [0, 1.6], [0.3, 1.6], [0.3, 2.3], [1.7, 2.3], [1.7, 1.6], [2, 1.6], [2, 2.6]],
]
BOTTLE = [
    [
        [0, 0], [1.7, 0], [1.7, 1.8], [1.25, 1.8], [1.25, 2.2], [1.0, 2.2], [1.0, 1.55], [1.45, 1.55],
        [1.45, 0.25], [0.25, 0.25], [0.25, 1.55], [0.7, 1.55], [0.7, 2.2], [0.45, 2.2], [0.45, 1.8], [0, 1.8],
    ]
]  # fmt: skip


def star(n: int, seed: int = 0) -> list[list[list[float]]]:
    """A random star-shaped polygon with ``n`` vertices (its analysis takes seconds for n in the thousands)."""
    rng = np.random.default_rng(seed)
    theta = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = 1.0 + 0.5 * rng.uniform(-1, 1, n)
    return [np.c_[r * np.cos(theta), r * np.sin(theta)].tolist()]


def configurations(polygons: list[Any], n: int, seed: int = 1) -> np.ndarray:
    """``n`` random configurations over the object's bounding box grown by half its size."""
    pts = np.concatenate([np.asarray(p, dtype=float) for p in polygons])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.5 * (hi - lo)
    rng = np.random.default_rng(seed)
    return rng.uniform(lo - pad, hi + pad, size=(n, 2, 2))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(predicate: Callable[[], Any], timeout: float, interval: float = 0.05, what: str = "condition") -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout}s waiting for {what}")
        time.sleep(interval)


class Process:
    """One ``python -m service.cli ...`` process (and its children), logging to a file."""

    def __init__(self, args: list[str], data_dir: Path, env: dict[str, str] | None = None) -> None:
        self.args = args
        self.data_dir = data_dir
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("CAGING_")}
        self.env = {
            **inherited,
            "CAGING_DATA_DIR": str(data_dir),
            "CAGING_LOG_LEVEL": "info",
            "PYTHONUNBUFFERED": "1",
            **(env or {}),
        }
        self.log_path = data_dir / f"{args[0]}-{uuid.uuid4().hex[:8]}.log"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> Process:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "wb")  # noqa: SIM115 - owned by the child
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", *self.args],
            cwd=REPO,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        log.close()
        return self

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 20.0) -> None:
        """Signal the process group; SIGKILL it if it has not exited within ``timeout``."""
        if self.proc is None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, sig)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
        # The group may hold workers that outlive their parent for a moment.
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""


class Server(Process):
    """``caging serve`` on a free port; ``url`` once healthy."""

    def __init__(self, data_dir: Path, env: dict[str, str] | None = None, extra: list[str] | None = None) -> None:
        self.port = free_port()
        super().__init__(["serve", *(extra or [])], data_dir, {"CAGING_PORT": str(self.port), **(env or {})})
        self.url = f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> Server:
        super().start()

        def healthy() -> bool:
            if not self.alive():
                raise RuntimeError(f"server exited early:\n{self.log()}")
            try:
                return httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200
            except httpx.HTTPError:
                return False

        wait_for(healthy, timeout, 0.1, "the server to answer /healthz")
        return self


@contextlib.contextmanager
def running(process: Process) -> Iterator[Any]:
    process.start()
    try:
        yield process
    finally:
        process.stop()


def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2 :].split()  # after "pid (comm) ": state, ppid, ...


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"


def children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (from /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            fields = _stat(int(entry.name))
            if fields is not None and int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry.name))
    return out


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid``."""
    found: set[int] = set()
    todo = [pid]
    while todo:
        for child in children(todo.pop()):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def redis_cleanup(prefix: str) -> int:
    """Delete every key of a test prefix: the service's ``prefix:*`` and huey's ``huey.*.prefix``."""
    import redis

    client = redis.Redis.from_url(REDIS_URL)
    keys = list(client.scan_iter(f"{prefix}:*")) + list(client.scan_iter(f"huey.*.{prefix}*"))
    if keys:
        client.delete(*keys)
    return len(keys)


def near_grasps(analysis: Any) -> np.ndarray:
    """Configurations just off each cage's grasp: fingers 1-3 % farther apart for a maximal cage (squeeze-
    caged), 1-3 % closer for a minimal cage (stretch-caged)."""
    out = []
    for cages, factors in ((analysis.maximal_cages, (1.01, 1.03)), (analysis.minimal_cages, (0.99, 0.97))):
        for c in cages:
            u, v = np.asarray(c.grasp.u), np.asarray(c.grasp.v)
            m = (u + v) / 2
            out += [[m + f * (u - m), m + f * (v - m)] for f in factors]
    return np.asarray(out, dtype=np.float64).reshape(-1, 2, 2)
