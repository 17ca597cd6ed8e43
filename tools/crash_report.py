"""A crash report for an internal error: the traceback, the command and the versions, in a new file."""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
import traceback
from importlib import metadata
from pathlib import Path


def write_crash_report(exc: BaseException) -> Path:
    """Write the report to a new file in the temporary folder and return its path (never overwrites)."""
    lines = [
        f"shelterbot crash report, {time.strftime('%Y-%m-%d %H:%M:%S %Z')}",
        f"command: {' '.join(sys.argv)}",
        f"working folder: {os.getcwd()}",
        f"python {platform.python_version()} on {platform.platform()}",
    ]
    for package in ("shelterbot", "py_trees", "pymunk", "numpy", "opencv-python-headless", "foxglove-sdk"):
        try:
            lines.append(f"{package} {metadata.version(package)}")
        except metadata.PackageNotFoundError:
            continue
    lines += ["", *traceback.format_exception(exc)]
    fd, name = tempfile.mkstemp(prefix=f"shelterbot-crash-{time.strftime('%Y%m%d-%H%M%S')}-", suffix=".txt")
    with os.fdopen(fd, "w", encoding="utf-8") as report:
        report.write("\n".join(line.rstrip("\n") for line in lines) + "\n")
    return Path(name)
