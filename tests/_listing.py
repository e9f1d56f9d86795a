"""What a temporary folder holds once the processes that wrote into it have gone (test helper)."""

from __future__ import annotations

import os
import time
from pathlib import Path


def settled_listing(folder: Path, timeout_s: float = 30.0) -> list[str]:
    """The listing of ``folder`` once it is empty, or after ``timeout_s`` (workers may take a
    moment to go)."""
    deadline = time.monotonic() + timeout_s
    while True:
        names = sorted(os.listdir(folder))
        if not names or time.monotonic() > deadline:
            return names
        time.sleep(0.2)
