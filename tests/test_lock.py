import errno
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import clothfold
from clothfold._lock import WINDOWS_LOCK_OFFSET, _locked_windows, locked
from clothfold.errors import InvalidInputError


def test_the_lock_excludes_another_open_file_of_the_same_file(tmp_path):
    path = tmp_path / "rows.csv"
    path.write_text("")
    order = []
    held = threading.Event()

    def holder():
        with open(path, "a") as fh, locked(fh):
            order.append("A in")
            held.set()
            time.sleep(0.3)
            order.append("A out")

    t = threading.Thread(target=holder)
    t.start()
    assert held.wait(10)
    with open(path, "a") as fh, locked(fh):  # waits for A's release
        order.append("B in")
    t.join()
    assert order == ["A in", "A out", "B in"]


def test_the_lock_excludes_another_process_until_it_releases(tmp_path):
    path = tmp_path / "rows.csv"
    path.write_text("")
    child = (
        "import sys\n"
        "from clothfold._lock import locked\n"
        f"with open({str(path)!r}, 'a') as fh, locked(fh):\n"
        "    print('held', flush=True)\n"
        "    sys.stdin.read()\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(clothfold.__file__).parents[1])}
    with subprocess.Popen(
        [sys.executable, "-c", child], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env
    ) as proc:
        try:
            assert proc.stdout.readline().strip() == b"held"
            acquired = threading.Event()

            def waiter():
                with open(path, "a") as fh, locked(fh):
                    acquired.set()

            t = threading.Thread(target=waiter)
            t.start()
            assert not acquired.wait(0.5)  # the child holds it
            proc.stdin.close()  # the child leaves its with block and exits
            assert acquired.wait(20)
            t.join()
        finally:
            if proc.poll() is None:
                proc.kill()


def test_the_lock_refuses_what_is_not_an_open_file(tmp_path):
    fh = open(tmp_path / "f", "w")
    fh.close()
    with pytest.raises(InvalidInputError, match="fh: expected an open file object"):
        locked(fh)
    with pytest.raises(InvalidInputError, match="fh: expected an open file object"):
        locked("rows.csv")


class _FakeMsvcrt:
    """msvcrt's locking interface, recording (mode, file position, bytes) of each call."""

    LK_UNLCK, LK_LOCK = 0, 1

    def __init__(self, busy_tries=0, error=errno.EDEADLK):
        self.calls = []
        self.busy_tries = busy_tries
        self.error = error

    def locking(self, fd, mode, nbytes):
        self.calls.append((mode, os.lseek(fd, 0, os.SEEK_CUR), nbytes))
        if mode == self.LK_LOCK and self.busy_tries > 0:
            self.busy_tries -= 1
            raise OSError(self.error, "Resource deadlock avoided")


def test_the_windows_lock_retries_while_busy_and_keeps_the_file_position(tmp_path):
    msvcrt = _FakeMsvcrt(busy_tries=2)
    with open(tmp_path / "rows.csv", "w+") as fh:
        fh.write("header\n")
        fh.flush()
        fd = fh.fileno()
        with _locked_windows(fd, msvcrt):
            assert os.lseek(fd, 0, os.SEEK_CUR) == 7
            assert msvcrt.calls == [(msvcrt.LK_LOCK, WINDOWS_LOCK_OFFSET, 1)] * 3
        assert msvcrt.calls[-1] == (msvcrt.LK_UNLCK, WINDOWS_LOCK_OFFSET, 1)
        assert os.lseek(fd, 0, os.SEEK_CUR) == 7
        fh.write("row\n")
    assert (tmp_path / "rows.csv").read_text() == "header\nrow\n"


def test_the_windows_lock_raises_other_errors(tmp_path):
    msvcrt = _FakeMsvcrt(busy_tries=1, error=errno.EBADF)
    with open(tmp_path / "rows.csv", "w") as fh:
        with pytest.raises(OSError) as exc, _locked_windows(fh.fileno(), msvcrt):
            pass
        assert exc.value.errno == errno.EBADF and len(msvcrt.calls) == 1


def test_only_the_lock_module_uses_fcntl():
    root = Path(clothfold.__file__).parent
    users = sorted(p.name for p in root.rglob("*.py") if "fcntl" in p.read_text())
    assert users == ["_lock.py"]
