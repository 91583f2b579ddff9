"""Decode MCAP files with Foxglove's own libraries under Node (tools/foxglove_decode)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

DECODER = Path(__file__).resolve().parents[2] / "tools" / "foxglove_decode"


def foxglove_counts(*paths: Path) -> dict[str, dict[str, int]]:
    """{file: {topic: messages decoded}}; AssertionError with the decoder's message when a
    schema or message does not decode. Skipped, by reason, without node or the installed
    decoders (the setup step installs them when npm is there)."""
    node = shutil.which("node")
    if node is None or not (DECODER / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip("Foxglove's decoders are not installed (needs Node.js/npm; `make setup` "
                    "runs npm ci in tools/foxglove_decode)")
    done = subprocess.run([node, str(DECODER / "decode.mjs"), *map(str, paths)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"Foxglove's decoders refused: {done.stderr.strip()}"
    counts: dict[str, dict[str, int]] = json.loads(done.stdout)
    return counts
