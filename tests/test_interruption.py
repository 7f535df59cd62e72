"""Killing a run keeps its finished work: ``clothfold fold`` and ``collect-grasps``, killed with
SIGTERM or SIGKILL and rerun, end where an uninterrupted run ends.

The commands run in a subprocess with the simulator's episode (and grasp attempt) replaced by a
quick deterministic stand-in: what is tested is the runner — atomic records, resume, the pool's
shutdown, orphaned workers — not the physics.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

_DRIVER = textwrap.dedent(
    """
    import sys, time
    import clothfold.sim.collect as collect
    import clothfold.sim.episode as episode
    from clothfold.procedure import EpisodeRecord
    from clothfold.sim.collect import COLLECTION_VERSION, CSV_COLUMNS

    def run_episode(seed, **kw):
        time.sleep(0.4)
        return EpisodeRecord(success=seed % 2 == 0, reason="folded" if seed % 2 == 0 else "budget",
                             grasps=seed % 5, robot_time=10.0 * seed, wall_time=1.0, seed=seed)

    def grasp_attempts(seed, n_attempts, **kw):
        for k in range(n_attempts):
            time.sleep(0.15)
            row = dict.fromkeys(CSV_COLUMNS, 0)
            row.update(space_points=float(100 * seed + k), label=k % 2, seed=seed, attempt=k,
                       arm="left", reason="", version=COLLECTION_VERSION, wall_time=1.0,
                       robot_time=0.5, opening=0.02)
            yield row

    episode.run_episode = run_episode
    collect.grasp_attempts = grasp_attempts
    from clothfold.cli import main
    raise SystemExit(main(sys.argv[1:]))
    """
)


def _start(tmp_path: Path, argv: list[str]) -> subprocess.Popen:
    driver = tmp_path / "driver.py"
    driver.write_text(_DRIVER)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, str(driver), *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _run(tmp_path: Path, argv: list[str]) -> subprocess.CompletedProcess:
    proc = _start(tmp_path, argv)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _wait_for(predicate, timeout: float = 60.0) -> None:
    t = time.monotonic()
    while not predicate():
        if time.monotonic() - t > timeout:
            raise AssertionError("the run made no progress")
        time.sleep(0.05)


def _report(out: Path) -> dict:
    data = json.loads((out / "report.json").read_text())
    for e in data["episodes"]:
        e.pop("config", None)
    assert data["config"]["run"].pop("out") == str(out)  # the rest of the config is the same
    return data


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killed_fold_run_resumes_to_the_uninterrupted_report(tmp_path, sig):
    argv = ["--episodes", "8", "--jobs", "2", "--quiet"]
    whole = _run(tmp_path, ["fold", "--out", str(tmp_path / "whole"), *argv])
    assert whole.returncode == 0, whole.stderr
    cut = tmp_path / "cut"
    proc = _start(tmp_path, ["fold", "--out", str(cut), *argv])
    episodes = cut / "episodes"
    _wait_for(lambda: episodes.is_dir() and len(list(episodes.glob("seed_*.json"))) >= 3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert proc.returncode == 130 and "interrupted; the finished work is saved" in err
    else:
        assert proc.returncode == -signal.SIGKILL
    kept = {p.name: p.read_text() for p in episodes.glob("seed_*.json")}
    assert 3 <= len(kept) < 8 and not (cut / "report.json").exists()
    for text in kept.values():  # every saved record is whole
        json.loads(text)
    time.sleep(0.6)  # an orphaned worker of the killed run would have finished by now
    rerun = _run(tmp_path, ["fold", "--out", str(cut), *argv])
    assert rerun.returncode == 0, rerun.stderr
    assert f"resuming: {len(kept)} of 8 episodes" in rerun.stderr or "--quiet" in argv
    for name, text in kept.items():  # kept as they were, not run again
        assert (episodes / name).read_text() == text
    assert sorted(p.name for p in episodes.glob("seed_*.json")) == [
        f"seed_{s}.json" for s in range(8)
    ]
    assert _report(cut) == _report(tmp_path / "whole")


def _rows(path: Path) -> list[tuple[int, int]]:
    with open(path, newline="") as fh:
        return [(int(r["seed"]), int(r["attempt"])) for r in csv.DictReader(fh)]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killed_collection_resumes_without_losing_or_doubling_rows(tmp_path, sig):
    out = tmp_path / "g.csv"
    argv = ["collect-grasps", "--n", "18", "--per-episode", "3", "--jobs", "2", "--quiet"]
    proc = _start(tmp_path, [*argv, "--out", str(out)])
    _wait_for(lambda: out.is_file() and len(out.read_text().splitlines()) >= 6)
    proc.send_signal(sig)
    proc.communicate(timeout=60)
    time.sleep(0.6)  # an orphaned worker would have appended by now: it must not
    before = _rows(out)
    assert 5 <= len(before) < 18 and len(set(before)) == len(before)
    text_before = out.read_text()
    rerun = _run(tmp_path, [*argv, "--out", str(out)])
    assert rerun.returncode == 0, rerun.stderr
    after = _rows(out)
    assert out.read_text().startswith(text_before)  # nothing rewritten or lost
    assert len(after) == 18 and len(set(after)) == 18  # none doubled
    assert after[: len(before)] == before
