# SPDX-License-Identifier: GPL-3.0-or-later
"""The exceptions of the flexrig package.

Every error the daemon sends back becomes one of these, carrying the
daemon's own sentence as its message (``str(e)``).  They all derive from
FlexrigError; those that match a built-in kind derive from it too
(PermissionDenied is a PermissionError, DaemonGone a ConnectionError),
so ``except PermissionError`` works as it reads.
"""

import re


class FlexrigError(Exception):
    """Something flexrigd refused or could not do; ``message`` is its sentence."""

    def __init__(self, message):
        super().__init__(message)
        self.message = message

    def __str__(self):
        return self.message


class ConfigError(FlexrigError):
    """An experiment file the daemon would not load (the CLI's exit 78).

    ``file``, ``line``, ``col`` and ``key`` are taken from the loader's
    ``FILE:LINE:COL: KEY: message`` (or ``--set KEY=VALUE: message`` for an
    override); any of them is None when the message has no such part (a
    file that cannot be read has no line).  ``reason`` is the message
    after them.
    """

    _place = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<rest>.*)$", re.S)
    _override = re.compile(r"^--set (?P<key>[^=\s]+)=.*?: (?P<rest>.*)$", re.S)

    def __init__(self, message):
        super().__init__(message)
        self.file = self.line = self.col = self.key = None
        self.reason = message
        m = self._place.match(message)
        if m:
            self.file = m.group("file")
            self.line = int(m.group("line"))
            self.col = int(m.group("col"))
            rest = m.group("rest")
            key, sep, reason = rest.partition(": ")
            if sep and " " not in key:
                self.key, self.reason = key, reason
            else:
                self.reason = rest
            return
        m = self._override.match(message)
        if m:
            self.key, self.reason = m.group("key"), m.group("rest")


class PermissionDenied(FlexrigError, PermissionError):
    """The socket or the command is not for this user (root and group flexrig only)."""


class BadReply(FlexrigError, ValueError):
    """What came back is not a reply or record of flexrigd's: not a JSON
    object, a line over the length bound, "ok" that is not a boolean, a
    field of the wrong type.  The connection is closed."""


class DaemonGone(FlexrigError, ConnectionError):
    """No flexrigd answers on the socket, or it closed the connection."""


class Timeout(FlexrigError, TimeoutError):
    """The daemon did not answer, or the experiment did not end, in time."""


class RunFailed(FlexrigError):
    """An experiment that ended other than "completed" (a fault, a stop, a
    run log that lost rows); ``end_reason`` and ``dir`` say which and where."""

    def __init__(self, message, end_reason=None, dir=None):
        super().__init__(message)
        self.end_reason = end_reason
        self.dir = dir


class RunFileError(FlexrigError, ValueError):
    """A run directory that cannot be read whole: a torn or cut run.csv, a
    config.yaml or JSON file that does not parse."""
