"""Small file helpers shared by every writer: atomic writes, input protection, numbers as text."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from dynid.exceptions import InputError

__all__ = ["atomic_path", "check_not_input", "number_text"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    A crash or an exception inside the block leaves no half-written file: the temporary file is
    removed and ``path`` keeps its previous content (or stays absent).

    Args:
        path: final destination.
        suffix: suffix of the temporary file (default: that of ``path``, so that libraries which
            pick a format from the suffix, such as numpy's ``savez`` or matplotlib's ``savefig``,
            still work).
    """
    final = Path(path)
    directory = final.parent if str(final.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(
            f"{final}: directory {directory} does not exist; create it first", file=str(final)
        )
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{final.name}.", suffix=final.suffix if suffix is None else suffix, dir=directory
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if tmp.exists():
            # mkstemp creates 0600 files; an output should get the usual umask permissions.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()


def check_not_input(out: str | os.PathLike[str], inputs: Sequence[str | os.PathLike[str]]) -> None:
    """Refuse an output path that is one of the inputs (same file after resolving links).

    Raises:
        InputError: if ``out`` names one of ``inputs``.
    """
    out_path = Path(out).resolve()
    for item in inputs:
        p = Path(item)
        same = out_path == p.resolve()
        if not same and out_path.exists() and p.exists():
            same = os.path.samefile(out_path, p)
        if same:
            raise InputError(
                f"{out}: output would overwrite the input {item}; choose another output path",
                file=str(out),
            )


def number_text(x: float) -> str:
    """A number as model files write it: the shortest text that reads back the same float.

    ``repr`` without a trailing ``.0``; zero (of either sign) is ``"0"``.
    """
    x = float(x)
    if x == 0:
        return "0"
    s = repr(x)
    return s[:-2] if s.endswith(".0") else s
