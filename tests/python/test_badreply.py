# SPDX-License-Identifier: GPL-3.0-or-later
"""The Python client against a socket that is not a sane flexrigd (N9): a
peer that drips a byte every 0.2 s, one that sends a line longer than the
bound, subscription lines that are not JSON objects, and replies of the
wrong shape (not an object, "ok" not a boolean, an "error" not a string,
fields of the wrong type, JSON nested deeper than Python recurses).  Each
ends in a flexrig exception within the client's timeout, never a hang and
never a raw AttributeError, KeyError, TypeError, ZeroDivisionError or
RecursionError."""

import os
import socket
import threading
import time

import pytest

import flexrig


class FakeDaemon:
    """A Unix socket that answers each request line with the next of
    replies (bytes, sent whole unless drip is set: then a byte every drip s)."""

    def __init__(self, path, replies, drip=None, then=b""):
        self.path = path
        self.replies = list(replies)
        self.drip = drip
        self.then = then  # streamed after the replies (a subscription's lines)
        self.srv = socket.socket(socket.AF_UNIX)
        self.srv.bind(path)
        self.srv.listen(4)
        self.stop = False
        self.t = threading.Thread(target=self.serve, daemon=True)
        self.t.start()

    def serve(self):
        self.srv.settimeout(0.2)
        while not self.stop:
            try:
                c, _ = self.srv.accept()
            except OSError:
                continue
            threading.Thread(target=self.one, args=(c,), daemon=True).start()

    def one(self, c):
        f = c.makefile("rb")
        try:
            for rep in self.replies:
                if not f.readline():
                    return
                if self.drip:
                    for b in rep:
                        if self.stop:
                            return
                        c.sendall(bytes([b]))
                        time.sleep(self.drip)
                else:
                    c.sendall(rep)
            while self.then and not self.stop:
                c.sendall(self.then)
                time.sleep(0.01)
        except OSError:
            pass
        finally:
            c.close()

    def close(self):
        self.stop = True
        self.srv.close()
        self.t.join(2)


@pytest.fixture
def fake(scratch):
    made = []

    def make(replies, **kw):
        d = FakeDaemon(os.path.join(scratch, f"fake{len(made)}.sock"), replies, **kw)
        made.append(d)
        return d

    yield make
    for d in made:
        d.close()


def test_a_dripping_peer_times_out(fake):
    d = fake([b'{"ok":true,"state":"idle","pad":"' + b"x" * 100 + b'"}\n'], drip=0.2)
    c = flexrig.Client(d.path, timeout=1.0)
    t0 = time.monotonic()
    with pytest.raises(flexrig.Timeout):
        c.status()
    assert time.monotonic() - t0 < 3


def test_a_line_over_the_bound(fake):
    d = fake([b'{"ok":true,"x":"' + b"y" * (2 << 20) + b'"}\n'])
    with pytest.raises(flexrig.BadReply):
        flexrig.Client(d.path, timeout=5).status()


@pytest.mark.parametrize("reply", [
    b"[]", b'"ok"', b"1", b"null", b"true", b"[" * 100000 + b"]" * 100000,
    b'{"ok":"false"}', b'{"ok":"true"}', b'{"ok":1}', b"{}", b'{"ok":false,"error":5}',
    b'{"ok":false,"error":["x"]}', b'{"ok":false,"error":"x","config_error":"yes"}',
    b"{" * 50000, b"not json",
])
def test_malformed_replies(fake, reply):
    d = fake([reply + b"\n"])
    with pytest.raises(flexrig.BadReply):
        flexrig.Client(d.path, timeout=5).status()


@pytest.mark.parametrize("status", [
    b'{"ok":true,"last_experiment":5}', b'{"ok":true,"last_experiment":{"dir":7}}',
    b'{"ok":true,"last_experiment":{"dir":"/r","end_reason":3}}',
])
def test_wait_on_a_bad_status(fake, status):
    d = fake([status + b"\n"] * 3)
    with pytest.raises(flexrig.BadReply):
        flexrig.Client(d.path, timeout=5).wait(dir="/r", timeout=2)


@pytest.mark.parametrize("rep", [b'{"ok":true,"ramp_s":"x"}', b'{"ok":true,"ramp_s":null}'])
def test_stop_with_a_bad_ramp(fake, rep):
    d = fake([rep + b"\n", b'{"ok":true,"state":"idle"}\n'])
    with pytest.raises(flexrig.BadReply):
        flexrig.Client(d.path, timeout=5).stop()


@pytest.mark.parametrize("rep", [
    b'{"ok":true,"decimation":0,"period_s":0.01}', b'{"ok":true,"period_s":0.01}',
    b'{"ok":true,"decimation":"2","period_s":0.01}', b'{"ok":true,"decimation":1}',
])
def test_subscribe_with_a_bad_reply(fake, rep):
    d = fake([rep + b"\n"])
    with pytest.raises(flexrig.BadReply):
        flexrig.Client(d.path, timeout=5).subscribe()


@pytest.mark.parametrize("line", [b"garbage\n", b"[1,2]\n", b'{"loop_tick":"x","state":"running"}\n',
                                  b'{"loop_tick":1,"state":5}\n', b'{"loop_tick":1,"tick":"a","state":"running"}\n'])
def test_subscription_lines_that_are_not_records(fake, line):
    d = fake([b'{"ok":true,"decimation":1,"period_s":0.01}\n'], then=line)
    s = flexrig.Client(d.path, timeout=2).subscribe(until=None)
    t0 = time.monotonic()
    with pytest.raises(flexrig.BadReply):
        for _ in s:
            pass
    assert time.monotonic() - t0 < 4


def test_a_subscription_that_drips(fake):
    d = fake([b'{"ok":true,"decimation":1,"period_s":0.01}\n'], then=b" ")
    s = flexrig.Client(d.path, timeout=1).subscribe(until=None)
    t0 = time.monotonic()
    with pytest.raises((flexrig.Timeout, flexrig.BadReply)):
        next(s)
    assert time.monotonic() - t0 < 3


def test_a_start_may_take_longer_than_other_replies(fake, scratch):
    """A start's reply comes once the daemon has prepared it (an LQG's
    design, the arm at rest): it has start_timeout, not timeout."""
    exp = os.path.join(scratch, "exp.yaml")
    with open(exp, "w") as f:
        f.write("name: x\n")
    rep = b'{"ok":true,"experiment":"x","dir":"/tmp/x","ticks":1,"duration_s":0.01,"hdf5":false}\n'
    d = fake([rep], drip=0.02)  # about 1.7 s for the whole line
    with flexrig.Client(d.path, timeout=0.5, start_timeout=10) as c:
        assert c.start(exp)["dir"] == "/tmp/x"
    d = fake([rep], drip=0.02)
    with flexrig.Client(d.path, timeout=10, start_timeout=0.5) as c:
        t0 = time.monotonic()
        with pytest.raises(flexrig.Timeout):
            c.start(exp)
        assert time.monotonic() - t0 < 2
