"""The folding procedure against a scripted fake robot (no simulator).

The fake "shirt" is a strip of V vertices 5 cm apart (geodesic distance = 5 cm × |i − j|) with the
shoulders at both ends. A marker sits on every vertex; a scan sees the vertices within ``reach``
of the held one. Marker ``i`` is observed at (i + 1, 0, 0) in the gripper frame, so a grasp pose's x
coordinate (world = gripper frame here) minus one tells the fake robot which vertex it grasps.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.interface import GraspOutcome, Robot, other_arm
from clothfold.policy import GreedyPolicy
from clothfold.procedure import (
    FoldingProcedure,
    Observation,
    ProcedureConfig,
    first_reachable_pose,
)

V = 11
H = 0.05
SHOULDERS = (0, 3)  # on both sides of the "neck", as on a T-shirt
GEO = H * np.abs(np.arange(V)[:, None] - np.arange(V)[None, :]).astype(float)


@dataclass
class FakeRobot:
    start: int = 10
    reach: int = 3
    fail_grasps: set = field(default_factory=set)  # indices of grasp attempts that fail
    drop_on_fail: bool = False
    reachable_turn: float | None = None  # only poses turned by this angle are reachable
    fault_at_scan: int | None = None
    held: dict = field(default_factory=dict)
    grasped: dict = field(default_factory=dict)  # ground truth of each arm's latest grasp
    n_grasps: int = 0
    n_scans: int = 0
    turned: list = field(default_factory=list)
    folded: bool = False
    _fault: str = ""
    _time: float = 0.0

    @property
    def fault(self):
        return self._fault

    @property
    def time(self):
        return self._time

    def pick_up_highest_point(self):
        self._time += 10
        self.held = {"left": self.start}
        return "left"

    def holding(self, arm):
        return arm in self.held

    def scan(self, arm, n_views):
        self._time += 30
        self.n_scans += 1
        if self.fault_at_scan is not None and self.n_scans >= self.fault_at_scan:
            self._fault = "simulation unstable"
        return [arm] * n_views

    def rotate_held(self, arm, angle):
        self.turned.append(angle)

    def reachable(self, arm, pose):
        if self.reachable_turn is None:
            return True
        # a pose turned by pi about the gripper (at the origin) has negative x
        return pose.position[0] < 0 if self.reachable_turn else pose.position[0] > 0

    def grasp(self, arm, pose):
        self._time += 20
        k = self.n_grasps
        self.n_grasps += 1
        if k in self.fail_grasps:
            if self.drop_on_fail:
                self.held = {}
            self.grasped[arm] = {"held_vertices": [], "n_layers": 0}
            return GraspOutcome(success=False, reason="nothing between the pads")
        vertex = round(abs(pose.position[0])) - 1
        self.held[arm] = vertex
        self.grasped[arm] = {"held_vertices": [vertex], "n_layers": 1}
        return GraspOutcome(success=True)

    def release(self, arm):
        self._time += 5
        self.held.pop(arm, None)

    def present_for_verification(self):
        self._time += 30
        return ["left", "right"]

    def fold(self):
        self.folded = True
        return True

    def truth(self):
        """The evaluation channel: what is held now and what each arm's latest grasp got."""
        return {
            "held_vertices": {a: [v] for a, v in self.held.items()},
            "n_layers": {a: 1 for a in self.held},
            "grasp": {a: dict(g) for a, g in self.grasped.items()},
        }


def make_procedure(robot, *, wrong_verification=0, config=None, plan_empty=(), metric=False):
    """The procedure on the fake robot. Its marker positions encode vertices, not distances, so
    the geometric consistency checks are off unless ``metric`` (the test then places markers)."""
    state = {"wrong": wrong_verification}
    config = config or ProcedureConfig(n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01)
    if not metric:
        config = dataclasses.replace(config, candidate_tolerance=None, relocate_tolerance=None)

    def perceive(views, arm):
        # views are the arm names (scan) or both arms (verification)
        v = robot.held.get(arm)
        if v is None:
            return Observation(np.zeros(0, np.int64), np.zeros((0, 3)), np.eye(4))
        ids = np.arange(max(0, v - robot.reach), min(V, v + robot.reach + 1))
        info = {"verification": len(set(views)) == 2, "arm": arm}
        return Observation(
            ids, np.c_[ids + 1, np.zeros((len(ids), 2))].astype(float), np.eye(4), info=info
        )

    def estimate(obs, target_vertex=None):  # ignores the aimed vertex
        if len(obs.marker_ids) == 0:
            return None
        vertex = robot.held[obs.info["arm"]]
        if obs.info.get("verification") and state["wrong"] > 0 and vertex == SHOULDERS[1]:
            state["wrong"] -= 1
            vertex = V // 2  # a wrong estimate: not a shoulder
        return type("Est", (), {"vertex": vertex})()

    def plan(obs, p, rng):
        if round(p[0]) - 1 in plan_empty:
            return []
        pose = type("P", (), {})()
        pose.position, pose.rotation, pose.opening = np.asarray(p, float), np.eye(3), 0.05
        return [pose]

    return FoldingProcedure(
        robot,
        shoulders=SHOULDERS,
        geodesics=GEO,
        marker_vertices={i: i for i in range(V)},
        perceive=perceive,
        estimate=estimate,
        plan=plan,
        policy=GreedyPolicy(near_tolerance=0.01),
        config=config,
        truth=robot.truth,
    )


def kinds(rec):
    return [s.kind for s in rec.steps]


def test_fake_robot_satisfies_protocol():
    assert isinstance(FakeRobot(), Robot)


def test_greedy_walk_to_both_shoulders_and_fold():
    robot = FakeRobot(start=10, reach=3)
    rec = make_procedure(robot).run(rng=0)
    assert rec.success and rec.reason == "folded" and robot.folded
    # held 10 sees 7..10 -> grasps 7 -> sees 4..10 -> grasps 4 -> sees 1..7 -> grasps 3 (a
    # shoulder) -> target the other one: sees 0..6 -> grasps 0 -> both held: verify, fold.
    grasped = [s.info["vertex"] for s in rec.steps if s.kind == "grasp"]
    assert grasped == [7, 4, 3, 0]
    assert sorted(robot.held.values()) == [0, 3]
    assert rec.grasps == 4 and rec.failed_grasps == 0
    assert kinds(rec).count("release") == 3
    assert kinds(rec)[0] == "pickup" and kinds(rec)[-2:] == ["verify", "fold"]
    verify = next(s for s in rec.steps if s.kind == "verify")  # the truth, for evaluation only
    assert sorted(v for held in verify.info["true_held"].values() for v in held) == [0, 3]
    # every estimate is recorded with the truth
    assert all(e["true_vertices"] == [e["vertex"]] for e in rec.estimates)
    assert rec.robot_time == pytest.approx(robot.time)


def test_on_step_sees_every_step_as_it_ends():
    seen = []
    rec = make_procedure(FakeRobot(start=10, reach=3)).run(rng=0, on_step=seen.append)
    assert seen == rec.steps and len(seen) > 5
    with pytest.raises(InvalidInputError, match="on_step: expected a callable"):
        make_procedure(FakeRobot()).run(rng=0, on_step="print")


def test_estimator_with_target_vertex_gets_the_aimed_vertex():
    robot = FakeRobot(start=10, reach=3)
    proc = make_procedure(robot)
    inner, calls = proc.estimate, []

    def estimate(obs, target_vertex=None):
        calls.append((obs.info["arm"], target_vertex))
        return inner(obs)

    proc = make_procedure(robot)
    proc.estimate = estimate
    rec = proc.run(rng=0)
    assert rec.success
    grasped = [(s.info["arm"], s.info["vertex"]) for s in rec.steps if s.kind == "grasp"]
    # after the pick-up nothing was aimed at (None is not passed); after each grasp the
    # holding arm's aimed vertex is
    assert calls[0] == (robot_first_arm(rec), None)
    assert [c for c in calls[1 : len(grasped)]] == grasped[:-1]
    # a plain estimate(obs) callable fits the protocol once wrapped
    plain_calls = []

    def plain(obs):
        plain_calls.append(obs)
        return inner(obs)

    proc = make_procedure(FakeRobot(start=10, reach=3))
    inner = proc.estimate
    proc.estimate = lambda obs, target_vertex=None: plain(obs)
    assert proc.run(rng=0).success and plain_calls


def robot_first_arm(rec):
    return rec.steps[0].info["arm"]


def test_start_at_shoulder_needs_one_grasp_when_other_shoulder_visible():
    robot = FakeRobot(start=0, reach=V)
    rec = make_procedure(robot).run(rng=0)
    assert rec.success and rec.grasps == 1  # the paper's best run: one grasp


def test_failed_grasps_are_counted_and_retried():
    robot = FakeRobot(start=5, reach=3, fail_grasps={0, 1})
    rec = make_procedure(robot).run(rng=0)
    assert rec.success
    assert rec.failed_grasps == 2
    assert rec.failed_grasp_share == pytest.approx(2 / rec.grasps)
    # a failed grasp is followed by a rescan
    k = kinds(rec)
    first_grasp = k.index("grasp")
    assert k[first_grasp + 1] == "scan"


def test_dropped_shirt_is_picked_up_again():
    robot = FakeRobot(start=10, reach=3, fail_grasps={0}, drop_on_fail=True)
    rec = make_procedure(robot).run(rng=0)
    assert rec.pickups == 2
    assert rec.success


def test_verification_failure_goes_back_to_scanning():
    robot = FakeRobot(start=5, reach=V)
    rec = make_procedure(robot, wrong_verification=1).run(rng=0)
    verify = [s for s in rec.steps if s.kind == "verify"]
    assert [s.info["ok"] for s in verify] == [False, True]
    assert rec.success
    i = kinds(rec).index("verify")
    assert kinds(rec)[i + 1 : i + 3] == ["release", "scan"]


def test_verification_gives_up_after_limit():
    robot = FakeRobot(start=5, reach=V)
    cfg = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_verifications=2
    )
    rec = make_procedure(robot, wrong_verification=10, config=cfg).run(rng=0)
    assert not rec.success and rec.reason == "verification failed"
    assert not robot.folded


def test_budget_exhausted():
    robot = FakeRobot(start=5, reach=3, fail_grasps=set(range(100)))
    cfg = ProcedureConfig(n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_grasps=4)
    rec = make_procedure(robot, config=cfg).run(rng=0)
    assert not rec.success and rec.reason == "grasp budget exhausted"
    assert rec.grasps == 4 and rec.failed_grasps == 4


def test_holding_arm_turns_the_shirt_to_reach():
    robot = FakeRobot(start=5, reach=V, reachable_turn=np.pi)
    rec = make_procedure(robot).run(rng=0)
    assert rec.success
    assert robot.turned and all(a == pytest.approx(np.pi) for a in robot.turned)


def test_no_valid_pose_falls_back_to_next_point():
    robot = FakeRobot(start=5, reach=V)
    rec = make_procedure(robot, plan_empty=(0,)).run(rng=0)
    plans = [s for s in rec.steps if s.kind == "plan" and "vertex" in s.info]
    assert plans[0].info["vertex"] == 0 and plans[0].info["n_poses"] == 0
    assert plans[1].info["vertex"] == 3  # the next best point: the other shoulder


def test_never_any_pose_ends_the_episode():
    robot = FakeRobot(start=5, reach=V)
    rec = make_procedure(robot, plan_empty=tuple(range(V))).run(rng=0)
    assert not rec.success and rec.reason == "no reachable valid grasp pose"
    assert rec.grasps == 0


def test_robot_fault_ends_the_episode_with_its_reason():
    robot = FakeRobot(start=5, reach=3, fault_at_scan=2)
    rec = make_procedure(robot).run(rng=0)
    assert not rec.success and rec.reason == "robot fault: simulation unstable"


def test_record_is_json_serialisable():
    import json

    robot = FakeRobot(start=5, reach=3)
    rec = make_procedure(robot).run(rng=0)
    d = json.loads(json.dumps(rec.to_dict()))
    assert d["success"] is True and d["grasps"] == rec.grasps


def test_config_validation():
    with pytest.raises(InvalidInputError, match="max_grasps"):
        ProcedureConfig(max_grasps=0)
    with pytest.raises(InvalidInputError, match="shoulder_tolerance"):
        ProcedureConfig(shoulder_tolerance=-1)
    with pytest.raises(InvalidInputError, match="geodesics"):
        make_procedure(FakeRobot()).__class__(
            FakeRobot(),
            shoulders=SHOULDERS,
            geodesics=np.zeros((3, 4)),
            marker_vertices={},
            perceive=None,
            estimate=None,
            plan=None,
            policy=None,
        )


def test_keep_shoulder_releases_the_new_grasp_and_does_not_retry_it():
    # held at shoulder 0, only vertex 1 visible: the paper's rule lets go of the shoulder and
    # walks back and forth; keep_shoulder keeps it and gives up on vertex 1 instead
    cfg = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_grasps=6, keep_shoulder=False
    )
    robot = FakeRobot(start=0, reach=1)
    paper = make_procedure(robot, config=cfg).run(rng=0)
    assert paper.reason == "grasp budget exhausted" and not paper.success
    released = [s.info["arm"] for s in paper.steps if s.kind == "release"]
    first_holder = paper.steps[0].info["arm"]
    assert released[0] == first_holder  # the shoulder is let go at once
    robot = FakeRobot(start=0, reach=1)
    keep = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_grasps=6, keep_shoulder=True
    )
    rec = make_procedure(robot, config=keep).run(rng=0)
    grasped = [s.info["vertex"] for s in rec.steps if s.kind == "grasp"]
    assert grasped == [1]  # tried once, then not again while the shoulder is held
    released = [s.info["arm"] for s in rec.steps if s.kind == "release"]
    assert released == [other_arm(rec.steps[0].info["arm"])]  # the new grasp, not the shoulder
    assert robot.held.get(rec.steps[0].info["arm"]) == 0
    assert rec.reason == "no reachable valid grasp pose"


def _three_grasps(robot, **changes):
    """A run of at most three grasps with the strip's tight tolerances."""
    cfg = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_grasps=3, **changes
    )
    return make_procedure(robot, config=cfg).run(rng=0)


def test_futile_cycles_are_bounded_by_a_hand_over():
    # held at shoulder 0, vertices 1 and 2 visible, shoulder 3 not: keep_shoulder lets go of
    # each new grasp; after max_futile_cycles of them the next one hands over (the paper's step)
    def run(bound):
        rec = _three_grasps(FakeRobot(start=0, reach=2), max_futile_cycles=bound)
        grasped = [s.info["vertex"] for s in rec.steps if s.kind == "grasp"]
        released = [(s.info["arm"], s.info.get("why")) for s in rec.steps if s.kind == "release"]
        return rec, grasped, released

    rec, grasped, released = run(0)  # unbounded: both points given up, the shoulder kept
    assert grasped == [2, 1] and released == [("right", None), ("right", None)]
    assert rec.reason == "no reachable valid grasp pose"
    rec, grasped, released = run(1)
    assert grasped[:2] == [2, 1]
    assert released[:2] == [("right", None), ("left", "hand over after 1 futile cycles")]
    # the new holder (right, at vertex 1) sees the far shoulder: the walk goes on from there
    assert len(grasped) == 3 and rec.reason == "grasp budget exhausted"
    with pytest.raises(InvalidInputError, match="max_futile_cycles"):
        ProcedureConfig(max_futile_cycles=-1)


def test_a_point_whose_grasps_failed_is_not_aimed_at_again():
    def aims(limit):
        robot = FakeRobot(start=10, reach=3, fail_grasps={0, 1})
        rec = _three_grasps(robot, max_point_failures=limit)
        return [s.info["vertex"] for s in rec.steps if s.kind == "grasp"]

    assert aims(0) == [7, 7, 7]  # the paper's rule: the nearest seen point, every time
    assert aims(2) == [7, 7, 8]  # two failures at 7: the next best point
    assert aims(1) == [7, 8, 9]
    with pytest.raises(InvalidInputError, match="max_point_failures"):
        ProcedureConfig(max_point_failures=1.5)


def test_paper_walk_config():
    cfg = ProcedureConfig.paper_walk(max_grasps=7)
    assert (cfg.keep_shoulder, cfg.max_point_failures, cfg.max_grasps) == (False, 0, 7)
    assert ProcedureConfig().keep_shoulder and ProcedureConfig().max_point_failures == 2
    with pytest.raises(InvalidInputError, match="max_grasps"):
        ProcedureConfig.paper_walk(max_grasps=0)


# -- ProcedureConfig.reobserve: plan on what the camera sees now ---------------------------------


class StopView:
    """A scan stop's view: its own gripper pose (the last stop's is the identity) and camera."""

    def __init__(self, tag, k=0):
        self.tag = tag
        self.gripper_pose = np.eye(4)
        self.gripper_pose[2, 3] = 1e-3 * k  # distinct poses: only the last stop is at 0
        self.camera_pose = np.eye(4)
        self.camera_pose[:3, 3] = (-2.0, 0.0, 0.0)  # the camera looks along +x at the shirt


class LookingRobot(FakeRobot):
    def scan(self, arm, n_views):
        FakeRobot.scan(self, arm, n_views)
        if n_views == 1:
            return [StopView("look")]
        return [StopView("stop", n_views - 1 - k) for k in range(n_views)]


def looking_config(**changes):
    """The looking tests' settings: one grasp, tight tolerances, with ``changes``."""
    base = dict(n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_grasps=1)
    return ProcedureConfig(**{**base, **changes})


def make_looking_procedure(robot, last_stop, config=None, look=None):
    """``last_stop(ids) -> (ids, points)``: what the scan's last stop shows of the window;
    ``look`` the same for a one-stop look (default: the whole window, no cloud)."""
    proc = make_procedure(
        robot,
        config=config or looking_config(),
    )
    plans = []

    def perceive(views, arm):
        v = robot.held.get(arm)
        ids = np.arange(max(0, v - robot.reach), min(V, v + robot.reach + 1))
        tag = "scan" if len(views) > 1 else views[0].tag
        pts = np.zeros((0, 3))
        if tag == "stop":  # the last stop alone
            tag = "last"
            ids, pts = last_stop(ids)
        elif tag == "look" and look is not None:
            ids, pts = look(ids)
        pos = np.c_[ids + 1, np.zeros((len(ids), 2))].astype(float)
        if tag == "look":
            pos[:, 2] = 0.01  # fresh positions differ from the fused ones
        return Observation(ids, pos, np.eye(4), points=pts, info={"arm": arm, "tag": tag})

    def plan(obs, p, rng):
        plans.append((obs.info.get("tag"), tuple(np.round(p, 3))))
        pose = type("P", (), {})()
        pose.position, pose.rotation, pose.opening = np.asarray(p, float), np.eye(3), 0.05
        return [pose]

    proc.perceive, proc.plan = perceive, plan
    return proc, plans


def test_reobserve_plans_on_the_last_stop_when_it_sees_the_marker():
    robot = LookingRobot(start=10, reach=3)
    proc, plans = make_looking_procedure(robot, lambda ids: (ids, np.zeros((0, 3))))
    rec = proc.run(rng=0)
    # held 10 sees 7..10; the greedy choice is 7, seen at the last stop: no turn, no look
    assert plans == [("last", (8.0, 0.0, 0.0))]
    assert robot.turned == [] and "look" not in kinds(rec)
    grasp_plan = next(s for s in rec.steps if s.kind == "plan")
    assert grasp_plan.info["located"] == "seen" and grasp_plan.info["vertex"] == 7


def test_reobserve_plans_on_the_last_stops_cloud_around_an_unseen_marker():
    cloud = np.array([[8.0, 0.0, 0.0]]) + 0.005 * np.random.default_rng(0).standard_normal((12, 3))
    robot = LookingRobot(start=10, reach=3)
    proc, plans = make_looking_procedure(robot, lambda ids: (ids[ids != 7], cloud))
    rec = proc.run(rng=0)
    assert plans == [("last", (8.0, 0.0, 0.0))]  # the fused position, on the fresh cloud
    assert robot.turned == []
    assert next(s for s in rec.steps if s.kind == "plan").info["located"] == "cloud"


def test_locate_by_cloud_off_turns_an_unseen_marker_to_the_camera_despite_cloud():
    cloud = np.array([[8.0, 0.0, 0.0]]) + 0.005 * np.random.default_rng(0).standard_normal((12, 3))
    robot = LookingRobot(start=10, reach=3)
    cfg = looking_config(locate_by_cloud="off")
    proc, plans = make_looking_procedure(robot, lambda ids: (ids[ids != 7], cloud), cfg)
    rec = proc.run(rng=0)
    # the cloud around 7's fused position is not taken for 7: turned by 180°, seen in the look
    assert len(robot.turned) == 1 and abs(robot.turned[0]) == pytest.approx(np.pi)
    assert plans == [("look", (8.0, 0.0, 0.01))]
    assert next(s for s in rec.steps if s.kind == "plan").info["located"] == "seen"
    # and when the look does not see it either, it is lost, not planned on the cloud
    robot = LookingRobot(start=10, reach=3)
    hide_7 = lambda ids: (ids[ids != 7], cloud)  # noqa: E731
    proc, plans = make_looking_procedure(robot, hide_7, cfg, look=hide_7)
    rec = proc.run(rng=0)
    first = next(s for s in rec.steps if s.kind == "plan" and "vertex" in s.info)
    assert first.info["vertex"] == 7 and first.info["located"] == "lost"


def test_locate_by_cloud_stop_takes_the_cloud_of_the_last_stop_but_not_after_a_turn():
    cloud = np.array([[8.0, 0.0, 0.0]]) + 0.005 * np.random.default_rng(0).standard_normal((12, 3))
    hide_7 = lambda ids: (ids[ids != 7], cloud)  # noqa: E731
    bare = lambda ids: (ids[ids != 7], np.zeros((0, 3)))  # noqa: E731
    cfg = looking_config(locate_by_cloud="stop")
    # the last stop has cloud around 7 but not its marker: planned there, as with "near"
    robot = LookingRobot(start=10, reach=3)
    proc, plans = make_looking_procedure(robot, hide_7, cfg)
    rec = proc.run(rng=0)
    assert robot.turned == [] and plans == [("last", (8.0, 0.0, 0.0))]
    assert next(s for s in rec.steps if s.kind == "plan").info["located"] == "cloud"
    # no cloud there: turned to the camera; the look's cloud around 7 does not locate it
    for mode, located in (("stop", "lost"), ("near", "cloud")):
        robot = LookingRobot(start=10, reach=3)
        proc, plans = make_looking_procedure(
            robot, bare, dataclasses.replace(cfg, locate_by_cloud=mode), look=hide_7
        )
        rec = proc.run(rng=0)
        assert len(robot.turned) == 1 and abs(robot.turned[0]) == pytest.approx(np.pi)
        first = next(s for s in rec.steps if s.kind == "plan" and "vertex" in s.info)
        assert first.info["vertex"] == 7 and first.info["located"] == located
    # the look sees the marker: planned on it
    robot = LookingRobot(start=10, reach=3)
    proc, plans = make_looking_procedure(robot, bare, cfg)
    rec = proc.run(rng=0)
    assert plans == [("look", (8.0, 0.0, 0.01))]
    assert next(s for s in rec.steps if s.kind == "plan").info["located"] == "seen"


def test_locate_by_cloud_front_refuses_cloud_with_the_shirt_in_front_of_the_point():
    rng = np.random.default_rng(0)
    at = np.array([[8.0, 0.0, 0.0]]) + 0.005 * rng.standard_normal((12, 3))
    # the camera is at x = -2 (gripper frame = world here): x = 7.9 is 0.1 in front of 7's 8.0
    front = np.array([[7.9, 0.0, 0.0]]) + 0.005 * rng.standard_normal((12, 3))
    behind = np.array([[8.1, 0.0, 0.0]]) + 0.005 * rng.standard_normal((12, 3))
    beside = np.array([[7.9, 0.0, 0.5]]) + 0.005 * rng.standard_normal((12, 3))
    cfg = looking_config(locate_by_cloud="front", fresh_radius=0.05)
    for cloud, located in ((np.r_[at, behind, beside], "cloud"), (np.r_[at, front], "seen")):
        robot = LookingRobot(start=10, reach=3)
        proc, _ = make_looking_procedure(robot, lambda ids, c=cloud: (ids[ids != 7], c), cfg)
        rec = proc.run(rng=0)
        assert next(s for s in rec.steps if s.kind == "plan").info["located"] == located
        # in front: turned by 180° and planned on the look that sees it
        assert len(robot.turned) == (located == "seen")
    # a gap wider than the layers' distance sees nothing in front
    robot = LookingRobot(start=10, reach=3)
    wide = dataclasses.replace(cfg, occlusion_gap=0.2)
    proc, _ = make_looking_procedure(robot, lambda ids: (ids[ids != 7], np.r_[at, front]), wide)
    rec = proc.run(rng=0)
    assert next(s for s in rec.steps if s.kind == "plan").info["located"] == "cloud"


def test_reobserve_turns_an_unseen_point_to_the_camera_and_looks_again():
    robot = LookingRobot(start=10, reach=3)
    proc, plans = make_looking_procedure(robot, lambda ids: (ids[:0], np.zeros((0, 3))))
    rec = proc.run(rng=0)
    # marker 7 at +x in the gripper frame, the camera at -x: turn by 180°, look, plan on the look
    assert len(robot.turned) == 1 and abs(robot.turned[0]) == pytest.approx(np.pi)
    assert plans == [("look", (8.0, 0.0, 0.01))]
    looks = [s for s in rec.steps if s.kind == "look"]
    assert len(looks) == 1 and looks[0].info["why"] == "face the camera"
    assert robot.n_scans == 2  # the scan and the one-stop look
    assert [s.info["vertex"] for s in rec.steps if s.kind == "grasp"] == [7]


def test_without_reobserve_the_scans_observation_is_planned_on():
    robot = LookingRobot(start=10, reach=3)
    cfg = looking_config(reobserve=False)
    proc, plans = make_looking_procedure(robot, lambda ids: (ids[:0], np.zeros((0, 3))), cfg)
    proc.run(rng=0)
    assert plans == [("scan", (8.0, 0.0, 0.0))] and robot.turned == []


def test_first_reachable_pose_checks_at_most_max_poses_per_turn():
    class Counting:
        checks = 0

        def reachable(self, arm, pose):
            self.checks += 1
            return False

    poses = []
    for x in range(10):
        p = type("P", (), {})()
        p.position, p.rotation, p.opening = np.array([x + 1.0, 0, 0]), np.eye(3), 0.05
        poses.append(p)
    robot = Counting()
    assert first_reachable_pose(robot, "left", poses, np.eye(4), turn_angles=(np.pi,)) == (None, 0)
    assert robot.checks == 20
    robot = Counting()
    first_reachable_pose(robot, "left", poses, np.eye(4), turn_angles=(np.pi,), max_poses=3)
    assert robot.checks == 6
    for bad in (0, 2.5, True):
        with pytest.raises(InvalidInputError, match="max_poses"):
            first_reachable_pose(robot, "left", poses, np.eye(4), max_poses=bad)


def test_reobserve_skips_a_point_it_cannot_find_after_turning_it_to_the_camera():
    robot = LookingRobot(start=10, reach=3)
    hide_7 = lambda ids: (ids[ids != 7], np.zeros((0, 3)))  # noqa: E731
    proc, plans = make_looking_procedure(robot, hide_7, look=hide_7)
    rec = proc.run(rng=0)
    steps = [s for s in rec.steps if s.kind == "plan" and "vertex" in s.info]
    assert steps[0].info["vertex"] == 7 and steps[0].info["located"] == "lost"
    assert steps[0].info["n_poses"] == 0
    # the next candidate (8) is seen in the look: planned there and grasped
    assert steps[1].info["vertex"] == 8 and steps[1].info["located"] == "seen"
    assert plans == [("look", (9.0, 0.0, 0.01))]
    assert [s.info["vertex"] for s in rec.steps if s.kind == "grasp"] == [8]


def test_a_grasp_aimed_near_the_other_shoulder_goes_to_verification():
    # held at shoulder 0, the other shoulder (3) out of view: the best point is 2, 5 cm from it
    for tol, verified in ((0.01, False), (0.06, True)):
        cfg = ProcedureConfig(
            n_views=4,
            shoulder_tolerance=0.01,
            target_tolerance=tol,
            max_grasps=2,
            verify_tolerance=0.01,
        )
        rec = make_procedure(FakeRobot(start=0, reach=2), config=cfg).run(rng=0)
        assert next(s.info["vertex"] for s in rec.steps if s.kind == "grasp") == 2
        assert ("verify" in kinds(rec)) is verified
        if verified:  # the estimate says 2 is no shoulder: keep the shoulder, let 2 go
            v = next(s for s in rec.steps if s.kind == "verify")
            assert v.info["ok"] is False and set(v.info["held"].values()) == {0, 2}
            i = kinds(rec).index("verify")
            assert rec.steps[i + 1].kind == "release"
            assert rec.steps[i + 1].info["arm"] != rec.steps[0].info["arm"]
    # verification has its own tolerance: within 6 cm, vertex 2 counts as the other shoulder
    cfg = ProcedureConfig(
        n_views=4,
        shoulder_tolerance=0.01,
        target_tolerance=0.06,
        max_grasps=2,
        verify_tolerance=0.06,
    )
    rec = make_procedure(FakeRobot(start=0, reach=2), config=cfg).run(rng=0)
    v = next(s for s in rec.steps if s.kind == "verify")
    assert v.info["ok"] is True and set(v.info["held"].values()) == {0, 2}
    with pytest.raises(InvalidInputError, match="target_tolerance"):
        ProcedureConfig(target_tolerance=0)
    with pytest.raises(InvalidInputError, match="verify_tolerance"):
        ProcedureConfig(verify_tolerance=-0.1)


def _run_recording_the_pair_calls(on):
    robot = FakeRobot(start=0, reach=2)
    cfg = ProcedureConfig(
        n_views=4,
        shoulder_tolerance=0.01,
        target_tolerance=0.06,
        max_grasps=1,
        verify_tolerance=0.01,
        verify_prior=on,
    )
    proc = make_procedure(robot, config=cfg)
    single = proc.estimate
    scans, calls = [], []

    class Pair:
        vertices = (0, 2)

        def mass_at(self, shoulders, geodesics, radius):
            return 0.0

    class Estimator:
        def __call__(self, obs, target_vertex=None):
            est = single(obs, target_vertex)
            est.cost = np.full(V, float(len(scans)))  # one distinct cost per estimate
            scans.append((obs.info["arm"], est.cost))
            return est

        def estimate_pair(self, obs_a, obs_b, **kw):
            calls.append(kw)
            return Pair()

    proc.estimate = Estimator()
    return proc.run(rng=0), scans, calls


def test_verification_prior_is_the_holders_scan_estimate():
    # verify_prior: the pair estimate gets, for the gripper that was scanned holding the shirt
    # alone (left, after the pick-up at shoulder 0), that scan's estimate cost as its prior; the
    # gripper that has just grasped (right) has none. Off: no prior is passed.
    for on in (True, False):
        rec, scans, calls = _run_recording_the_pair_calls(on)
        v = next(s for s in rec.steps if s.kind == "verify")
        assert len(calls) == 1 and scans and all(a == "left" for a, _ in scans)
        if on:
            prior = calls[0]["prior_cost"]
            assert prior[0] is scans[-1][1] and prior[1] is None  # the latest scan of left
            assert v.info["prior"] == ["left"]
        else:
            assert calls[0] == {} and "prior" not in v.info
    with pytest.raises(InvalidInputError, match="verify_prior"):
        ProcedureConfig(verify_prior=1)


def test_verification_without_views_keeps_the_arm_the_walk_believed_at_a_shoulder():
    class Blind(FakeRobot):
        def present_for_verification(self):
            self._time += 30
            return []  # e.g. the pair motion out of reach: nothing to estimate from

    robot = Blind(start=0, reach=V)
    cfg = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, max_verifications=2
    )
    rec = make_procedure(robot, config=cfg).run(rng=0)
    first = rec.steps[0].info["arm"]  # holds shoulder 0 from the start
    verify = [s for s in rec.steps if s.kind == "verify"]
    assert verify[0].info["held"] == {"left": None, "right": None}
    assert verify[0].info["n_views"] == 0 and verify[0].info["ok"] is False
    i = kinds(rec).index("verify")
    assert rec.steps[i + 1].kind == "release" and rec.steps[i + 1].info["arm"] == other_arm(first)
    assert rec.reason == "verification failed" and robot.held.get(first) == 0


def test_grasp_steps_record_the_truth_channels_latest_grasp():
    robot = FakeRobot(start=5, reach=3, fail_grasps={0})
    rec = make_procedure(robot).run(rng=0)
    grasps = [s for s in rec.steps if s.kind == "grasp"]
    assert grasps[0].info["success"] is False
    assert grasps[0].info["truth"] == {"held_vertices": [], "n_layers": 0}
    for s in grasps[1:]:
        assert s.info["truth"] == {"held_vertices": [s.info["vertex"]], "n_layers": 1}
    assert list(grasps[1].info) == ["arm", "vertex", "success", "reason", "truth"]
    # without a truth callable nothing is recorded, and the decisions are the same
    proc = make_procedure(FakeRobot(start=5, reach=3, fail_grasps={0}))
    proc.truth = None
    blind = proc.run(rng=0)
    assert kinds(blind) == kinds(rec)
    assert all("truth" not in s.info for s in blind.steps)
    assert all(e["true_vertices"] is None for e in blind.estimates)


def test_step_records_book_robot_time_per_step():
    robot = FakeRobot(start=10, reach=3)
    rec = make_procedure(robot).run(rng=0)
    by_kind = {}
    for s in rec.steps:
        by_kind.setdefault(s.kind, set()).add(s.robot_time)
    # the fake robot's clock: pick-up 10 s, scan 30 s, grasp 20 s, release 5 s, verify 30 s
    assert by_kind["pickup"] == {10.0} and by_kind["scan"] == {30.0}
    assert by_kind["grasp"] == {20.0} and by_kind["release"] == {5.0}
    assert by_kind["verify"] == {30.0}
    assert by_kind["estimate"] == {0.0} and by_kind["plan"] == {0.0}  # computation only
    assert sum(s.robot_time for s in rec.steps) == pytest.approx(rec.robot_time)
    assert all(s.wall_time >= 0 for s in rec.steps)


@pytest.mark.parametrize(
    ("field_name", "value", "message"),
    [
        ("n_views", 2.5, "n_views: expected an integer >= 1, got 2.5"),
        ("n_views", 0, "n_views: expected an integer >= 1, got 0"),
        ("n_views", True, "n_views: expected an integer >= 1, got True"),
        ("max_grasps", "3", "max_grasps: expected an integer >= 1, got '3'"),
        ("max_candidates", 0, "max_candidates: expected an integer >= 1"),
        ("max_pickups", -1, "max_pickups: expected an integer >= 1"),
        ("max_verifications", -1, "max_verifications: expected an integer >= 1, got -1"),
        ("max_verifications", 0, "max_verifications: expected an integer >= 1, got 0"),
        ("max_failed_scans", 0, "max_failed_scans: expected an integer >= 1"),
        ("max_idle_cycles", 1.0, "max_idle_cycles: expected an integer >= 1, got 1.0"),
        ("max_reach_checks", 0, "max_reach_checks: expected an integer >= 1"),
        ("fresh_min_points", np.float64(3), "fresh_min_points: expected an integer >= 1"),
        ("max_robot_time", 0.0, "max_robot_time: expected a finite value > 0"),
        ("max_wall_time", np.inf, "max_wall_time: expected a finite value > 0"),
        ("shoulder_tolerance", np.nan, "shoulder_tolerance: expected a finite value > 0"),
        ("fresh_radius", -0.1, "fresh_radius: expected a finite value > 0"),
        ("target_tolerance", "0.1", "target_tolerance: expected a finite value > 0"),
        ("face_min_angle", -0.1, "face_min_angle: expected a finite value >= 0"),
        ("face_min_angle", np.nan, "face_min_angle: expected a finite value >= 0"),
        ("turn_angles", (np.pi, np.nan), "turn_angles: contains 1 NaN"),
        ("turn_angles", ((1.0, 2.0),), r"turn_angles: expected shape \(N,\)"),
        ("turn_angles", 1.5, r"turn_angles: expected shape \(N,\)"),
        ("reobserve", 1, "reobserve: expected a bool, got 1"),
        (
            "locate_by_cloud",
            False,
            "locate_by_cloud: expected 'near', 'front', 'stop' or 'off', got False",
        ),
        ("occlusion_gap", 0.0, "occlusion_gap: expected a finite value > 0"),
        ("keep_shoulder", "no", "keep_shoulder: expected a bool, got 'no'"),
    ],
)
def test_config_rejects_each_bad_field(field_name, value, message):
    with pytest.raises(InvalidInputError, match=message):
        ProcedureConfig(**{field_name: value})


def test_config_accepts_numpy_scalars_and_no_turns():
    cfg = ProcedureConfig(n_views=np.int64(4), max_robot_time=np.float32(10.0), turn_angles=())
    assert cfg.n_views == 4 and cfg.turn_angles == ()
    assert ProcedureConfig(reobserve=np.bool_(False)).reobserve == np.False_


def test_verification_uses_the_pair_model_when_the_estimator_has_one():
    # an estimator with estimate_pair: the verification's decision is its probability that
    # both shoulders are held, against verify_threshold; "single" ignores it
    robot = FakeRobot(start=10, reach=3)
    proc = make_procedure(robot)
    single = proc.estimate
    calls = []

    class Pair:
        def __init__(self, p):
            self.p = p
            self.vertices = (SHOULDERS[0], SHOULDERS[1])

        def mass_at(self, shoulders, geodesics, radius):
            assert tuple(shoulders) == SHOULDERS and geodesics is GEO
            assert radius == proc.config.verify_tolerance
            return self.p

    class Estimator:
        p = 0.03

        def __call__(self, obs, target_vertex=None):
            return single(obs, target_vertex)

        def estimate_pair(self, obs_a, obs_b):
            calls.append((obs_a.info["arm"], obs_b.info["arm"]))
            return Pair(self.p)

    est = Estimator()
    proc.estimate = est
    robot.held = {"left": SHOULDERS[0], "right": SHOULDERS[1]}
    step = proc.verify()
    assert calls == [("left", "right")] and step.info["p_both"] == 0.03 and not step.info["ok"]
    assert step.info["held"] == {"left": SHOULDERS[0], "right": SHOULDERS[1]}
    est.p = 0.8
    assert proc.verify().info["ok"]
    proc.config = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, verify_threshold=0.9
    )
    assert not proc.verify().info["ok"]
    proc.config = ProcedureConfig(
        n_views=4, shoulder_tolerance=0.01, target_tolerance=0.01, verify_model="single"
    )
    calls.clear()
    step = proc.verify()
    assert calls == [] and "p_both" not in step.info and step.info["ok"]  # the single estimates
    for bad in ({"verify_model": "joint"}, {"verify_threshold": 0.0}, {"verify_threshold": 1.5}):
        with pytest.raises(InvalidInputError, match=next(iter(bad))):
            ProcedureConfig(**bad)


# -- wrong markers: candidate_tolerance, relocate_tolerance --------------------------------------


def make_metric_procedure(robot, scan_positions, last_positions=None, **changes):
    """Markers at metric positions in the gripper frame: ``scan_positions(ids)`` for the scan,
    ``last_positions(ids)`` for its last stop (default: the same). The plan aims at the marker
    nearest the point and encodes its vertex in the pose for the fake grasp."""
    proc = make_procedure(robot, config=looking_config(**changes), metric=True)

    def perceive(views, arm):
        v = robot.held.get(arm)
        ids = np.arange(max(0, v - robot.reach), min(V, v + robot.reach + 1))
        last = len(views) == 1 and last_positions is not None
        pos = (last_positions if last else scan_positions)(ids)
        return Observation(ids, np.asarray(pos, float), np.eye(4), info={"arm": arm})

    def plan(obs, p, rng):
        k = int(np.argmin(np.linalg.norm(obs.marker_positions - p, axis=1)))
        pose = type("P", (), {})()
        pose.position = np.array([obs.marker_ids[k] + 1.0, 0.0, 0.0])
        pose.rotation, pose.opening = np.eye(3), 0.05
        return [pose]

    proc.perceive, proc.plan = perceive, plan
    return proc


def hanging(held):
    """Markers straight below the gripper at their geodesic distance from ``held``."""
    return lambda ids: np.c_[np.zeros((len(ids), 2)), -GEO[held, ids]]


def first_aim(rec):
    return next(s for s in rec.steps if s.kind == "grasp").info["vertex"]


@pytest.mark.parametrize("tolerance, aimed", [(0.06, 8), (None, 7)])
def test_a_marker_farther_than_the_cloth_reaches_is_not_a_grasp_point(tolerance, aimed):
    # held 10 sees 7..10; 7 (the greedy choice) is seen 0.40 m from the gripper, 0.15 m of
    # cloth away from the held vertex: a wrong decode, passed over for 8
    def scan(ids):
        pos = hanging(10)(ids)
        pos[ids == 7] = (0.0, 0.0, -0.40)
        return pos

    proc = make_metric_procedure(FakeRobot(start=10, reach=3), scan, candidate_tolerance=tolerance)
    assert first_aim(proc.run(rng=0)) == aimed


@pytest.mark.parametrize("tolerance, aimed", [(0.05, 8), (None, 7)])
def test_a_marker_seen_far_from_where_the_scan_located_it_is_not_planned_on(tolerance, aimed):
    # the last stop decodes 7 0.1 m from its scan position: not taken for 7 (and, with no
    # cloud and no camera to turn to, 7 is lost); 8 is seen where the scan had it
    def last(ids):
        pos = hanging(10)(ids)
        pos[ids == 7] += (0.1, 0.0, 0.0)
        return pos

    proc = make_metric_procedure(
        FakeRobot(start=10, reach=3), hanging(10), last, relocate_tolerance=tolerance
    )
    rec = proc.run(rng=0)
    assert first_aim(rec) == aimed
    plans = [s.info for s in rec.steps if s.kind == "plan"]
    assert plans[-1]["located"] == "seen" and plans[-1]["vertex"] == aimed


def test_consistency_tolerances_are_checked():
    for name in ("candidate_tolerance", "relocate_tolerance"):
        assert getattr(ProcedureConfig(**{name: None}), name) is None
        with pytest.raises(InvalidInputError, match=name):
            ProcedureConfig(**{name: -0.01})
        with pytest.raises(InvalidInputError, match=name):
            ProcedureConfig(**{name: True})


# -- aim_shift: the grasp point moved towards the shoulder along the marker's plane ----------------
_U, _V = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])  # markers upright, facing -x


def _with_corners(perceive, half=0.025):
    """``perceive`` whose observations carry every marker's corners (u along +y, v along -z)."""

    def wrapped(views, arm):
        obs = perceive(views, arm)
        P = np.asarray(obs.marker_positions, float).reshape(-1, 3)
        signs = [(-1, -1), (1, -1), (1, 1), (-1, 1)]  # TL, TR, BR, BL in (u, v)
        C = np.stack([P + half * (a * _U + b * _V) for a, b in signs], axis=1)
        return dataclasses.replace(obs, marker_corners=C)

    return wrapped


def _aimed_plan(shift, offsets, corners=True, located="seen"):
    """The point planned on for the first grasp (held 10, greedy choice 7, seen or cloud)."""
    robot = LookingRobot(start=10, reach=3)
    if located == "seen":
        last = lambda ids: (ids, np.zeros((0, 3)))  # noqa: E731
    else:  # marker 7 unseen at the last stop, cloud around its fused position
        cloud = np.array([[8.0, 0.0, 0.0]]) + 0.005 * np.random.default_rng(0).normal(size=(12, 3))
        last = lambda ids: (ids[ids != 7], cloud)  # noqa: E731
    proc, plans = make_looking_procedure(robot, last, looking_config(aim_shift=shift))
    if corners:
        proc.perceive = _with_corners(proc.perceive)
    proc.marker_offsets = {7: np.asarray(offsets, float)}
    rec = proc.run(rng=0)
    return plans[0][1], next(s for s in rec.steps if s.kind == "plan").info


# shoulder 0 (vertex 0) is 35 cm from vertex 7 along the strip, shoulder 1 (vertex 3) 20 cm: the
# target is shoulder 1, 5 cm from marker 7's centre in its frame at (u, v) = (3, -4) cm
NEAR = [[0.2, 0.0], [0.03, -0.04]]


def test_aim_shift_moves_the_point_towards_the_target_shoulder_along_the_marker():
    point, info = _aimed_plan(0.025, NEAR)
    # half of the 5 cm offset: (u, v) = (1.5, -2) cm -> +1.5 cm along y, +2 cm along z
    assert point == pytest.approx((8.0, 0.015, 0.02))
    assert info["aim_shift"] == pytest.approx(0.025) and info["located"] == "seen"


def test_aim_shift_stops_at_the_shoulder():
    point, info = _aimed_plan(0.5, NEAR)
    assert point == pytest.approx((8.0, 0.03, 0.04)) and info["aim_shift"] == pytest.approx(0.05)


def test_aim_shift_uses_the_scans_corners_for_a_point_located_by_the_cloud():
    point, info = _aimed_plan(0.025, NEAR, located="cloud")
    assert info["located"] == "cloud" and point == pytest.approx((8.0, 0.015, 0.02))


@pytest.mark.parametrize(
    "shift, offsets, corners",
    [
        (0.0, NEAR, True),  # off: the paper's grasp at the marker
        (0.025, NEAR, False),  # corners not measured
        (0.025, [[0.0, -0.04], [0.2, 0.0]], True),  # the target shoulder is beyond the reach
    ],
)
def test_aim_shift_leaves_the_point_at_the_marker(shift, offsets, corners):
    point, info = _aimed_plan(shift, offsets, corners)
    assert point == pytest.approx((8.0, 0.0, 0.0)) and "aim_shift" not in info


def test_marker_offsets_are_validated():
    proc = make_procedure(FakeRobot())
    kw = dict(
        shoulders=SHOULDERS,
        geodesics=GEO,
        marker_vertices=proc.marker_vertices,
        perceive=proc.perceive,
        estimate=proc.estimate,
        plan=proc.plan,
        policy=proc.policy,
    )
    with pytest.raises(InvalidInputError, match=r"marker_offsets\[7\]"):
        FoldingProcedure(FakeRobot(), marker_offsets={7: [[0.0, 0.1, 0.2]]}, **kw)
    with pytest.raises(InvalidInputError, match="marker_offsets: expected a mapping"):
        FoldingProcedure(FakeRobot(), marker_offsets=[(7, [[0, 0], [0, 0]])], **kw)
    with pytest.raises(InvalidInputError, match="aim_shift"):
        ProcedureConfig(aim_shift=-0.01)
