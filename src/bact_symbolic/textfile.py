"""Reading a user's text file (a dataset's CSV and TOML, an uncertainty or
samples file, a controller file): a readable UTF-8 regular file of bounded
size, or one line saying why not. A byte-order mark is dropped; a pipe, a
device or a symbolic-link loop is refused before it is read (it could block
or never end)."""

from __future__ import annotations

import errno
import os
import re
import stat
from pathlib import Path

from bact_symbolic.errors import InputError

#: The largest input file read, bytes.
MAX_FILE_BYTES = 64 * 1024 * 1024


def line_of(data: bytes, position: int) -> int:
    """The line (from 1) holding byte ``position``; line breaks as the CSV reader counts them."""
    return len(re.split(rb"\r\n|\r|\n", data[:position]))


def read_text(
    path: Path, name: str | None = None, error: type[InputError] = InputError, max_bytes: int = MAX_FILE_BYTES
) -> str | None:
    """The text of ``path`` (None if nothing is there), named ``name`` (default the
    path) in the refusal, raised as ``error``: anything but a readable UTF-8
    regular file of at most ``max_bytes`` is refused."""
    name = str(path) if name is None else name
    if not os.path.lexists(path):
        return None
    try:
        info = path.stat()
    except OSError as failure:
        if failure.errno == errno.ELOOP:
            raise error(f"{name}: a symbolic link that loops, not a file") from None
        if failure.errno == errno.ENOENT:
            raise error(f"{name}: a symbolic link to nothing, not a file") from None
        raise error(f"{name}: cannot be read ({failure.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{name}: a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{name}: not a regular file")
    if info.st_size > max_bytes:
        raise error(f"{name}: {info.st_size} bytes, more than the {max_bytes} an input file may have")
    try:
        data = path.read_bytes()
    except OSError as failure:
        raise error(f"{name}: cannot be read ({failure.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as failure:
        line = line_of(data, failure.start)
        raise error(f"{name}, line {line}: not UTF-8 text (byte 0x{data[failure.start]:02x})") from None
