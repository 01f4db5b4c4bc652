"""Shared CLI plumbing: one-line argument errors, failure exit, progress bars."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn, TypeVar

if TYPE_CHECKING:
    from emfall.config import EmfallConfig

__all__ = [
    "OneLineParser",
    "add_config_argument",
    "fail",
    "load_cli_config",
    "positive",
    "progress",
]

T = TypeVar("T")


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: ``<prog>: error: <message>``."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def fail(message: str) -> int:
    """Print an expected failure as one line and return exit code 2."""
    print(f"emfall: error: {message}", file=sys.stderr)
    return 2


def progress(items: Iterable[T], *, total: int | None = None, label: str = "") -> Iterator[T]:
    """Iterate with a rich progress bar on a terminal, silently otherwise."""
    if not sys.stderr.isatty():
        yield from items
        return
    from rich.progress import Progress

    with Progress(transient=True) as bar:
        task = bar.add_task(label, total=total)
        for item in items:
            yield item
            bar.advance(task)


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
