# SPDX-License-Identifier: GPL-3.0-or-later
"""Client: flexrigd's socket from Python (docs/socket.md).

The protocol is line-delimited JSON on a Unix stream socket: one request
object per line, one reply per line, every reply {"ok": true, ...} or
{"ok": false, "error": "a sentence"}.  A Client keeps one connection for
its requests and opens another for each subscription, whose records then
stream one per line.
"""

import json
import os
import socket as _socket
import stat
import struct
import time

import numpy as np

from .errors import (BadReply, ConfigError, DaemonGone, FlexrigError, PermissionDenied,
                     RunFailed, Timeout)

DEFAULT_SOCKET = "/run/flexrig/flexrigd.sock"
LINE_MAX = 1 << 20  # a reply or record longer than this is not flexrigd's


def socket_path(socket=None):
    """The socket a client talks to: socket, else $FLEXRIG_SOCKET, else the service's."""
    return socket or os.environ.get("FLEXRIG_SOCKET") or DEFAULT_SOCKET


class _Conn:
    """One connection: requests out, lines in."""

    def __init__(self, path, timeout):
        self.path = path
        self.timeout = timeout
        s = _socket.socket(_socket.AF_UNIX, _socket.SOCK_STREAM)
        s.settimeout(timeout)
        try:
            s.connect(path)
        except FileNotFoundError:
            s.close()
            raise DaemonGone(f"flexrigd is not running (no socket at {path})") from None
        except PermissionError:
            s.close()
            raise PermissionDenied(
                f"permission denied on {path}: ask to be added to group 'flexrig'") from None
        except ConnectionRefusedError:
            s.close()
            raise DaemonGone(f"no flexrigd answers on {path} (a stale socket)") from None
        except OSError as e:
            s.close()
            raise DaemonGone(f"cannot connect to {path}: {e.strerror or e}") from None
        self.sock = s
        self.buf = b""

    def close(self):
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def send(self, obj, fds=()):
        """obj as one line; fds (descriptors) passed with it (SCM_RIGHTS)."""
        data = json.dumps(obj, separators=(",", ":")).encode() + b"\n"
        try:
            if fds:
                # the descriptors go with the first byte; the rest follows
                n = _socket.send_fds(self.sock, [data], list(fds))
                data = data[n:]
            if data:
                self.sock.sendall(data)
        except _socket.timeout:
            self.close()
            raise Timeout(f"flexrigd on {self.path} did not take the request") from None
        except OSError:
            self.close()
            raise DaemonGone("lost the connection to flexrigd") from None

    def read_line(self):
        """The next line without its newline, or None when the daemon closed
        the connection.  The whole line must come within the timeout (a
        peer that drips a byte at a time does not hold the client), and be
        at most LINE_MAX bytes."""
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        while b"\n" not in self.buf:
            if len(self.buf) > LINE_MAX:
                self.close()
                raise BadReply(f"a line from {self.path} longer than {LINE_MAX} bytes")
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    self.close()
                    raise Timeout(f"flexrigd on {self.path} did not answer in time")
                self.sock.settimeout(left)
            else:
                self.sock.settimeout(None)
            try:
                chunk = self.sock.recv(65536)
            except _socket.timeout:
                self.close()
                raise Timeout(f"flexrigd on {self.path} did not answer in time") from None
            except OSError:
                chunk = b""
            if not chunk:
                self.close()
                return None
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        if len(line) > LINE_MAX:
            self.close()
            raise BadReply(f"a line from {self.path} longer than {LINE_MAX} bytes")
        return line

    def read_object(self):
        """The next line as a JSON object (a dict), or None at the end."""
        line = self.read_line()
        if line is None:
            return None
        try:
            obj = json.loads(line)
        except (ValueError, RecursionError) as e:
            self.close()
            raise BadReply(f"bad reply from flexrigd: {str(e)[:200]}") from None
        if not isinstance(obj, dict):
            self.close()
            raise BadReply(f"bad reply from flexrigd: a JSON {type(obj).__name__}, "
                           "not an object")
        return obj

    def request(self, obj, fds=()):
        """Send obj; its reply as a dict, or the daemon's refusal raised."""
        rep = self.exchange(obj, fds)
        if not rep.get("ok"):
            raise _refusal(rep)
        return rep

    def exchange(self, obj, fds=()):
        """Send obj (with fds); its reply as a dict, refusal or not."""
        self.send(obj, fds)
        rep = self.read_object()
        if rep is None:
            raise DaemonGone("flexrigd closed the connection")
        ok = rep.get("ok")
        if not isinstance(ok, bool):
            self.close()
            raise BadReply(f'bad reply from flexrigd: "ok" is {ok!r}, not true or false')
        if not ok:
            for k in ("config_error", "output_error"):
                if k in rep and not isinstance(rep[k], bool):
                    raise BadReply(f'bad reply from flexrigd: "{k}" is not a boolean')
            if "error" in rep and not isinstance(rep["error"], str):
                raise BadReply('bad reply from flexrigd: "error" is not a string')
        return rep


def _field(rep, key, kind, what=None, optional=False):
    """rep[key] if it is of kind (a type or tuple of types; bool is no number), else BadReply."""
    if key not in rep:
        if optional:
            return None
        raise BadReply(f'bad reply from flexrigd: no "{key}"' + (f" in {what}" if what else ""))
    v = rep[key]
    if v is None and optional:
        return None
    if isinstance(v, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
        ok = False
    else:
        ok = isinstance(v, kind)
    if not ok:
        raise BadReply(f'bad reply from flexrigd: "{key}" is {type(v).__name__}'
                       + (f" in {what}" if what else ""))
    return v


def _refusal(rep):
    """The exception for an {"ok": false} reply."""
    msg = rep.get("error") or "flexrigd refused without saying why"
    if rep.get("config_error"):
        return ConfigError(msg)
    if msg.startswith("permission denied"):
        return PermissionDenied(msg)
    return FlexrigError(msg)


def _open_file(path, what):
    """path opened read-only with this process's rights: a regular file, never waited on."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as e:
        raise ConfigError(f"{path}: cannot open: {e.strerror}{what}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ConfigError(f"{path}: not a regular file{what}")
    os.set_blocking(fd, True)
    return fd


def _open_dir(path, sock):
    """The run directory path, made if missing and opened with this
    process's rights; one it made is shared with the daemon on sock (_share_dir)."""
    try:
        made = not os.path.lexists(path)
        os.makedirs(path, exist_ok=True)
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as e:
        raise FlexrigError(f"{path}: cannot make or open the run directory: {e.strerror}") from None
    if made:
        _share_dir(sock, fd)
    return fd


def _share_dir(sock, fd):
    """The run directory fd, just made, given to a flexrigd that runs as a
    user of its own (the service's): it writes the run with its own rights,
    so the directory gets the daemon's group (when this user is in it, as
    its clients are), g+rwx and setgid (the run's files that group's, so
    that this user reads them).  A daemon run as root or as this user
    needs nothing; where this user cannot, the daemon's own error says why."""
    try:
        _pid, uid, gid = struct.unpack("3i", sock.getsockopt(
            _socket.SOL_SOCKET, _socket.SO_PEERCRED, struct.calcsize("3i")))
        st = os.fstat(fd)
        if uid in (0, os.geteuid()) or st.st_uid != os.geteuid():
            return
        if st.st_gid != gid:
            os.fchown(fd, -1, gid)
        os.fchmod(fd, stat.S_IMODE(st.st_mode) | stat.S_IRWXG | stat.S_ISGID)
    except OSError:
        pass


def _set_value(v):
    """A --set VALUE as the daemon wants it: a YAML scalar as a string."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_set_value(x) for x in v) + "]"
    return repr(v) if isinstance(v, float) else str(v)


class Client:
    """A client of one flexrigd.

    socket: the daemon's socket (default $FLEXRIG_SOCKET, else
    /run/flexrig/flexrigd.sock).  timeout: seconds to wait for any one
    reply or record before raising Timeout; start_timeout: for a start's
    reply, which comes once the daemon has prepared it (the config, an
    LQG's design, the arm at rest), seconds on a slow machine.  The
    connection is opened at
    the first request, and again after the daemon went away.  Use it as a
    context manager, or call close().
    """

    def __init__(self, socket=None, timeout=5.0, start_timeout=30.0):
        self.socket = socket_path(socket)
        self.timeout = timeout
        self.start_timeout = start_timeout
        self._conn = None
        self.last_start = None  # the reply to this client's last start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def request(self, obj):
        """One raw request (a dict) and its reply; refusals raised."""
        if self._conn is None or self._conn.sock is None:
            self._conn = _Conn(self.socket, self.timeout)
        try:
            return self._conn.request(obj)
        except (DaemonGone, Timeout):
            self.close()
            raise

    def status(self):
        """The daemon's state as a dict: state, loop_tick, period_s, overruns,
        latency_ns, last (the latest tick's record), experiment (while one
        runs), trip_reason (when tripped), last_experiment, ..."""
        return self.request({"cmd": "status"})

    def start(self, file, out=None, set=None):
        """Start the experiment in file (a path); out: its run directory
        (default: the daemon's output.dir); set: {KEY: VALUE} overrides, as
        --set.  Returns the reply: experiment, dir, ticks, duration_s.
        Raises ConfigError for a file the daemon will not load."""
        # the daemon opens no path of ours: this process opens the file,
        # the run directory and the CSV profiles and passes them (docs/socket.md)
        file = os.fspath(file)
        if self._conn is None or self._conn.sock is None:
            self._conn = _Conn(self.socket, self.timeout)
        fds = [_open_file(file, "")]
        try:
            req = {"cmd": "start", "file": 0, "name": os.path.realpath(file), "cwd": os.getcwd()}
            if out is not None:
                fds.append(_open_dir(os.fspath(out), self._conn.sock))
                req["out"] = len(fds) - 1
            if set:
                req["set"] = {str(k): _set_value(v) for k, v in set.items()}
            rep = self._exchange(req, fds, self.start_timeout)
            need = rep.get("need_profiles") if isinstance(rep, dict) else None
            if not rep.get("ok") and isinstance(need, list) and len(need) == 2:
                prof = []
                for j, path in enumerate(need):
                    if isinstance(path, str):
                        fds.append(_open_file(path, f" (profile.joints[{j}].file)"))
                        prof.append(len(fds) - 1)
                    else:
                        prof.append(None)
                req["profiles"] = prof
                rep = self._exchange(req, fds, self.start_timeout)
        finally:
            for fd in fds:
                os.close(fd)
        if not rep.get("ok"):
            raise _refusal(rep)
        _field(rep, "dir", str, "the start reply")
        self.last_start = rep
        return rep

    def _exchange(self, req, fds, timeout):
        """A request with descriptors on this client's connection, its reply
        unchecked, within timeout seconds."""
        if self._conn is None or self._conn.sock is None:
            self._conn = _Conn(self.socket, self.timeout)
        self._conn.timeout = timeout
        try:
            return self._conn.exchange(req, fds)
        except (DaemonGone, Timeout):
            self.close()
            raise
        finally:
            if self._conn is not None:
                self._conn.timeout = self.timeout

    def wait(self, dir=None, timeout=None, poll_s=0.05, check=True):
        """Wait until the experiment in run directory dir (default: this
        client's last start) has ended; return how it ended, the daemon's
        last_experiment: {"name", "dir", "end_reason"}.  check: raise
        RunFailed when it ended other than "completed".  timeout: seconds,
        None for as long as it takes."""
        if dir is None:
            if not self.last_start:
                raise FlexrigError("wait: this client started nothing; give the run's dir=")
            dir = self.last_start["dir"]
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            st = self.status()
            le = st.get("last_experiment")
            if le is not None and not isinstance(le, dict):
                raise BadReply('bad reply from flexrigd: "last_experiment" is not an object')
            if le and _field(le, "dir", str, "last_experiment", optional=True) == dir:
                reason = _field(le, "end_reason", str, "last_experiment", optional=True) or ""
                if check and reason != "completed":
                    raise RunFailed(f"{le.get('name')}: {reason} ({dir})", reason, dir)
                return le
            if deadline is not None and time.monotonic() > deadline:
                raise Timeout(f"the experiment in {dir} did not end within {timeout:g} s")
            time.sleep(poll_s)

    def stop(self, wait=True, timeout=None):
        """End the experiment (outputs to 0 V, or ramped down over
        loop.stop_ramp_s); with wait, until the rig is idle or tripped.
        Returns the status then (or the stop's reply without wait)."""
        rep = self.request({"cmd": "stop"})
        if not wait:
            return rep
        limit = timeout if timeout is not None else _field(rep, "ramp_s", (int, float)) + 10
        deadline = time.monotonic() + limit
        while True:
            st = self.status()
            if st.get("state") in ("idle", "tripped"):
                return st
            if time.monotonic() > deadline:
                raise Timeout(f"the experiment did not end within {limit:g} s")
            time.sleep(0.02)

    def safe(self):
        """Outputs to 0 V at the next tick; any experiment ends ("safe").
        This needs a running daemon: after a crash use `flexrig safe`,
        which opens the device itself."""
        return self.request({"cmd": "safe"})

    def reset(self):
        """Leave the tripped state.  A rig still beyond a limit trips again
        at its next tick: that is raised too, with the reason."""
        rep = self.request({"cmd": "reset"})
        time.sleep(0.1)
        st = self.status()
        if st.get("state") == "tripped":
            raise FlexrigError("reset, but the rig tripped again at once: "
                               f"{st.get('trip_reason')}")
        return rep

    def shutdown(self):
        """The daemon ends any experiment, puts the outputs at 0 V and exits."""
        return self.request({"cmd": "shutdown"})

    def subscribe(self, decimate=1, until="end"):
        """A Subscription: an iterator of tick records (dicts, as in
        docs/socket.md) on a connection of its own, one per decimate
        loop ticks.  until="end": the records of the running experiment,
        or of the next one to start, ending when it ends; until=None: every
        record, idle ticks too, for as long as the daemon runs.  Either
        way the iteration ends, without an exception, when the daemon
        goes away (end_reason says which)."""
        return Subscription(self.socket, self.timeout, decimate, until)


_RUNNING = ("running", "stopping")


class Subscription:
    """The records of a subscription; see Client.subscribe.

    end_reason: None while it runs, then "experiment ended", "daemon went
    away" or "closed".  gaps: loop ticks the daemon did not deliver
    (dropped because this reader fell behind); 0 when every tick was seen.
    """

    def __init__(self, path, timeout, decimate, until):
        if until not in ("end", None):
            raise ValueError('until is "end" or None')
        self.until = until
        self.end_reason = None
        self.gaps = 0
        self._last_loop_tick = None
        self._last_tick = None
        self._seen_running = False
        self._conn = _Conn(path, timeout)
        try:
            rep = self._conn.request({"cmd": "subscribe", "decimation": int(decimate)})
        except Exception:
            self._conn.close()
            raise
        try:
            self.decimation = _field(rep, "decimation", int, "the subscribe reply")
            self.period_s = _field(rep, "period_s", (int, float), "the subscribe reply")
            if self.decimation < 1 or not self.period_s > 0:
                raise BadReply("bad reply from flexrigd: a decimation below 1 or a period "
                               "not above 0")
        except BadReply:
            self._conn.close()
            raise

    def __iter__(self):
        return self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self.end_reason is None:
            self.end_reason = "closed"
        self._conn.close()

    def _end(self, reason):
        self.end_reason = reason
        self._conn.close()
        raise StopIteration

    def __next__(self):
        if self.end_reason is not None:
            raise StopIteration
        while True:
            try:
                rec = self._conn.read_object()
                if rec is None:
                    self._end("daemon went away")
                lt = _field(rec, "loop_tick", int, "a record", optional=True)
                _field(rec, "tick", int, "a record", optional=True)
                _field(rec, "state", str, "a record", optional=True)
            except BadReply:
                self.end_reason = "bad record"
                self._conn.close()
                raise
            if self._last_loop_tick is not None and lt is not None:
                self.gaps += max(0, (lt - self._last_loop_tick) // self.decimation - 1)
            self._last_loop_tick = lt
            if self.until is None:
                return rec
            running = rec.get("state") in _RUNNING
            if running and self._seen_running and rec.get("tick", 0) < self._last_tick:
                self._end("experiment ended")  # the next one began between two records
            if running:
                self._seen_running = True
                self._last_tick = rec.get("tick", 0)
                return rec
            if self._seen_running:
                self._end("experiment ended")


# record field -> run.csv column names, joint 1 first
_PAIRS = (("cmd_V", "cmd%d_V"), ("theta_rad", "theta%d_rad"), ("defl_m", "defl%d_m"),
          ("model_theta_rad", "model_theta%d_rad"), ("model_defl_m", "model_defl%d_m"),
          ("err_theta_rad", "err_theta%d_rad"), ("err_defl_m", "err_defl%d_m"),
          ("setpoint_rad", "setpoint%d_rad"), ("tip_rad", "tip%d_rad"))
_SCALARS = ("loop_tick", "tick", "t_s", "latency_ns", "compute_ns", "faults")


def to_columns(records):
    """Subscribed records as numpy arrays named as run.csv's columns
    (tick, t_s, cmd1_V, ..., tip2_rad; plus loop_tick, and state as
    strings).  A record without a field gives NaN there."""
    records = list(records)
    out = {}
    for k in _SCALARS:
        out[k] = np.array([r.get(k, np.nan) for r in records], dtype=np.float64)
    for field, pattern in _PAIRS:
        for j in (0, 1):
            out[pattern % (j + 1)] = np.array(
                [r[field][j] if field in r else np.nan for r in records], dtype=np.float64)
    out["state"] = np.array([r.get("state", "") for r in records], dtype=object)
    return out
