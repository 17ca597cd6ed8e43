"""Output paths a command may write: checked before any work starts, so that nothing a user wrote
or recorded is replaced by mistake, and written through a temporary file that is then renamed."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from ..common.errors import COMMAND_LINE, UserError

OUR_MARK = b"shelterbot"  # every file the commands write says so near its start (header, comment, title)


def _refuse(where: str, kind: str, message: str, hint: str = "") -> UserError:
    return UserError.single(COMMAND_LINE, kind, f"{where}: {message}", hint)


def made_by_shelterbot(path: Path) -> bool:
    """Whether an existing regular file carries shelterbot's mark in its first 64 KB."""
    try:
        with open(path, "rb") as f:
            return OUR_MARK in f.read(65536)
    except OSError:
        return False


def claim_output(path: Path, option: str, inputs: Iterable[Path] = (), force: bool = False) -> None:
    """Refuse `path` up front unless it is a file this command may write: not one of its `inputs`,
    not a folder, in a folder that exists and is writable, and either new or made by shelterbot
    (any other existing file only with `force`)."""
    where = f"{option} {path}"
    if path.is_dir():
        raise _refuse(where, "bad-output", "is a folder", "give a file name")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise _refuse(where, "bad-output", f"the folder {folder} does not exist", "create it first")
    if not os.access(folder, os.W_OK):
        raise _refuse(where, "bad-output", f"the folder {folder} cannot be written to")
    try:  # a folder may say it is writable and still refuse files (/proc, a read-only mount)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise _refuse(
            where, "bad-output", f"cannot create a file in {folder}: {exc.strerror}", "write elsewhere"
        ) from None
    resolved = path.resolve()
    for source in inputs:
        if Path(source).resolve() == resolved and not force:
            raise _refuse(
                where, "output-is-input", "the output would replace this command's own input", "write elsewhere"
            )
    if path.exists() and not force:
        if not path.is_file():
            raise _refuse(where, "bad-output", "is not a regular file", "give a file name")
        if not made_by_shelterbot(path):
            raise _refuse(
                where, "output-exists", "a file that shelterbot did not write is there", "give --force to replace it"
            )


def claim_folder(path: Path, option: str) -> None:
    """Refuse an output folder up front when a file (not a folder) is in its place, or it cannot be made."""
    if path.exists() and not path.is_dir():
        raise _refuse(f"{option} {path}", "bad-output", "is a file, not a folder", "give a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _refuse(f"{option} {path}", "bad-output", f"cannot make the folder: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise _refuse(f"{option} {path}", "bad-output", "the folder cannot be written to")


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call `write(temporary)` beside `path`, then rename it into place; a failure leaves `path` as it was."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
