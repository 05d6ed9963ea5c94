"""Service settings, read from the environment (``CAGING_*``) with pydantic-settings.

Every field is documented in docs/service.md; the defaults run the embedded mode (SQLite index, SqliteHuey
queue, one local data directory) on 127.0.0.1:8000.
"""

from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Configuration of the API, the workers and the store (environment prefix ``CAGING_``)."""

    model_config = SettingsConfigDict(env_prefix="CAGING_", extra="ignore", frozen=True)

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    data_dir: Path = Path("./data")
    redis_url: str | None = None
    redis_prefix: str = Field(default="caging", pattern=r"^[A-Za-z0-9_]+$")
    artifacts: Literal["directory", "redis"] = "directory"
    api_keys: Annotated[tuple[str, ...], NoDecode] = ()

    workers: int = Field(default=2, ge=1, le=64)
    query_threads: int = Field(default=1, ge=1)
    compute_threads: int | None = Field(default=None, ge=1)
    method: Literal["convex", "edges"] = "convex"
    max_vertices: int = Field(default=10_000, ge=3)  # the largest size measured to fit: 4.9 GB peak (cage-rich star)
    max_polygons: int = Field(default=1_000, ge=1)
    max_body_bytes: int = Field(default=16 * 1024 * 1024, ge=1024)
    max_object_bytes: int | None = Field(default=None, ge=1024)  # upload bodies; default from max_vertices
    max_faces: int = Field(default=5_000, ge=4)  # mesh faces (3D analyses: 5,120 faces benchmarked at 0.6 GB)
    max_mesh_vertices: int = Field(default=5_000, ge=4)  # a mesh's distinct vertices
    max_mesh_bytes: int | None = Field(default=None, ge=1024)  # mesh file uploads; default from max_faces
    max_batch: int = Field(default=100_000, ge=1)
    max_paths: int = Field(default=10_000, ge=1)  # paths per /paths request
    max_path_waypoints: int = Field(default=200_000, ge=1)  # waypoints of all the paths of one request
    max_objects: int = Field(default=1_000, ge=1)  # objects per /v1/queries request (max_batch: all together)
    max_page: int = Field(default=1_000, ge=1)  # cages per page of the cage lists (the default page is 100)
    body_timeout: float = Field(default=30.0, gt=0)  # seconds for a whole request body to arrive (408 after)
    max_connections: int = Field(default=1000, ge=1)  # open connections (and requests) before a 503
    redis_timeout: float = Field(default=1.0, gt=0)  # seconds to connect to Redis and for each command

    max_attempts: int = Field(default=3, ge=1)
    retry_delay: float = Field(default=2.0, ge=0)
    heartbeat_interval: float = Field(default=2.0, gt=0)
    heartbeat_timeout: float = Field(default=60.0, gt=0)
    lease_timeout: float = Field(default=5.0, gt=0)  # a worker service silent this long is dead
    reaper_interval: float = Field(default=2.0, gt=0)
    poll_interval: float = Field(default=0.2, gt=0)
    retry_after: int = Field(default=1, ge=1)
    cache_size: int = Field(default=32, ge=1)
    cache_revalidate: float = Field(default=1.0, ge=0)
    warmup_3d: bool = True  # also compile (or load) the 3D kernels before saying ready, with the [3d] extra
    log_level: Literal["critical", "error", "warning", "info", "debug"] = "info"
    access_log: bool = False

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: object) -> object:
        """``CAGING_API_KEYS`` is a comma-separated list; blanks are dropped."""
        if isinstance(value, str):
            return tuple(k.strip() for k in value.split(",") if k.strip())
        return value

    @field_validator("redis_url", mode="before")
    @classmethod
    def _blank_is_unset(cls, value: object) -> object:
        return None if isinstance(value, str) and not value.strip() else value

    @property
    def compute_threads_per_worker(self) -> int:
        """Solver threads per worker process: ``compute_threads``, or the cores shared among the workers."""
        return self.compute_threads or max(1, (os.cpu_count() or 1) // self.workers)

    @property
    def object_body_limit(self) -> int:
        """Bytes of a JSON upload body: ``max_object_bytes``, or room for ``max_vertices`` polygon vertices
        written out at length (128 bytes each) or for a JSON mesh within the mesh limits (96 bytes per vertex,
        24 per face), and 64 KiB more, never more than ``max_body_bytes``. An upload larger than any valid
        object is refused before it is parsed."""
        room = max(128 * self.max_vertices, 96 * self.max_mesh_vertices + 24 * self.max_faces)
        return min(self.max_body_bytes, self.max_object_bytes or room + 65536)

    @property
    def mesh_body_limit(self) -> int:
        """Bytes of a mesh file upload (STL, OBJ, PLY, glTF): ``max_mesh_bytes``, or room for ``max_faces``
        faces written out at length (512 bytes each: an ASCII STL facet with long numbers) and 64 KiB more,
        never more than ``max_body_bytes``."""
        return min(self.max_body_bytes, self.max_mesh_bytes or 512 * self.max_faces + 65536)

    @property
    def scale_out(self) -> bool:
        """True when a Redis URL is configured: index and queue live in Redis, workers run separately."""
        return self.redis_url is not None

    @cached_property
    def api_key_bytes(self) -> tuple[bytes, ...]:
        return tuple(k.encode() for k in self.api_keys)
