"""The ``caging`` command: ``solve``, ``query``, ``path``, ``plan``, ``render``, ``trace``, ``serve`` and ``worker``.

``OBJECT`` is read by its extension: a JSON file of polygons (``{"polygons", "finger_radius"}``) or of a mesh
(``{"mesh": {"vertices", "faces"}, "finger_radius"}``), GeoJSON (``.geojson``) or WKT (``.wkt``) polygons
(``solver.formats``; ``--finger-radius``), or a mesh file (``.stl .obj .ply .glb .gltf``): a mesh is analysed
in 3D (maximal cages only), its configurations have three coordinates and ``render`` draws it as a glTF scene.
``trace`` turns a mask image into an object (``solver.trace``, the ``[trace]`` extra).

Each subcommand is a ``Command``: a name, a help line, a function that adds its arguments and one that runs
it. ``COMMANDS`` lists them; a new subcommand is one more entry (``main`` builds the parser from the list).
Bad input (and an output that cannot be written) prints one line on stderr and exits with status 2. The
command needs the ``service`` extra (``pip install '.[service]'``); without it, it says so in one line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

__all__ = ["Command", "COMMANDS", "main", "CommandError"]

log = logging.getLogger("caging.cli")
EXIT_BAD_INPUT = 2
EXIT_MISSING_EXTRA = 1
#: Modules of the ``service`` extra: without them the command says which extra to install.
_SERVICE_MODULES = {"pydantic", "pydantic_settings", "fastapi", "uvicorn", "huey", "orjson", "httpx", "tqdm"}
#: Threads of the solver's parallel kernels: read once, when the solver is first imported in a process.
_SOLVER_THREADS = "NUMBA_NUM_THREADS"
_SOLVER_THREADING_LAYER = "NUMBA_THREADING_LAYER"


class CommandError(Exception):
    """Bad input to a command: reported on one line, exit status 2."""


@dataclasses.dataclass(frozen=True)
class Command:
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# -- solve / query -------------------------------------------------------------------------------------------


def _read_json(path: str) -> Any:
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
    except OSError as exc:
        raise CommandError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise CommandError(f"{path} is not valid JSON: {exc}") from None


def _validated(model: Any, doc: Any, path: str) -> Any:
    from pydantic import ValidationError

    from service.errors import location, validation_error

    try:
        return model.model_validate(doc)
    except ValidationError as exc:
        err = validation_error(exc.errors(include_url=False, include_input=False), strip=None)
        first = err.fields["errors"][0] if err.fields.get("errors") else {"loc": [], "msg": err.message}
        raise CommandError(f"{path}: {location(first['loc'])}: {first['msg']}") from None


def _progress() -> tuple[Callable[[float, str], None] | None, Callable[[], None]]:
    """A tqdm bar on stderr fed by ``analyze(progress=...)``, only when stderr is a terminal."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    size = shutil.get_terminal_size()  # 80x24 where the terminal reports no size (tqdm would draw nothing)
    bar_format = "{desc:<24} {percentage:3.0f}%|{bar}| {elapsed}"
    bar = tqdm(total=100, file=sys.stderr, ncols=size.columns, nrows=size.lines, bar_format=bar_format)

    def update(fraction: float, stage: str) -> None:
        bar.set_description_str(stage, refresh=False)
        bar.n = round(100 * min(1.0, max(0.0, fraction)))
        bar.refresh()

    return update, bar.close


_MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf")
#: Polygon files in other formats (``solver.formats``) by extension.
_GEO_SUFFIXES = (".geojson", ".wkt")
_SUFFIXES = (".json", *_GEO_SUFFIXES, *_MESH_SUFFIXES)


def _load(path: str, finger_radius: float | None = None) -> Any:
    """The object of ``OBJECT``: polygons (an ``ObjectIn``) or a mesh (a ``solver.Mesh``), validated. The format
    is the extension's: ``.json`` (or ``-``, stdin), ``.geojson``, ``.wkt``, or a mesh file. ``finger_radius``
    (``--finger-radius``) must agree with a radius the file states."""
    import solver

    suffix = "" if path == "-" else Path(path).suffix.lower()
    if suffix not in _SUFFIXES and path != "-":
        raise CommandError(f"{path}: unknown extension {suffix or '(none)'!r}: expected one of {' '.join(_SUFFIXES)}")
    no_radius = f"{path}: --finger-radius is for polygons: a mesh states it in its JSON"
    try:
        if suffix in _MESH_SUFFIXES:
            if finger_radius is not None:
                raise CommandError(no_radius)
            return solver.load_mesh(path)
        if suffix in _GEO_SUFFIXES:
            from solver import formats

            convert = formats.from_geojson if suffix == ".geojson" else formats.from_wkt
            doc = convert(Path(path).read_bytes(), finger_radius)
        else:
            doc = _read_json(path)
            if isinstance(doc, dict) and "mesh" in doc:
                if finger_radius is not None:
                    raise CommandError(no_radius)
                from service.schemas import MeshIn

                _validated(MeshIn, doc, path)
                return solver.mesh_from_json(doc)
            if isinstance(doc, dict) and finger_radius is not None:
                from solver import formats

                stated = [("the file's finger_radius", doc["finger_radius"])] if "finger_radius" in doc else []
                doc = {**doc, "finger_radius": formats.resolve_finger_radius(finger_radius, stated, "JSON")}
    except OSError as exc:
        raise CommandError(f"cannot read {path}: {exc.strerror or exc}") from None
    except solver.CagingError as exc:
        raise CommandError(f"{path}: {exc}") from None
    plain = _plain_object(doc)
    if plain is not None:
        return plain
    from service.schemas import ObjectIn

    return _validated(ObjectIn, doc, path)


def _is_mesh(obj: Any) -> bool:
    """Is ``obj`` a ``solver.Mesh`` (without importing the 3D code when no mesh was loaded)?"""
    mesh = sys.modules.get("solver.mesh")
    return mesh is not None and isinstance(obj, mesh.Mesh)


def _finite(x: Any) -> bool:
    return type(x) in (int, float) and math.isfinite(x)


def _plain_object(doc: Any) -> Any:
    """A document that ``ObjectIn`` surely accepts, as an object with ``polygons``, ``finger_radius`` and no
    ``holes``, without importing pydantic (a solve should start fast); None for anything else, which ``ObjectIn``
    then validates and names the problem of."""
    if not isinstance(doc, dict) or not set(doc) <= {"polygons", "finger_radius"}:
        return None
    polygons, radius = doc.get("polygons"), doc.get("finger_radius", 0.0)
    if not (_finite(radius) and radius >= 0 and isinstance(polygons, list) and polygons):
        return None
    for poly in polygons:
        if not isinstance(poly, list) or len(poly) < 3:
            return None
        for p in poly:
            if not (isinstance(p, list) and len(p) == 2 and _finite(p[0]) and _finite(p[1])):
                return None
    return argparse.Namespace(polygons=polygons, finger_radius=float(radius), holes=None)


def _analyze(args: argparse.Namespace, *, maximal: bool, minimal: bool, obj: Any = None) -> Any:
    """The analysis of ``OBJECT`` (``obj`` when it is loaded already): polygons with the method asked for, or a
    mesh (maximal cages only)."""
    import solver

    obj = _load(args.object, getattr(args, "finger_radius", None)) if obj is None else obj  # commands without it
    mesh = _is_mesh(obj)
    if mesh and args.method != "convex":
        raise CommandError(f"{args.object}: a mesh is analysed by convex cells only (--method convex)")
    progress, close = _progress()
    try:
        if mesh:
            return solver.analyze(obj, progress=progress)
        return solver.analyze(
            obj.polygons, obj.finger_radius, holes=obj.holes, method=args.method, maximal=maximal, minimal=minimal,
            progress=progress,
        )
    except solver.CagingError as exc:
        raise CommandError(f"{args.object}: {exc}") from None
    finally:
        close()


def _write(doc: dict[str, Any], out: str | None) -> None:
    from service.serialize import dumps

    _write_out(dumps(doc) + b"\n", out)


def _write_out(data: bytes, out: str | None) -> None:
    """``data`` to the file ``out`` (stdout when None or ``-``); a file that cannot be written is bad input."""
    _write_chunks((data,), out)


def _write_chunks(chunks: Iterable[bytes], out: str | None) -> None:
    """A streamed answer, chunk by chunk, to the file ``out`` (stdout when None or ``-``); a file that cannot
    be written is bad input."""
    if out is None or out == "-":
        for chunk in chunks:
            sys.stdout.buffer.write(chunk)
        sys.stdout.flush()
        return
    try:
        with open(out, "wb") as f:
            for chunk in chunks:
                f.write(chunk)
    except OSError as exc:
        raise CommandError(f"cannot write {out}: {exc.strerror or exc}") from None


def _positive(text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        k = 0
    if k < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return k


def _add_common(p: argparse.ArgumentParser, output: str = "OUT.json") -> None:
    p.add_argument(
        "object",
        metavar="OBJECT",
        help='by extension: .json {"polygons": [[[x, y], ...], ...], "finger_radius": 0}, .geojson (Polygon, '
        "MultiPolygon, Feature or FeatureCollection), .wkt (POLYGON or MULTIPOLYGON), or a mesh: .stl .obj .ply "
        '.glb .gltf, or .json {"mesh": {"vertices": [[x, y, z], ...], "faces": [[i, j, k], ...]}}',
    )
    p.add_argument(
        "--finger-radius",
        type=float,
        metavar="R",
        help="the finger radius of polygons (a radius the file states must be equal; default: the file's, else 0)",
    )
    p.add_argument("--method", choices=("convex", "edges"), default="convex", help="maximal-cage method")
    p.add_argument("-o", "--output", metavar=output, help="write here instead of stdout")


def _add_solve(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument("--no-maximal", action="store_true", help="skip maximal (squeeze) cages")
    p.add_argument("--no-minimal", action="store_true", help="skip minimal (stretch) cages")
    p.add_argument("--top", type=_positive, metavar="K", help="only the K strongest cages of each kind")
    p.add_argument("--min-margin", type=float, metavar="X", help="only the cages whose margin is at least X")
    p.add_argument("--no-pieces", action="store_true", help="leave out the cages' pieces")
    p.add_argument(
        "--format",
        choices=("json", "ndjson", "arrow"),
        default="json",
        help="json: one document; ndjson: one cage per line; arrow: one Arrow IPC stream (docs/service.md)",
    )


def _solve_json(maximal: Any, minimal: Any, pieces: bool) -> Iterator[bytes]:
    """Both lists; ``minimal`` None (a mesh: not computed) is ``null``."""
    from service.serialize import cages_json_array

    yield b'{"maximal_cages":'
    yield from cages_json_array(maximal, pieces=pieces)
    yield b',"minimal_cages":'
    if minimal is None:
        yield b"null"
    else:
        yield from cages_json_array(minimal, pieces=pieces)
    yield b"}\n"


def _solve_arrow(maximal: Any, minimal: Any, pieces: bool) -> Iterator[bytes]:
    """Both cage lists in one Arrow stream: a ``kind`` column, and d_plus (d_minus) NaN on minimal (maximal) rows;
    ``minimal`` None (a mesh) leaves its rows and its count in the metadata out."""
    import numpy as np

    from service.columnar import write_stream
    from service.serialize import ARROW_ROWS, cage_columns

    tables = (maximal,) if minimal is None else (maximal, minimal)
    dtype = np.result_type(*(t.pieces.dtype for t in tables))

    def batches() -> Iterator[dict[str, Any]]:
        for table in tables:
            for a in range(0, max(len(table), 1 if table is maximal else 0), ARROW_ROWS):
                part = table[a : a + ARROW_ROWS]
                cols = cage_columns(part, pieces=False)
                nan = np.full(len(part), np.nan)
                out = {"kind": np.full(len(part), table.kind), "cage_id": cols["cage_id"]}
                out["d_plus"] = cols.get("d_plus", nan)
                out["d_minus"] = cols.get("d_minus", nan)
                out.update({k: cols[k] for k in ("margin", "grasp_u", "grasp_v", "separation")})
                if pieces:
                    from service.columnar import Ragged

                    out["pieces"] = Ragged(part.piece_offsets, part.pieces.astype(dtype, copy=False))
                yield out

    meta = {f"{t.kind}_cages": str(len(t)) for t in tables}
    return write_stream(batches(), meta)


def _run_solve(args: argparse.Namespace) -> int:
    """The cages, strongest first (``--top``, ``--min-margin``), as JSON, NDJSON or an Arrow stream."""
    analysis = _analyze(args, maximal=not args.no_maximal, minimal=not args.no_minimal)
    maximal = analysis.maximal_cages.filter(args.min_margin)[: args.top]
    minimal = None  # a mesh: stretch is not computed
    if analysis.dim == 2:
        minimal = analysis.minimal_cages.filter(args.min_margin)[: args.top]
    pieces = not args.no_pieces
    if args.format == "json":
        chunks = _solve_json(maximal, minimal, pieces)
    elif args.format == "ndjson":
        from service.serialize import cages_ndjson

        chunks = (c for t in (maximal, minimal) if t is not None for c in cages_ndjson(t, pieces=pieces))
    else:
        chunks = _solve_arrow(maximal, minimal, pieces)
    _write_chunks(chunks, args.output)
    return 0


def _add_query(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument(
        "configs",
        metavar="CONFIGS.json",
        help='{"configurations": [[[ux, uy], [vx, vy]], ...]} (a mesh: [[[ux, uy, uz], [vx, vy, vz]], ...])',
    )


def _configurations(path: str, dim: int) -> Any:
    """The configurations of ``CONFIGS.json`` as an (N, 2, dim) array, validated for the object's dimension."""
    import numpy as np

    from service.schemas import MeshQueryIn, QueryIn

    batch = _validated(MeshQueryIn if dim == 3 else QueryIn, _read_json(path), path)
    return np.asarray(batch.configurations, dtype=np.float64).reshape(-1, 2, dim)


def _run_query(args: argparse.Namespace) -> int:
    import solver
    from service.serialize import results_json

    obj = _load(args.object, args.finger_radius)
    configs = _configurations(args.configs, 3 if _is_mesh(obj) else 2)  # bad input: before the work
    analysis = _analyze(args, maximal=True, minimal=True, obj=obj)
    try:
        result = analysis.query(configs)
    except solver.CagingError as exc:
        raise CommandError(f"{args.configs}: {exc}") from None
    _write({"results": results_json(result)}, args.output)
    return 0


# -- path / plan ---------------------------------------------------------------------------------------------


def _add_path(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument(
        "paths",
        metavar="PATHS.json",
        help='{"paths": [[[[ux, uy], [vx, vy]], ...], ...]}: waypoints; both fingers move linearly between them',
    )


def _planar(args: argparse.Namespace, what: str) -> Any:
    """The loaded object of ``OBJECT``: polygons only (a mesh has no path checks)."""
    import solver

    obj = _load(args.object)
    if isinstance(obj, solver.Mesh):
        raise CommandError(f"{args.object}: {what} are for polygons; a mesh (3D) has none")
    return obj


def _run_path(args: argparse.Namespace) -> int:
    import numpy as np

    import solver
    from service.schemas import PathsIn
    from service.serialize import paths_json

    obj = _planar(args, "path checks")
    parsed = _validated(PathsIn, _read_json(args.paths), args.paths)  # bad input: before the work
    W = np.asarray([w for p in parsed.paths for w in p], dtype=np.float64).reshape(-1, 2, 2)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in parsed.paths])]).astype(np.int64)
    analysis = _analyze(args, maximal=True, minimal=True, obj=obj)
    try:
        result = analysis.check_paths(W, offsets)
    except solver.CagingError as exc:
        raise CommandError(f"{args.paths}: {exc}") from None
    _write_out(paths_json(result) + b"\n", args.output)
    return 0


def _placement(text: str) -> list[list[float]]:
    try:
        p = [float(t) for t in text.split(",")]
    except ValueError:
        p = []
    if len(p) != 4:
        raise argparse.ArgumentTypeError(f"expected ux,uy,vx,vy (the two fingers), got {text!r}")
    return [p[:2], p[2:]]


def _add_plan(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument("--start", type=_placement, required=True, metavar="UX,UY,VX,VY", help="the start placement")
    p.add_argument("--goal", type=_placement, required=True, metavar="UX,UY,VX,VY", help="the goal placement")
    p.add_argument("--problem", choices=("squeeze", "stretch"), default="squeeze", help="whose cage to stay in")


def _run_plan(args: argparse.Namespace) -> int:
    import solver

    obj = _planar(args, "plans")
    squeeze = args.problem == "squeeze"
    analysis = _analyze(args, maximal=squeeze, minimal=not squeeze, obj=obj)
    try:
        plan = analysis.plan_path(args.start, args.goal, args.problem)
    except solver.CagingError as exc:
        raise CommandError(str(exc)) from None
    _write(plan.to_dict(), args.output)
    return 0


# -- render --------------------------------------------------------------------------------------------------


def _point(text: str) -> tuple[float, ...]:
    try:
        p = tuple(float(t) for t in text.split(","))
    except ValueError:
        p = ()
    if len(p) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected x,y (or x,y,z for a mesh), got {text!r}")
    return p


def _add_render(p: argparse.ArgumentParser) -> None:
    _add_common(p, output="OUT.svg")
    p.set_defaults(output=None)
    p.add_argument("--queries", metavar="CONFIGS.json", help="also draw these configurations, coloured by result")
    p.add_argument(
        "--u", type=_point, metavar="X,Y", help="draw the caging region of finger 2 with finger 1 at X,Y (mesh: X,Y,Z)"
    )
    p.add_argument("--resolution", type=int, default=128, help="caging-region raster cells along the longer side")
    p.add_argument("--region-json", metavar="REGION.json", help="with --u: also write the caging region as JSON")
    p.add_argument("--width", type=int, default=720, help="plot width in pixels (100 to 4000)")
    p.add_argument("--no-labels", action="store_true", help="do not label the grasps with d+ / d-")
    p.add_argument(
        "--top",
        type=_positive,
        metavar="K",
        help="draw the K strongest cages of each kind (SVG: 20, at most 500; mesh: 10)",
    )
    p.add_argument(
        "--tolerance", type=float, default=1e-3, help="a mesh: the region's balls within this fraction of its diagonal"
    )


def _run_render_mesh(args: argparse.Namespace, mesh: Any) -> int:
    """A mesh's glTF scene (``-o scene.glb``, else stdout): its strongest cages and, with ``--u``, its caging
    region."""
    import solver

    if args.output not in (None, "-") and Path(args.output).suffix.lower() != ".glb":
        raise CommandError(f"{args.object}: a mesh is drawn as a glTF scene: write a .glb file, not {args.output}")
    if args.queries or args.region_json:
        raise CommandError(f"{args.object}: --queries and --region-json draw polygons; a mesh's scene takes --u")
    if args.u is not None and len(args.u) != 3:
        raise CommandError(f"--u: a mesh needs x,y,z, got {len(args.u)} numbers")
    analysis = _analyze(args, maximal=True, minimal=False, obj=mesh)
    try:
        top = 10 if args.top is None else args.top
        glb = solver.render_gltf(analysis, top=top, u=args.u, tolerance=args.tolerance * analysis.mesh.scale)
    except solver.CagingError as exc:
        raise CommandError(str(exc)) from None
    _write_out(glb, args.output)
    return 0


def _run_render(args: argparse.Namespace) -> int:
    """An SVG of the object's cages (``-o cages.svg``, else stdout); with ``--u`` its caging region. A mesh is
    drawn as a glTF scene (``-o scene.glb``)."""
    if args.region_json and args.u is None:
        raise CommandError("--region-json needs --u")
    import solver
    from solver.region import caging_region
    from solver.render import DEFAULT_TOP, render_svg

    obj = _load(args.object, args.finger_radius)
    if _is_mesh(obj):
        return _run_render_mesh(args, obj)
    if (args.output or "").lower().endswith(".glb"):
        raise CommandError(f"{args.object}: polygons are drawn as SVG: write an .svg file, not {args.output}")
    if args.u is not None and len(args.u) != 2:
        raise CommandError(f"--u: polygons need x,y, got {len(args.u)} numbers")
    queries = _configurations(args.queries, 2) if args.queries else None
    analysis = _analyze(args, maximal=True, minimal=True, obj=obj)
    try:
        region = caging_region(analysis, args.u, args.resolution) if args.u is not None else None
        svg = render_svg(
            analysis, queries=queries, region=region, labels=not args.no_labels, width=args.width, title=args.object,
            top=DEFAULT_TOP if args.top is None else args.top,
        )  # fmt: skip
    except solver.CagingError as exc:
        raise CommandError(str(exc)) from None
    if region is not None and args.region_json:
        _write(region.to_dict(), args.region_json)
    _write_out(svg.encode(), args.output)
    return 0


# -- trace ---------------------------------------------------------------------------------------------------


def _add_trace(p: argparse.ArgumentParser) -> None:
    p.add_argument("mask", metavar="MASK.png", help="a binary silhouette image (white object on black; PNG, ...)")
    p.add_argument(
        "--tolerance", type=float, default=0.5, metavar="PX", help="simplify the outline by at most PX pixels"
    )
    p.add_argument("--finger-radius", type=float, metavar="R", help="the object's finger radius, in pixels")
    p.add_argument("--threshold", type=int, default=128, help="gray values at least this are the object")
    p.add_argument("--y-down", action="store_true", help="image coordinates (y down) instead of y up")
    p.add_argument("-o", "--output", metavar="OUT.json", help="write here instead of stdout")


def _run_trace(args: argparse.Namespace) -> int:
    """The object document of a mask (``solver.trace``): pixel units, y up (``--y-down``: the image's rows)."""
    import solver
    from solver.trace import trace_mask

    try:
        doc = trace_mask(
            args.mask, args.tolerance, finger_radius=args.finger_radius, threshold=args.threshold, y_down=args.y_down
        )
    except FileNotFoundError as exc:
        raise CommandError(f"cannot read {args.mask}: {exc.strerror or exc}") from None
    except solver.MissingDependencyError as exc:
        print(f"caging trace: error: {exc}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except solver.CagingError as exc:
        raise CommandError(f"{args.mask}: {exc}") from None
    _write(doc, args.output)
    return 0


# -- serve / worker ------------------------------------------------------------------------------------------


def _settings(args: argparse.Namespace) -> Any:
    """Settings from the environment, with the command-line overrides given."""
    from pydantic import ValidationError

    from service.settings import Settings

    overrides = {k: v for k, v in vars(args).items() if k in Settings.model_fields and v is not None}
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        raise CommandError(f"bad settings: {exc.errors()[0]['loc']}: {exc.errors()[0]['msg']}") from None


def _logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), format="%(asctime)s %(levelname)s %(name)s[%(process)d]: %(message)s")


def _add_serve(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", help="bind address (CAGING_HOST, default 127.0.0.1)")
    p.add_argument("--port", type=int, help="port (CAGING_PORT, default 8000)")
    p.add_argument("--data-dir", dest="data_dir", type=Path, help="data directory (CAGING_DATA_DIR)")
    p.add_argument("--workers", type=int, help="worker processes of the embedded worker (CAGING_WORKERS)")
    p.add_argument("--no-worker", action="store_true", help="embedded mode: do not start the worker")


class _Supervisor:
    """Runs a child process and starts it again whenever it exits, until ``stop`` (which terminates it).

    The embedded worker service is such a child: a consumer SIGKILLed (or crashed) is reaped at once — no
    zombie — and replaced after a short pause that doubles while it keeps dying. The child asks to be
    signalled when the thread that started it exits, so it also ends when this process is killed.
    """

    def __init__(self, cmd: list[str], env: dict[str, str], name: str) -> None:
        self.cmd = cmd
        self.env = env
        self.name = name
        self.proc: subprocess.Popen[bytes] | None = None
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name=f"supervise-{name}", daemon=True)

    def start(self) -> _Supervisor:
        self._thread.start()
        return self

    def _run(self) -> None:
        pause = 0.5
        while True:
            with self._lock:
                if self._stopping.is_set():
                    return
                self.proc = subprocess.Popen(self.cmd, env=self.env)
                started = time.monotonic()
            status = self.proc.wait()
            if self._stopping.is_set():
                return
            pause = 0.5 if time.monotonic() - started > 60 else min(2 * pause, 10.0)
            log.warning("the %s exited with status %s; starting it again in %.1fs", self.name, status, pause)
            if self._stopping.wait(pause):
                return

    def stop(self, timeout: float = 15.0) -> None:
        with self._lock:
            self._stopping.set()
            proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._thread.join(timeout=5)


def _run_serve(args: argparse.Namespace) -> int:
    """The API under uvicorn; in the embedded mode also a worker service (a supervised child, reaping on
    start)."""
    settings = _settings(args)
    _logging(settings.log_level)
    worker: _Supervisor | None = None
    if not settings.scale_out and not args.no_worker:
        env = dict(os.environ)
        env.update(
            CAGING_DATA_DIR=str(settings.data_dir),
            CAGING_WORKERS=str(settings.workers),
            CAGING_LOG_LEVEL=settings.log_level,
        )
        env.setdefault(_SOLVER_THREADS, str(settings.compute_threads_per_worker))
        cmd = [sys.executable, "-m", "service.cli", "worker", "--embedded", "--parent-pid", str(os.getpid())]
        worker = _Supervisor(cmd, env, "embedded worker service").start()
    # Single queries are microseconds of work: a parallel kernel launch would cost more than it saves.
    os.environ.setdefault(_SOLVER_THREADS, str(settings.query_threads))
    # Queries run on the event loop and, for large batches, in worker threads at the same time: the
    # solver's kernels must then use a thread-safe threading layer (OpenMP or TBB), never "workqueue".
    os.environ.setdefault(_SOLVER_THREADING_LAYER, "threadsafe")
    import uvicorn

    from service.app import create_app

    try:
        uvicorn.run(
            create_app(settings),
            host=settings.host,
            port=settings.port,
            log_level=settings.log_level,
            access_log=settings.access_log,
            timeout_graceful_shutdown=5,
            limit_concurrency=settings.max_connections,
        )
    finally:
        if worker is not None:
            worker.stop()
    return 0


def _add_worker(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, help="worker processes (CAGING_WORKERS)")
    p.add_argument("--data-dir", dest="data_dir", type=Path, help="data directory (CAGING_DATA_DIR)")
    p.add_argument("--embedded", action="store_true", help="the only worker: re-enqueue all unfinished jobs on start")
    p.add_argument("--parent-pid", type=int, help="exit when this process exits")


def _run_worker(args: argparse.Namespace) -> int:
    settings = _settings(args)
    _logging(settings.log_level)
    os.environ.setdefault(_SOLVER_THREADS, str(settings.compute_threads_per_worker))
    from service.jobs import run_worker

    run_worker(settings, startup_reap=args.embedded, parent_pid=args.parent_pid)
    return 0


COMMANDS: list[Command] = [
    Command("solve", "compute the maximal and minimal cages of an object", _add_solve, _run_solve),
    Command("query", "answer caging queries for finger configurations", _add_query, _run_query),
    Command("serve", "run the HTTP API (and, in the embedded mode, a worker)", _add_serve, _run_serve),
    Command("worker", "run job workers (scale-out mode: as many as needed)", _add_worker, _run_worker),
    Command(
        "render", "draw an object's cages (and a caging region): SVG, or a mesh's glTF scene", _add_render, _run_render
    ),
    Command("path", "check paths of finger motions exactly: caged throughout, first violation, least margin",
            _add_path, _run_path),
    Command("plan", "plan a caged path of finger motions between two placements", _add_plan, _run_plan),
    Command("trace", "turn a binary mask image into an object (JSON) with its holes", _add_trace, _run_trace),
]


def build_parser(commands: Sequence[Command] = COMMANDS) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="caging", description="Two-finger caging: solver, service and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in commands:
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(p)
        p.set_defaults(run=command.run)
    return parser


def _require_service_extra() -> None:
    """Raise ModuleNotFoundError for a missing module of the ``service`` extra — found, not imported, so that a
    command imports only what it needs and still says up front which extra is missing."""
    import importlib.util

    for name in sorted(_SERVICE_MODULES):
        if importlib.util.find_spec(name) is None:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        _require_service_extra()
        return int(args.run(args))
    except CommandError as exc:
        print(f"caging {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in _SERVICE_MODULES:
            raise
        extra = "pip install 'two-finger-caging[service]'"
        print(f"caging {args.command}: error: needs the service extra ({extra}): no module {exc.name}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
