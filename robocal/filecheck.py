"""What every robocal file reader shares: one error type that names the file and the place.

Every reader (:func:`robocal.read_measurements`, :func:`robocal.load_ipa`,
:func:`robocal.load_result`, :func:`robocal.kinematics.read_robot_file`,
:func:`robocal.from_urdf`) refuses a damaged or foreign file with a
:class:`FileFormatError`: a ``ValueError`` whose message starts with the file
name, then the line (text files) or the field (result files), then what is
wrong and what was expected. Never a bare ``UnicodeDecodeError``,
``KeyError``, ``IndexError`` or ``RecursionError``.
"""
from __future__ import annotations

import os
import re
import secrets
import stat
from pathlib import Path


class FileFormatError(ValueError):
    """A file that cannot be read as what it claims to be.

    Attributes
    ----------
    path : pathlib.Path or str
        The file (or ``"URDF text"`` for text given directly).
    line : int or None
        1-based line number of the problem, where there is one.
    field : str or None
        The field or key of the problem (result files, robot files).

    Examples
    --------
    >>> e = FileFormatError("m.csv", "not a number: 'x'", line=3, column="q1")
    >>> str(e), e.line
    ("m.csv, line 3, column 'q1': not a number: 'x'", 3)
    """

    def __init__(self, path, message: str, line: int | None = None, column: str | None = None,
                 field: str | None = None, prefix: str = ""):
        self.path, self.line, self.column, self.field = path, line, column, field
        where = str(path)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        if field is not None:
            where += f": {prefix}(field {field})"
            super().__init__(f"{where}: {message}")
        else:
            super().__init__(f"{where}: {prefix}{message}")

    @classmethod
    def from_message(cls, path, message: str, line: int | None = None,
                     field: str | None = None) -> "FileFormatError":
        """An error whose complete message is ``message`` (which already names the file)."""
        err = cls(path, "")
        err.args = (message,)
        err.line, err.field = line, field
        return err

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _line_of(data: bytes, offset: int) -> tuple[int, int]:
    """(1-based line, 1-based byte in that line) of byte ``offset``."""
    start = data.rfind(b"\n", 0, offset) + 1
    return data.count(b"\n", 0, offset) + 1, offset - start + 1


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark dropped).

    Raises
    ------
    FileNotFoundError, IsADirectoryError, PermissionError
        Naming the file (``what`` says which kind, e.g. "measurement file").
    FileFormatError
        Bytes that are not UTF-8 (with the line and the byte) or NUL bytes.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise IsADirectoryError(f"{path}: is a folder, not a {what}") from None
    except PermissionError:
        raise PermissionError(f"{path}: permission denied (cannot read this {what})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line, col = _line_of(data, e.start)
        raise FileFormatError(path, f"not UTF-8 text (byte 0x{data[e.start]:02x} at byte "
                                    f"{col} of the line); save the {what} as UTF-8",
                              line=line) from None
    nul = text.find("\0")
    if nul >= 0:
        raise FileFormatError(path, f"a NUL character (binary data, or UTF-16 text); "
                                    f"expected a UTF-8 text {what}",
                              line=text.count("\n", 0, nul) + 1)
    return text


def lines_of(text: str) -> list[str]:
    """Lines split at ``\\n`` only (a ``\\r`` before it dropped), so that line numbers are
    those an editor shows; form feeds and other Unicode line breaks stay inside a line."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [s[:-1] if s.endswith("\r") else s for s in lines]


_NUMBER = {".": re.compile(r"[+-]?([0-9]+(\.[0-9]+)?|\.[0-9]+)([eE][+-]?[0-9]+)?"),
           ",": re.compile(r"[+-]?([0-9]+(,[0-9]+)?|,[0-9]+)([eE][+-]?[0-9]+)?")}


def parse_number(cell: str, decimal: str = ".") -> float | None:
    """``cell`` (surrounding spaces allowed) as a float, or None when it is not a plain
    decimal number with ``decimal`` as the decimal mark: ASCII digits only, at least one
    digit after a decimal mark, an optional exponent (``1.5``, ``-2e-3``, ``.5``); no
    ``1_000``, no ``12.`` (a cut number), no ``nan``/``inf``, no other scripts' digits.

    >>> parse_number(" -1.5e3 "), parse_number("12."), parse_number("1,25", ",")
    (-1500.0, None, 1.25)
    """
    s = cell.strip(" \t")
    if not _NUMBER[decimal].fullmatch(s):
        return None
    return float(s.replace(",", ".") if decimal == "," else s)


def atomic_write(path, text: str, overwrite=False) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename.

    Without ``overwrite`` an existing ``path`` raises ``FileExistsError`` (and
    stays untouched); on any failure the temporary file is removed and the
    old file (if any) is kept. The new file gets the usual mode (0666 less the
    umask, e.g. 0644); a replaced file keeps its own mode.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is false.
    IsADirectoryError
        ``path`` is a folder.
    FileNotFoundError, NotADirectoryError
        The folder of ``path`` does not exist or is not a folder (named).
    PermissionError
        The folder cannot be written (named).
    """
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a folder; give the name of a file to write")
    if not folder.exists():
        raise FileNotFoundError(f"{path}: the folder {folder} does not exist (create it first)")
    if not folder.is_dir():
        raise NotADirectoryError(f"{path}: {folder} is not a folder")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it")
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        if overwrite:
            try:
                os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))   # keep the old mode
            except FileNotFoundError:
                pass
            os.replace(tmp, path)
        else:
            _link_new(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _temporary(path: Path):
    """A new temporary file beside ``path``: (fd, name), mode 0666 less the umask."""
    for _ in range(100):
        tmp = path.parent / f".{path.name[:200]}.{secrets.token_hex(6)}.tmp"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), str(tmp)
        except FileExistsError:
            continue
        except PermissionError:
            raise PermissionError(f"{path}: cannot write in the folder {path.parent} "
                                  "(permission denied)") from None
    raise FileExistsError(f"{path}: could not create a temporary file in {path.parent}")


def _link_new(tmp, path):
    """Move ``tmp`` to ``path`` only if ``path`` does not exist (atomic where links work)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it") from None
    except OSError:          # no hard links on this file system
        if os.path.exists(path):
            raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it") from None
        os.replace(tmp, path)
