"""Shared CLI plumbing: one-line argument errors, failure exit, progress bars."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn, TypeVar

if TYPE_CHECKING:
    from emfall.config import EmfallConfig

__all__ = [
    "OneLineParser",
    "add_config_argument",
    "busy",
    "check_output_dir",
    "check_output_file",
    "counted",
    "fail",
    "load_cli_config",
    "positive",
    "progress",
    "steps",
]

T = TypeVar("T")


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: ``<prog>: error: <message>``."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        # The same prefix as every other expected failure (``fail``), then where to look.
        self.exit(2, f"emfall: error: {message} (see '{self.prog} --help')\n")


def fail(message: str) -> int:
    """Print an expected failure as one line and return exit code 2."""
    print(f"emfall: error: {message}", file=sys.stderr)
    return 2


def progress(items: Iterable[T], *, total: int | None = None, label: str = "") -> Iterator[T]:
    """Iterate with a rich progress bar on a terminal (stderr), silently otherwise.

    The bar goes to stderr so that it never mixes with what a command prints on stdout.
    """
    if not sys.stderr.isatty():
        yield from items
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=total)
        for item in items:
            yield item
            bar.advance(task)


@contextlib.contextmanager
def steps(label: str, total: int) -> Iterator[Callable[[str], None]]:
    """A progress bar over ``total`` named steps of long work, for a ``log=`` callback.

    Yields ``step(message)``: each call completes one step and shows ``message`` (what is
    being done now). On a terminal the bar (with the elapsed time) goes to stderr; otherwise
    ``step`` does nothing.
    """
    if not sys.stderr.isatty():
        yield lambda _message: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=total)
        calls = 0

        def step(message: str) -> None:
            nonlocal calls
            # the first message names the first step: nothing is complete yet
            bar.update(
                task,
                completed=calls,
                total=max(total, calls + 1),  # more steps than announced: the bar grows
                description=f"{label}: {message}",
            )
            calls += 1

        yield step


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` (TOML, see configs/default.toml)."""
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="TOML config overriding the defaults (see configs/default.toml)",
    )


def load_cli_config(path: Path | None) -> EmfallConfig:
    """The config from ``--config`` (defaults when not given)."""
    from emfall.config import load_config

    return load_config(path)


def positive(flag: str, value: float) -> None:
    """Reject a non-positive or infinite numeric argument with a one-line ConfigError."""
    import math

    from emfall.errors import ConfigError

    # inf would never end a scripted scene (the person's script is extended to the duration).
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(f"argument {flag} must be a finite number > 0; got {value}")


def check_output_file(path: Path) -> None:
    """Reject, before any work, an output file that cannot be created: its folder is missing
    or is a file, or ``path`` is a folder (one-line :class:`~emfall.errors.RecordingError`)."""
    from emfall.errors import RecordingError

    if path.is_dir():
        raise RecordingError(f"cannot create {path}: it is a folder; expected a file name")
    parent = path.parent
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise RecordingError(f"cannot create {path}: its folder {parent} {what}")


def check_output_dir(path: Path, *, force: bool = False, flag: str = "--out") -> None:
    """Reject, before any work, an output folder that is a file (or under one) or, unless
    ``force``, one that already holds files (one-line :class:`~emfall.errors.RecordingError`)."""
    from emfall.errors import RecordingError

    for p in (path, *path.parents):
        if p.exists() and not p.is_dir():
            raise RecordingError(f"cannot use {path} as the {flag} folder: {p} is a file")
    if not force and path.is_dir() and any(path.iterdir()):
        raise RecordingError(
            f"{flag} folder {path} is not empty; choose a new folder or pass --force to "
            "replace what it holds"
        )


@contextlib.contextmanager
def busy(label: str) -> Iterator[None]:
    """A spinner with ``label`` and the elapsed time on a terminal (stderr); silent otherwise.

    For long work that reports no progress steps of its own.
    """
    if not sys.stderr.isatty():
        yield
        return
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    columns = (SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        bar.add_task(label, total=None)
        yield


@contextlib.contextmanager
def counted(label: str, total: int) -> Iterator[Callable[[int], None]]:
    """A progress bar over ``total`` units of work, for a ``progress=`` callback.

    Yields ``advance(n)``: ``n`` more units are done. On a terminal the bar goes to stderr;
    otherwise ``advance`` does nothing.
    """
    if not sys.stderr.isatty():
        yield lambda _n: None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=total)
        yield lambda n: bar.advance(task, n)
