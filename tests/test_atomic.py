"""Atomic writes hold Ctrl-C until the file is whole, then deliver it."""

from __future__ import annotations

import os
import signal

import pytest

from safeio import atomic

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py


def test_ctrl_c_inside_a_write_arrives_after_the_rename(tmp_path, monkeypatch):
    target = tmp_path / "f.bin"
    real_replace = os.replace

    def replace_after_ctrl_c(src, dst):
        # raise_signal, not os.kill(getpid()): kill may hand the signal to another of the
        # process's threads (torch's), which runs the C handler whenever it is scheduled.
        signal.raise_signal(signal.SIGINT)  # lands between the write and the rename
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace_after_ctrl_c)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # whatever ran before
    try:
        with pytest.raises(KeyboardInterrupt):
            atomic.write_bytes(target, b"whole")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
    finally:
        signal.signal(signal.SIGINT, previous)
    assert target.read_bytes() == b"whole"
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]  # no temporary file left


def test_a_custom_handler_gets_the_held_signal_once(tmp_path):
    calls = []
    previous = signal.signal(signal.SIGTERM, lambda s, f: calls.append(s))
    try:
        with atomic.signals_held():
            signal.raise_signal(signal.SIGTERM)
            signal.raise_signal(signal.SIGTERM)
            assert calls == []
        assert calls == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, previous)
