"""The benchmark's targets, as data (targets.json: per group, each ratio's bound and what it
says); the report compares one run's medians with them."""
from __future__ import annotations

import json
from pathlib import Path

TARGETS_FILE = Path(__file__).with_name("targets.json")
_DATA = json.loads(TARGETS_FILE.read_text())
#: {ratio: bound} of the builds' comparison and of the native routes'
TARGETS = {key: row["target"] for key, row in _DATA["builds"].items()}
NATIVE_TARGETS = {key: row["target"] for key, row in _DATA["native"].items()}
