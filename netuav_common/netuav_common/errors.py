"""The error contract of every netuav file reader: one typed error, one line, one exit code.

A reader that meets a bad file (a damaged bag, a scenario with a wrong key, a
delay trace with a bad row) raises a :class:`NetuavError` naming the file, the
place in it (a record offset, a YAML key, a CSV line) and what was expected.
A command-line tool catches :class:`NetuavError` only (:func:`report`): it
prints ``str(error)``, one line, and exits with :attr:`NetuavError.exit_code`,
2 for a refused input, 1 when it read part of the file and the error says how
much. Any other exception still surfaces as a traceback: that is a bug.

A node's configuration builders raise :class:`ConfigError` too; the node
runtime (:func:`netuav_common.ros.lifecycle.run_node`) reports it as one
line too (:func:`report_configuration`) and lets anything else surface. :func:`config_errors` turns the
``ValueError`` of a ROS-free core's own argument checks into one, where a
builder hands the core what the user gave.

ROS-free, imports only the standard library.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import IO

__all__ = ["NetuavError", "ConfigError", "BagError", "TraceError", "CheckpointError", "config_errors", "report",
           "report_configuration"]


class NetuavError(Exception):
    """A file or an argument netuav refuses: ``"<file>: <place>: <what was expected>"``.

    Parameters
    ----------
    what : str
        What is wrong and what was expected (one sentence, no newline).
    file : str or path, optional
        The file it is about.
    place : str, optional
        Where in the file: ``offset 1234``, ``key topics_with_message_count[0].name``, ``line 7``.
    partial : str, optional
        How much was read before the damage (``"read 40 messages"``); makes
        :attr:`exit_code` 1 instead of 2.
    """

    def __init__(self, what: str, file: str | os.PathLike[str] | None = None, place: str | None = None,
                 partial: str | None = None) -> None:
        self.what = " ".join(str(what).split())  # one line, whatever a wrapped library put in its message
        self.file = None if file is None else os.fspath(file)
        self.place = place
        self.partial = partial
        super().__init__(self.__str__())

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.place) if p]
        text = ": ".join([*parts, self.what])
        return f"{text} ({self.partial})" if self.partial else text

    @property
    def exit_code(self) -> int:
        """2: the input was refused; 1: part of it was read (the message says how much)."""
        return 1 if self.partial else 2


class ConfigError(NetuavError, ValueError):
    """A configuration file or argument netuav refuses (scenario, study, parameters, command line)."""


class BagError(NetuavError, ValueError):
    """A bag (MCAP file, its summary, metadata.yaml) that cannot be read as far as asked."""


class TraceError(ConfigError):
    """A delay trace (CSV) netuav refuses."""


class CheckpointError(ConfigError):
    """A learner checkpoint (.npz) that the estimators cannot take."""


@contextmanager
def config_errors() -> Iterator[None]:
    """Re-raise a ``ValueError`` raised inside as a :class:`ConfigError` with the same message.

    For a configuration builder calling a core that checks its arguments
    with ValueError (a delay model, a profile, the ground configuration):
    there, a refused value is one the user gave. A NetuavError passes
    unchanged (a BagError too); other exceptions (TypeError, KeyError: bugs) are not touched.
    """
    try:
        yield
    except NetuavError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def report(prog: str, error: NetuavError, stream: IO[str] | None = None) -> int:
    """Print ``error`` as the tool's one line on stderr; return the exit code to use."""
    print(f"{prog}: error: {error}", file=sys.stderr if stream is None else stream, flush=True)
    return error.exit_code


def report_configuration(prog: str, error: ConfigError, where: str | None = None,
                         stream: IO[str] | None = None) -> int:
    """Print a refused configuration as its one line, ``<prog>: invalid configuration[ (<where>)]: <error>``.

    The line of every node (:func:`netuav_common.ros.lifecycle.run_node`) and of the tools that check a
    node's configuration before it starts (``check_scenario``); ``where`` names the node of a process
    hosting several. Returns the exit code to use (2).
    """
    place = f" ({where})" if where else ""
    print(f"{prog}: invalid configuration{place}: {error}", file=sys.stderr if stream is None else stream, flush=True)
    return error.exit_code
