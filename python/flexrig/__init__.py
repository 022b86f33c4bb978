# SPDX-License-Identifier: GPL-3.0-or-later
"""flexrig: scripted experiments on flexrigd, and run directories as numpy.

    import flexrig
    with flexrig.Client() as c:                 # $FLEXRIG_SOCKET or the service's
        c.start("config/paper.yaml", set={"loop.duration_s": 2})
        c.wait()
    run = flexrig.load_run(c.last_start["dir"])
    run["theta1_rad"], run.units["theta1_rad"], run.config, run.summary

Pure Python (the standard library and numpy; h5py only to read run.h5).
docs/python.md is the manual; docs/socket.md the protocol underneath.
"""

from .client import Client, Subscription, socket_path, to_columns
from .errors import (BadReply, ConfigError, DaemonGone, FlexrigError, PermissionDenied, RunFailed,
                     RunFileError, Timeout)
from .run import Run, column_unit, load_run

__version__ = "0.1"

__all__ = [
    "BadReply",
    "Client", "Subscription", "socket_path", "to_columns",
    "Run", "load_run", "column_unit",
    "FlexrigError", "ConfigError", "PermissionDenied", "DaemonGone", "Timeout", "RunFailed",
    "RunFileError",
]
