"""What every ``heliotrope`` command shares: exit statuses, the two output streams (results on
stdout, progress and diagnostics on stderr), the mapping of errors onto exit statuses without a
traceback for a user's mistake, and the checks of common options.

Exit statuses: 0 success, 2 bad input or arguments, 3 a diverged simulation, 130 interrupted
(Ctrl-C), 1 only for an internal error (a bug: it prints its traceback).
"""

from __future__ import annotations

import atexit
import functools
import math
import os
import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any

import typer
from typer.core import TyperCommand

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130


class Command(TyperCommand):
    """A command whose usage line names a required argument plainly (``SCENARIO.toml``, an optional
    one ``[SCENARIO.toml]``), as click does, instead of in braces."""

    def collect_usage_pieces(self, ctx) -> list[str]:
        return [p[1:-1] if p.startswith("{") and p.endswith("}") else p for p in super().collect_usage_pieces(ctx)]


class InputError(Exception):
    """A user's mistake the command reports in one line and exits 2 for."""


@functools.cache
def out_console():
    """Results: tables and values a script may read (stdout)."""
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


@functools.cache
def err_console():
    """Progress, warnings and errors (stderr)."""
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def escape(text: object) -> str:
    """``text`` safe to print through rich (square brackets kept as they are)."""
    from rich.markup import escape as rich_escape

    return rich_escape(str(text))


def print_problems(e: BaseException) -> None:
    """Every problem of a ``heliotrope.ConfigError``, one per line, each named by its path."""
    problems = getattr(e, "problems", None) or [("", str(e))]
    err = err_console()
    err.print(f"[bold red]error:[/] {len(problems)} problem{'' if len(problems) == 1 else 's'} in the input")
    for path, message in problems:
        err.print(f"  [bold]{escape(path)}[/]: {escape(message)}" if path else f"  {escape(message)}")


def fail(message: str, code: int = EXIT_INPUT) -> typer.Exit:
    """Prints ``message`` as an error on stderr; returns the ``typer.Exit`` to raise."""
    err_console().print(f"[bold red]error:[/] {escape(message)}")
    return typer.Exit(code)


def guarded(command: Callable) -> Callable:
    """Runs a command with the conventions: a ``ConfigError`` lists its problems and exits 2, an
    ``InputError`` (or an unusable ``--out``) exits 2, a ``DivergenceError`` exits 3,
    Ctrl-C exits 130; anything else is an internal error (see ``main``)."""
    from heliotrope import ConfigError, DivergenceError
    from heliotrope.outdir import OutputDirError

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except ConfigError as e:
            print_problems(e)
            raise typer.Exit(EXIT_INPUT) from None
        except (InputError, OutputDirError) as e:
            raise fail(str(e)) from None
        except DivergenceError as e:
            raise fail(f"the simulation diverged: {e}", EXIT_DIVERGED) from None
        except KeyboardInterrupt:
            err_console().print("[yellow]interrupted[/]")
            raise typer.Exit(EXIT_INTERRUPTED) from None

    return run


def run_app(app: typer.Typer) -> None:
    """Runs ``app`` and ends the process with its status; an unexpected exception is an internal
    error (status 1, with the traceback a bug report needs).

    numpy's OpenBLAS gets one thread unless ``OPENBLAS_NUM_THREADS`` says otherwise: the commands
    multiply nothing larger than a telemetry column by a 3x3 matrix, and OpenBLAS's worker threads
    spin for about 0.1 s of CPU after numpy's import, taking the second core from the simulation
    and the output writers. The process ends by :func:`_end_process`, not by tearing the
    interpreter down."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")      # before numpy's first import
    try:
        app()
        status = EXIT_OK
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    except SystemExit as e:
        status = _exit_status(e.code)
    except Exception:  # noqa: BLE001 -- the last line of defence: a bug, reported as one
        print("internal error (a bug in heliotrope; please report it with this traceback):", file=sys.stderr)
        traceback.print_exc()
        status = EXIT_INTERNAL
    _end_process(status)


def _exit_status(code: object) -> int:
    """The exit status ``sys.exit(code)`` gives (a message is printed and gives 1)."""
    if code is None:
        return EXIT_OK
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return EXIT_INTERNAL


def _end_process(status: int) -> None:
    """Ends the process with ``status`` as the interpreter's own exit would, less its teardown:
    waits for the threads that are not daemons, runs the ``atexit`` handlers, flushes stdout and
    stderr, then exits without freeing every module and object one by one (0.06-0.1 s after a
    mission run that loaded numpy and pyarrow, a tenth of a 1 h ``heliotrope run``; mypy ends the
    same way). Every output file is closed by then: the commands close what they write."""
    for thread in threading.enumerate():
        if thread is not threading.main_thread() and not thread.daemon:
            thread.join()
    atexit._run_exitfuncs()             # the interpreter's own runner of them (no public equivalent)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):       # a closed pipe or stream: nothing left to say there
            pass
    os._exit(status)


def check_hours(value: float | None) -> float | None:
    """Typer callback of ``--hours``: a finite number of hours > 0, or absent."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"must be a finite number of hours > 0, found {value}")
    return value


def table(title: str | None = None):
    """A rich table whose cells wrap (long words fold) instead of being cut to fit the terminal;
    build it with ``add_columns`` and ``add_row``, which take text literally."""
    from rich.table import Table
    from rich.text import Text

    return Table(title=Text(title) if title else None, title_justify="left")


def add_columns(t, *names: str) -> None:
    """Columns whose headers print as given and whose cells fold rather than truncate."""
    from rich.text import Text

    for name in names:
        t.add_column(Text(name), overflow="fold")


def add_row(t, *cells: object) -> None:
    """A row printed as given (no rich markup: ``[s]`` stays ``[s]``)."""
    from rich.text import Text

    t.add_row(*(Text(str(c)) for c in cells))


def print_rows(console, title: str, columns: list[str], rows: list[list[object]]) -> None:
    """``rows`` as a table when it fits the terminal's width with every word whole, else one block
    per row (its first cell as a heading, then ``column: value`` lines): no value is cut or split."""
    t = table(title)
    add_columns(t, *columns)
    for row in rows:
        add_row(t, *row)
    from rich.measure import Measurement
    from rich.text import Text

    if Measurement.get(console, console.options.update(max_width=10**6), t).minimum <= console.width:
        console.print(t)                          # every word fits whole; cells wrap between words
        return

    console.print(Text(title))
    for row in rows:
        console.print(Text(str(row[0]), style="bold"))
        for name, cell in zip(columns[1:], row[1:]):
            console.print(Text(f"  {name}: {cell}"))


__all__ = ["EXIT_DIVERGED", "EXIT_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_OK", "Command", "InputError",
           "add_columns", "add_row", "check_hours", "err_console", "escape", "fail", "guarded", "out_console",
           "print_problems", "print_rows", "run_app", "table"]
