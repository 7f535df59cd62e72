"""SimConfig: three parts, flat fields, one validation table."""

from __future__ import annotations

import dataclasses

import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim import CameraConfig, SceneConfig, SimConfig, SkillConfig
from clothfold.sim.config import validate_field


def test_defaults_are_the_parts_defaults():
    cfg = SimConfig()
    assert cfg.scene == SceneConfig() and cfg.cameras == CameraConfig()
    assert cfg.skills == SkillConfig()
    assert cfg == SimConfig()
    assert cfg.timestep == 0.005 and cfg.image_width == 640 and cfg.pickup_attempts == 2
    assert cfg.table_top == pytest.approx(0.55) and cfg.layer_thickness == pytest.approx(0.008)


def test_flat_fields_route_into_their_part():
    cfg = SimConfig(timestep=0.001, image_width=320, scan_rate=3.0)
    assert cfg.scene.timestep == cfg.timestep == 0.001
    assert cfg.cameras.image_width == cfg.image_width == 320
    assert cfg.skills.scan_rate == cfg.scan_rate == 3.0
    parts = SimConfig(cameras=CameraConfig(image_width=320), skills=SkillConfig(scan_rate=3.0))
    assert dataclasses.replace(parts, timestep=0.001) == cfg
    # flat keywords override a part given alongside
    assert SimConfig(skills=SkillConfig(scan_rate=3.0), scan_rate=2.0).scan_rate == 2.0


def test_replace_with_flat_fields():
    cfg = SimConfig(image_width=320)
    new = dataclasses.replace(cfg, hold_width=0.2)
    assert new.hold_width == 0.2 and new.image_width == 320 and cfg.hold_width == 0.24


def test_every_field_has_one_rule():
    names = SimConfig.field_names()
    assert len(names) == len(set(names))
    parts = (SceneConfig, CameraConfig, SkillConfig)
    assert set(names) == {f.name for p in parts for f in dataclasses.fields(p)}
    for name in names:
        validate_field(name, getattr(SimConfig(), name))  # the defaults pass


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pickup_attempts": -3}, "pickup_attempts: expected an integer >= 1, got -3"),
        ({"pickup_candidates": 2.5}, "pickup_candidates: expected an integer"),
        ({"image_height": True}, "image_height: expected an integer"),
        ({"shadow_size": 0}, "shadow_size"),
        ({"self_collision": "yes"}, "self_collision: expected a bool"),
        ({"scan_shadows": 1}, "scan_shadows: expected a bool"),
        ({"max_speed": 0.0}, "max_speed"),
        ({"drop_center": (0.1, 0.2, 0.3)}, r"drop_center: expected shape \(2,\)"),
        ({"forearm_heights": ()}, "forearm_heights"),
        ({"gripper": "big"}, "gripper: expected a GripperGeometry"),
        ({"view_settle_time": -0.1}, "view_settle_time"),
    ],
)
def test_invalid_fields_are_named(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        SimConfig(**kwargs)
    part = {"scene": SceneConfig, "cameras": CameraConfig, "skills": SkillConfig}
    (name,) = kwargs
    owner = next(p for p in part.values() if name in {f.name for f in dataclasses.fields(p)})
    with pytest.raises(InvalidInputError, match=match):
        owner(**kwargs)


def test_unknown_field_and_wrong_part():
    with pytest.raises(TypeError, match="bogus"):
        SimConfig(bogus=1)
    with pytest.raises(InvalidInputError, match="scene: expected a SceneConfig"):
        SimConfig(scene=CameraConfig())
    with pytest.raises(AttributeError):
        _ = SimConfig().bogus
