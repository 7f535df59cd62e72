"""Ray as the executor (issue 19): the same records, rows and resume as the local runner.

A tiny folding episode and a one-episode grasp collection run as Ray tasks on a private local
Ray instance; their results are compared with the same seeds run in this process by the shared
fixtures (``short_episode``, ``tiny_collection``): the simulator is deterministic, so the records
must agree in everything but the wall-clock times. Several tasks in flight, failures and
streaming are tested on cheap functions (the last test).
"""

from __future__ import annotations

import csv
import json
from typing import Any

import pytest
from episode_helpers import EDGE, SHORT_PROCEDURE, SHORT_SEED

from clothfold.cli import main
from clothfold.errors import InvalidInputError
from clothfold.experiments import run_episodes
from clothfold.sim.collect import collect_grasps

pytest.importorskip("ray")

pytestmark = [pytest.mark.sim, pytest.mark.slow]

_WALL = ("wall_time", "wall_s", "median_attempt_wall_s", "wall_s_per_attempt")


def _without_wall(x: Any) -> Any:
    """``x`` with every wall-clock time removed (the only thing that may differ between runs):
    the ``wall_*`` fields and the perception's timings (``t_cloud``, ``t_markers``, ...)."""
    if isinstance(x, dict):
        return {
            k: _without_wall(v) for k, v in x.items() if k not in _WALL and not k.startswith("t_")
        }
    if isinstance(x, list):
        return [_without_wall(v) for v in x]
    return x


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# A renderer garbage-collected after Ray started in this process may fail to make its EGL context
# current when it frees it (EGL_BAD_ACCESS in mujoco's Renderer.__del__, seen once in CI, Dec 25
# 2026): teardown noise of the test process, not the behaviour under test.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_fold_on_ray_gives_the_local_records_and_resumes_locally(short_episode, tmp_path):
    config = tmp_path / "tiny.toml"
    procedure = "\n".join(f"{k} = {v}" for k, v in SHORT_PROCEDURE.items())
    config.write_text(
        f"[sim]\nedge_length = {EDGE}\nimage_width = 320\nimage_height = 240\nscan_rate = 3.0\n"
        f"[procedure]\n{procedure}\n"
    )
    out = tmp_path / "run"
    common = ["fold", "--config", str(config), "--episodes", "1", "--seed", str(SHORT_SEED)]
    common += ["--out", str(out), "--quiet"]
    assert main([*common, "--executor", "ray", "--jobs", "1"]) == 0
    saved = out / "episodes"
    assert [p.name for p in saved.iterdir()] == [f"seed_{SHORT_SEED}.json"]
    mine = json.loads((saved / f"seed_{SHORT_SEED}.json").read_text())
    mine.pop("config")
    assert _without_wall(mine) == _without_wall(json.loads(json.dumps(short_episode.to_dict())))
    report = json.loads((out / "report.json").read_text())
    assert report["config"]["run"]["executor"] == "ray"
    # The local runner takes the Ray run's records as its own: nothing runs again.
    before = {p.name: p.read_bytes() for p in saved.iterdir()}
    assert main([*common, "--executor", "local"]) == 0
    assert {p.name: p.read_bytes() for p in saved.iterdir()} == before
    again = json.loads((out / "report.json").read_text())
    assert again["summary"] == report["summary"] and again["episodes"] == report["episodes"]


def test_collection_on_ray_appends_the_local_rows(sim_config, episode_seed, tiny_collection):
    local_csv, _ = tiny_collection
    out = local_csv.parent / "on_ray.csv"
    s = collect_grasps(
        1,
        out,
        seed=episode_seed,
        jobs=1,
        attempts_per_episode=1,
        sim_config=sim_config,
        n_views=3,
        progress=False,
        executor="ray",
    )
    rows = _rows(out)
    assert s["rows"] == s["added"] == len(rows) == 1 and s["episodes"] == 1
    assert int(rows[0]["seed"]) == episode_seed
    assert _without_wall(rows[0]) == _without_wall(_rows(local_csv)[0])
    # A complete file: nothing runs (no Ray instance is started) and no byte changes.
    before = out.read_bytes()
    again = collect_grasps(1, out, seed=episode_seed, progress=False, executor="ray")
    assert again["added"] == 0 and again["episodes"] == 0 and out.read_bytes() == before


def test_refuses_an_address_without_ray_and_an_unknown_executor(tmp_path, capsys):
    with pytest.raises(InvalidInputError, match="address"):
        run_episodes(abs, [1], executor="local", address="auto", progress=False)
    with pytest.raises(InvalidInputError, match="executor"):
        run_episodes(abs, [1], executor="dask", progress=False)
    assert main(["fold", "--address", "auto", "--out", str(tmp_path / "x"), "--print-config"]) == 2
    assert "--address: needs --executor ray" in capsys.readouterr().err
    assert main(["collect-grasps", "--n", "1", "--executor", "ray", "--print-config"]) == 0
    assert 'executor = "ray"' in capsys.readouterr().out


def test_tasks_report_results_and_failures_and_stream_items_on_an_existing_connection():
    import math

    import ray

    from clothfold._ray import ray_episodes, ray_stream

    ray.init(num_cpus=2, include_dashboard=False)  # a user's own connection: used, left open
    try:
        done: dict[int, Any] = {}
        failed: dict[int, BaseException] = {}
        ray_episodes(
            math.sqrt,
            [4, -1, 9],
            jobs=2,
            address=None,
            done=done.__setitem__,
            failed=failed.__setitem__,
        )
        assert done == {4: 2.0, 9: 3.0} and list(failed) == [-1]
        assert "math domain error" in str(failed[-1])
        items: list[tuple[int, int]] = []
        ends: list[tuple[int, int]] = []
        ray_stream(
            range,  # task k yields 0 .. k
            lambda k: (k + 1,) if k < 3 else None,
            jobs=2,
            address=None,
            item=lambda k, x: items.append((k, x)),
            finished=lambda k, n: ends.append((k, n)),
        )
        assert sorted(items) == [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)]
        assert sorted(ends) == [(0, 1), (1, 2), (2, 3)]
        with pytest.raises(TypeError):  # a task that raises stops the run
            ray_stream(
                abs,
                lambda k: (k,) if k < 2 else None,
                jobs=2,
                address=None,
                item=lambda k, x: None,
                finished=lambda k, n: None,
            )
        assert ray.is_initialized()
    finally:
        ray.shutdown()
