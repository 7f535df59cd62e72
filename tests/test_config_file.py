import json
from pathlib import Path

import pytest

from clothfold.config_file import (
    RUN_OPTIONS,
    RunConfig,
    config_from_dict,
    config_to_dict,
    dump_config,
    load_config,
    parse_config,
    to_toml,
)
from clothfold.errors import InvalidInputError
from clothfold.procedure import ProcedureConfig
from clothfold.sim.cameras import DepthNoise
from clothfold.sim.config import GripperGeometry, SimConfig

ROOT = Path(__file__).resolve().parents[1]


def _unusual(tmp_path):
    """A config far from the defaults: None where a default is not, tables, empty arrays."""
    base = SimConfig().gripper
    gripper = GripperGeometry(**{**base.__dict__, "max_opening": 0.07})
    sim = SimConfig(
        mesh=str(tmp_path),
        edge_length=0.06,
        young=1e6,
        self_collision=False,
        image_width=320,
        image_height=240,
        depth_noise=DepthNoise(sigma0=0.001, dropout=0.1),
        gripper=gripper,
        verify_hold_width=None,
        hold_width=0.2,
        pickup_depths=(0.02,),
        head_camera="head_rgbd",
        solver_tolerance=1e-7,
    )
    procedure = ProcedureConfig(
        max_grasps=3, turn_angles=(), reobserve=False, verify_model="single", max_wall_time=1e9
    )
    run = {"episodes": 2, "out": "runs/x", "scorer_versions": [2, 3], "scorer_csv": None}
    run["save_views"] = "runs/x/views"
    return RunConfig(sim=sim, procedure=procedure, run=run)


def test_dump_then_load_gives_an_equal_config(tmp_path):
    for config in (RunConfig(), _unusual(tmp_path)):
        path = dump_config(config, tmp_path / "sub" / "run.toml")
        assert path.is_file()
        loaded = load_config(path)
        assert loaded == config
        assert loaded.sim.depth_noise == config.sim.depth_noise
        assert loaded.sim.verify_hold_width == config.sim.verify_hold_width
        assert parse_config(to_toml(config)) == config
        # the JSON form (what records store) reads back too
        assert config_from_dict(json.loads(json.dumps(config_to_dict(config)))) == config


def test_the_written_file_has_every_field():
    data = config_to_dict(RunConfig())
    text = to_toml(RunConfig())
    for name in SimConfig.field_names():
        part = next(p for p, fields in data["sim"].items() if name in fields)
        assert name in data["sim"][part]
        assert f"\n{name} = " in text or name == "gripper"
    for name in ProcedureConfig.__dataclass_fields__:
        assert f"\n{name} = " in text
    assert '\nfold_length = "none"' in text and "[sim.scene.gripper]" in text


def test_fields_flat_or_in_their_part_and_arrays_become_tuples():
    text = """
    [sim]
    timestep = 0.002
    table_center = [1, 0, 0.3]
    [sim.cameras]
    image_width = 200
    [sim.skills]
    pickup_depths = [0.01, 0.02]
    [sim.scene.gripper]
    max_opening = 0.08
    [procedure]
    turn_angles = [1.0]
    max_robot_time = 100
    """
    c = parse_config(text)
    assert c.sim.timestep == 0.002 and c.sim.image_width == 200
    assert c.sim.table_center == (1.0, 0.0, 0.3) and isinstance(c.sim.table_center, tuple)
    assert c.sim.pickup_depths == (0.01, 0.02) and c.procedure.turn_angles == (1.0,)
    assert c.sim.gripper.max_opening == 0.08
    assert c.sim.gripper.finger_length == SimConfig().gripper.finger_length  # rest: defaults
    assert isinstance(c.procedure.max_robot_time, float)  # an int for a float field
    assert c == parse_config(to_toml(c))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[simulator]\n", "simulator: unknown table; expected one of: procedure, run, sim"),
        ("[sim]\ntimestp = 0.1\n", "sim.timestp: unknown key in [sim]; expected one of: "),
        ("[sim.scene]\nimage_width = 3\n", "(it is a field of [sim.cameras])"),
        ("[sim.cameras]\nwidth = 3\n", "sim.cameras.width: unknown key in [sim.cameras]"),
        ("[procedure]\nmax_grasp = 3\n", "procedure.max_grasp: unknown key in [procedure]"),
        ("[run]\nepisode = 3\n", "run.episode: unknown key in [run]"),
        ("[run]\nmax_grasps = 3\n", "(it is the config field [procedure] max_grasps)"),
        ("[sim.scene.gripper]\nopening = 0.1\n", "sim.scene.gripper.opening: unknown key"),
        ("[sim.depth_noise]\nsigma = 0.1\n", "sim.depth_noise.sigma: unknown key"),
    ],
)
def test_unknown_keys_are_refused_naming_key_and_table_and_the_valid_names(text, message):
    with pytest.raises(InvalidInputError) as exc:
        parse_config(text, source="run.toml")
    assert message in str(exc.value) and str(exc.value).startswith("run.toml: ")


def test_the_unknown_key_message_lists_the_valid_names():
    with pytest.raises(InvalidInputError) as exc:
        parse_config("[procedure]\nmax_grasp = 3\n")
    for name in ProcedureConfig.__dataclass_fields__:
        assert name in str(exc.value)
    with pytest.raises(InvalidInputError) as exc:
        parse_config("[run]\nepisode = 3\n", command="fold")
    assert ", ".join(sorted(RUN_OPTIONS["fold"])) in str(exc.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[sim]\ntimestep = "fast"\n', "[sim] timestep: expected a finite value > 0, got 'fast'"),
        ("[sim.skills]\npickup_attempts = 2.5\n", "[sim.skills] pickup_attempts: expected an int"),
        ("[sim.scene]\nself_collision = 1\n", "[sim.scene] self_collision: expected a bool"),
        ('[sim.scene]\ntable_center = ["a", 1, 2]\n', "sim.scene.table_center: expected an array"),
        ("[sim.scene]\ntable_center = [1, 2]\n", "table_center: expected shape (3,)"),
        ('[sim.cameras]\nhead_camera = "eye"\n', "head_camera: expected one of"),
        ("[sim.scene.gripper]\nmax_opening = -1\n", "sim.scene.gripper.max_opening: expected a"),
        ("[sim.depth_noise]\ndropout = 2.0\n", "sim.depth_noise.dropout: expected a value in"),
        ("[sim]\ndepth_noise = 3\n", "depth_noise: expected a DepthNoise or None, got int"),
        ('[sim]\nmesh = "/no/such/dir"\n', "sim.mesh: expected 'none' or the directory of a mesh"),
        ('[procedure]\nmax_grasps = "many"\n', "[procedure] max_grasps: expected an integer"),
        ('[procedure]\nverify_model = "both"\n', "verify_model: expected 'pair' or 'single'"),
        ("[run]\nepisodes = 0\n", "run.episodes: expected an integer >= 1, got 0"),
        ('[run]\nquiet = "yes"\n', "run.quiet: expected True or False"),
        ("[run]\nscorer_versions = [1.5]\n", "run.scorer_versions[0]: expected an integer"),
        ("[run]\nsave_views = 3\n", "run.save_views: expected a non-empty string (a path)"),
        ('[run]\nsave_views = ""\n', "run.save_views: expected a non-empty string (a path)"),
        ("sim = 3\n", "sim: expected a table [sim]"),
        ("[sim]\nscene = 3\n", "sim.scene: expected a table [sim.scene]"),
        ("[sim]\ntimestep = 0.1\n[sim.scene]\ntimestep = 0.2\n", "given twice (also in [sim])"),
        ("[sim\n", "expected a TOML file, got a syntax error"),
    ],
)
def test_bad_values_are_refused_naming_the_field(text, message):
    with pytest.raises(InvalidInputError) as exc:
        parse_config(text, source="run.toml")
    assert message in str(exc.value)
    assert str(exc.value).startswith("run.toml: ")  # the file is named too


def test_commands_check_their_own_run_options_and_tables():
    assert parse_config("[run]\nn = 5\n", command="collect-grasps").run == {"n": 5}
    assert parse_config("[run]\nn = 5\n", command="collect-grasps").procedure is None
    with pytest.raises(InvalidInputError, match=r"run.n: unknown key in \[run\] \(not an option"):
        parse_config("[run]\nn = 5\n", command="fold")
    with pytest.raises(InvalidInputError, match=r"\[procedure\] n_views"):
        parse_config("[run]\nviews = 5\n", command="fold")
    with pytest.raises(InvalidInputError, match="collect-grasps runs no folding procedure"):
        parse_config("[procedure]\nmax_grasps = 5\n", command="collect-grasps")
    with pytest.raises(InvalidInputError, match="command: expected one of"):
        parse_config("", command="train")


def test_the_example_file_loads(tmp_path):
    config = load_config(ROOT / "examples" / "run.toml", command="fold")
    assert config.sim.image_width == 320 and config.sim.edge_length == 0.06
    assert config.sim.depth_noise == DepthNoise(sigma0=0.0005, sigma2=0.0025)
    assert config.procedure is not None and config.procedure.max_grasps == 15
    assert config.run["episodes"] == 20
    assert load_config(dump_config(config, tmp_path / "run.toml")) == config


def test_arguments_are_checked():
    with pytest.raises(InvalidInputError, match="path: expected a str or path-like, got int"):
        load_config(3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="text: expected a string, got bytes"):
        parse_config(b"[sim]")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="data: expected a mapping of tables, got list"):
        config_from_dict([])  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="config: expected a RunConfig, got dict"):
        config_to_dict({})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="config: expected a RunConfig, got str"):
        to_toml("x")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="path: expected a str or path-like, got NoneType"):
        dump_config(RunConfig(), None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="sim: expected a SimConfig, got dict"):
        RunConfig(sim={})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="procedure: expected a ProcedureConfig or None"):
        RunConfig(procedure=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"run\.jobs: expected an integer >= 1, got 0"):
        RunConfig(run={"jobs": 0})
    with pytest.raises(InvalidInputError, match=r"run\.colour: unknown key in"):
        RunConfig(run={"colour": 1})


def test_a_mesh_object_cannot_be_written():
    from clothfold.garment import load_tshirt_mesh

    config = RunConfig(sim=SimConfig(mesh=load_tshirt_mesh()))
    with pytest.raises(InvalidInputError, match=r"sim\.mesh: expected None or a mesh directory"):
        to_toml(config)


def test_a_mesh_directory_is_read_when_the_scene_is_built(tmp_path):
    import numpy as np

    from clothfold.garment import load_tshirt_mesh, write_tshirt_mesh
    from clothfold.sim.scene import resolve_mesh

    mesh = load_tshirt_mesh()
    write_tshirt_mesh(mesh, tmp_path / "mesh")
    config = parse_config(f'[sim]\nmesh = "{tmp_path / "mesh"}"\n')
    assert config.sim.mesh == str(tmp_path / "mesh")
    assert np.array_equal(resolve_mesh(config.sim).faces, mesh.faces)
    assert load_config(dump_config(config, tmp_path / "run.toml")) == config
