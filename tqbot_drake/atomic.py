"""Writing result files atomically, so a killed job never leaves a half-written one."""

import os
from pathlib import Path


def write_text_atomic(path, text: str) -> Path:
    """Writes `text` to a temporary file beside `path`, then renames it over `path`.

    The temporary name carries the process id, so parallel workers never share one. Creates
    the parent directory. Returns the path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    tmp.replace(path)
    return path


__all__ = ["write_text_atomic"]
