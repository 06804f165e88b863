"""Files: atomic outputs, the one TOML reader of config, experiment and sweep files, and
the one CSV row reader of recorded tracks and input scripts.

Atomic outputs are written under a temporary name in the same folder, then renamed:
a failure part-way (a full disk, an encoder error, Ctrl-C) leaves the old file, or
none, never a partial one: `os.replace` within one folder is atomic.
"""

from __future__ import annotations

import contextlib
import csv
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sea_mujoco.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table of a TOML file.

    Args:
        what: what the file is, for messages ("config file", "experiment file").
    Raises:
        ConfigError: the file is missing or is not valid TOML (naming it).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{what} {str(path)!r} does not exist")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None


def csv_rows(
    path: str | Path, what: str, error: type[Exception] = ConfigError
) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of each row of a CSV file, blank and "#" comment rows left out.

    Args:
        what: what the file is, for messages ("track file", "script").
    Raises:
        error: the file is missing (naming it), when the rows are first asked for.
    """
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} {str(path)!r} does not exist")
    with p.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            if row and not row[0].strip().startswith("#"):
                yield lineno, row


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path` (same suffix); rename it to `path` on success.

    The suffix is kept because writers pick the format from it (ffmpeg, matplotlib,
    numpy's .npz). On an exception the temporary file is removed and the error raised.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file (mkstemp makes it 0600)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write `text` to `path` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)
