"""Run one measurement in a fresh interpreter (so peak RSS and numba compilation are its own)."""

from __future__ import annotations

import json
import subprocess
import sys


def run_child(code: str, timeout: float = 3600) -> dict:
    """Run ``code`` with this Python; its last stdout line is a JSON object, returned (or {"error": ...})."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else f"exit {proc.returncode}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])
